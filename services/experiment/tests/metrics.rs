//! The aggregation on hand-made trial results: known errors give known numbers.

use mfnav_experiment::{aggregate_mode, failure_name, mean, population_std, sample_std};
use mfnav_geom::{Point2, Pose2};
use mfnav_trial::{Failure, Outcome, TrialResult, WaypointRecord};

fn record(index: usize, loc: f64, wp: f64) -> WaypointRecord {
    WaypointRecord {
        index,
        time_s: index as f64,
        loc_error_m: loc,
        wp_error_m: wp,
        believed: Pose2::new(0.0, 0.0, 0.0),
        truth: Pose2::new(loc, 0.0, 0.0),
        corrected: Point2::new(0.0, 0.0),
    }
}

fn trial(seed: u64, outcome: Outcome, records: &[(usize, f64, f64)]) -> TrialResult {
    TrialResult {
        seed,
        outcome,
        waypoints: records.iter().map(|&(i, l, w)| record(i, l, w)).collect(),
        sim_time_s: 10.0,
        trajectory: Vec::new(),
        corrected_waypoints: Vec::new(),
        local_minima: 0,
        feedback_cycles: 0,
    }
}

fn close(a: Option<f64>, b: f64) -> bool {
    a.is_some_and(|a| (a - b).abs() < 1e-12)
}

#[test]
fn mean_and_sample_std_of_known_values() {
    assert_eq!(mean(&[]), None);
    assert!(close(mean(&[1.0, 2.0, 6.0]), 3.0));
    assert_eq!(sample_std(&[5.0]), None);
    // (1-3)^2 + (2-3)^2 + (6-3)^2 = 14, / (3 - 1) = 7.
    assert!(close(sample_std(&[1.0, 2.0, 6.0]), 7f64.sqrt()));
    // / 3 for the population std.
    assert!(close(
        population_std(&[1.0, 2.0, 6.0]),
        (14.0f64 / 3.0).sqrt()
    ));
}

#[test]
fn per_waypoint_statistics_over_the_trials_that_reached_each_waypoint() {
    let results = vec![
        trial(
            1,
            Outcome::Finished,
            &[(0, 1.0, 0.5), (1, 2.0, 1.0), (2, 4.0, 2.0)],
        ),
        trial(
            2,
            Outcome::Finished,
            &[(0, 3.0, 1.5), (1, 4.0, 3.0), (2, 6.0, 2.0)],
        ),
        // Failed after the first waypoint: only waypoint 1 gets its sample.
        trial(3, Outcome::Failed(Failure::Collision), &[(0, 2.0, 1.0)]),
    ];
    let r = aggregate_mode(true, results, 3, 1.5);
    assert_eq!(r.trials, 3);
    assert_eq!(r.finished, 2);
    assert_eq!(r.failures.get("collision"), Some(&1));
    assert_eq!(r.failures.len(), 1);
    assert_eq!(r.per_waypoint.len(), 3);

    let w1 = &r.per_waypoint[0];
    assert_eq!(w1.index, 1, "waypoints are numbered from 1 like the paper");
    assert_eq!(w1.samples, 3);
    assert!(close(w1.loc_mean_m, 2.0));
    assert!(close(w1.loc_std_m, 1.0)); // (1 + 1 + 0) / 2
    assert!(close(w1.wp_mean_m, 1.0));
    assert!(close(w1.wp_std_m, 0.5)); // (0.25 + 0.25 + 0) / 2

    let w2 = &r.per_waypoint[1];
    assert_eq!(w2.samples, 2);
    assert!(close(w2.loc_mean_m, 3.0));
    assert!(close(w2.loc_std_m, 2f64.sqrt()));
    assert!(close(w2.wp_mean_m, 2.0));
    assert!(close(w2.wp_std_m, 2f64.sqrt()));

    let w3 = &r.per_waypoint[2];
    assert_eq!(w3.samples, 2);
    assert!(close(w3.loc_mean_m, 5.0));
    assert!(close(w3.loc_std_m, 2f64.sqrt()));
    assert!(close(w3.wp_mean_m, 2.0));
    assert!(close(w3.wp_std_m, 0.0));

    // The average row: the mean of the per-waypoint values.
    assert!(close(r.loc_error_mean_m, (2.0 + 3.0 + 5.0) / 3.0));
    assert!(close(r.loc_error_std_m, (1.0 + 2.0 * 2f64.sqrt()) / 3.0));
    assert!(close(r.wp_error_mean_m, (1.0 + 2.0 + 2.0) / 3.0));
    assert!(close(r.wp_error_std_m, (0.5 + 2f64.sqrt()) / 3.0));
    // The paper's average sigma: the spread of the per-waypoint means.
    assert!(close(
        r.loc_error_std_across_waypoints_m,
        population_std(&[2.0, 3.0, 5.0]).unwrap()
    ));
    assert_eq!(r.wall_time_s, 1.5);
}

#[test]
fn unreached_waypoints_have_no_statistics_and_are_left_out_of_the_average() {
    let results = vec![
        trial(1, Outcome::Failed(Failure::Stuck), &[(0, 1.0, 1.0)]),
        trial(
            2,
            Outcome::Failed(Failure::Stuck),
            &[(0, 3.0, 1.0), (1, 5.0, 2.0)],
        ),
    ];
    let r = aggregate_mode(false, results, 3, 0.0);
    assert_eq!(r.finished, 0);
    assert_eq!(r.failures.get("stuck"), Some(&2));
    assert_eq!(r.per_waypoint[0].samples, 2);
    assert_eq!(r.per_waypoint[1].samples, 1);
    assert!(close(r.per_waypoint[1].loc_mean_m, 5.0));
    assert_eq!(
        r.per_waypoint[1].loc_std_m, None,
        "one sample has no sample std"
    );
    assert_eq!(r.per_waypoint[2].samples, 0);
    assert_eq!(r.per_waypoint[2].loc_mean_m, None);
    assert_eq!(r.per_waypoint[2].wp_std_m, None);
    assert!(close(r.loc_error_mean_m, (2.0 + 5.0) / 2.0));
    // Only waypoint 1 has a std.
    assert!(close(r.loc_error_std_m, 2f64.sqrt()));
    // A record outside the course and a repeated record are ignored.
    let odd = trial(
        3,
        Outcome::Finished,
        &[(0, 1.0, 1.0), (0, 9.0, 9.0), (7, 9.0, 9.0)],
    );
    let r = aggregate_mode(true, vec![odd], 1, 0.0);
    assert_eq!(r.per_waypoint.len(), 1);
    assert_eq!(r.per_waypoint[0].samples, 1);
    assert!(close(r.per_waypoint[0].loc_mean_m, 1.0));
}

#[test]
fn failures_are_counted_by_reason() {
    let outcomes = [
        Outcome::Finished,
        Outcome::Failed(Failure::Collision),
        Outcome::Failed(Failure::TimeLimit),
        Outcome::Failed(Failure::Collision),
        Outcome::Failed(Failure::LeftMap),
        Outcome::Failed(Failure::Stuck),
        Outcome::Finished,
        Outcome::Running,
    ];
    let results = outcomes
        .iter()
        .enumerate()
        .map(|(i, &o)| trial(i as u64, o, &[]))
        .collect();
    let r = aggregate_mode(false, results, 2, 0.0);
    assert_eq!(r.trials, 8);
    assert_eq!(r.finished, 2);
    let counts: Vec<(&str, usize)> = r.failures.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    assert_eq!(
        counts,
        [
            ("aborted", 1),
            ("collision", 2),
            ("left_map", 1),
            ("stuck", 1),
            ("time_limit", 1)
        ]
    );
    assert_eq!(r.per_waypoint.iter().map(|w| w.samples).sum::<usize>(), 0);
    assert_eq!(r.loc_error_mean_m, None);
    // The names are the serde names of the failure reasons.
    for f in [
        Failure::Collision,
        Failure::LeftMap,
        Failure::Stuck,
        Failure::TimeLimit,
    ] {
        assert_eq!(
            serde_json::to_value(f).unwrap(),
            serde_json::Value::String(failure_name(f).to_owned())
        );
    }
}
