//! The glue of `eval-log`: the odometry trajectory and the relation metric on
//! a window, and the in-process replay on a short window of the MIT CSAIL log.

mod common;

use std::collections::BTreeMap;
use std::path::PathBuf;

use common::{mit_map, radish, temp_dir};
use mfnav_geom::{OdomSample, Pose2, Scan, normalize_angle};
use mfnav_logeval::EvalLogArgs;
use mfnav_logeval::evaluate::relation_params;
use mfnav_logeval::source::{LogFormat, RawLog, odometry_trajectory};
use mfnav_logs::relations::{Relation, evaluate_relations};

/// A path in the map frame sampled every 0.1 s for 60 s.
fn truth() -> Vec<(u64, Pose2)> {
    (0..600)
        .map(|i| {
            let t = i as f64 * 0.1;
            (
                1_000_000_000_000 + i * 100_000_000,
                Pose2::new(
                    2.0 * t.cos() + 0.3 * t,
                    2.0 * t.sin(),
                    normalize_angle(t + std::f64::consts::FRAC_PI_2),
                ),
            )
        })
        .collect()
}

#[test]
fn odometry_in_another_frame_scores_only_its_relative_error() {
    let truth = truth();
    // Odometry: the true motion with a 2 % scale error on every step, in a
    // frame that starts at x = 576 m rotated by 117.5 deg (as the MIT log's).
    let frame = Pose2::new(576.0, -20.0, 117.5f64.to_radians());
    let mut odo = vec![frame.compose(truth[0].1)];
    for w in truth.windows(2) {
        let d = w[0].1.between(w[1].1);
        let scaled = Pose2::new(d.x * 1.02, d.y * 1.02, d.yaw);
        odo.push(odo.last().unwrap().compose(scaled));
    }
    let scans: Vec<Scan> = truth
        .iter()
        .step_by(2)
        .map(|(t, _)| Scan {
            stamp_ns: *t,
            ranges: vec![1.0],
            range_max: 10.0,
            ..Scan::default()
        })
        .collect();
    let log = RawLog {
        malformed: Default::default(),
        path: PathBuf::from("synthetic"),
        format: LogFormat::Carmen,
        scans,
        odom: truth
            .iter()
            .zip(&odo)
            .enumerate()
            .map(|(i, ((t, _), p))| OdomSample {
                seq: i as u64,
                stamp_ns: *t,
                pose: *p,
                ..OdomSample::default()
            })
            .collect(),
        odom_from_laser: false,
        skipped: BTreeMap::new(),
    };
    // Relations of 1 s (10 samples) over the whole path.
    let relations: Vec<Relation> = (0..590)
        .step_by(5)
        .map(|i| Relation {
            stamp1_ns: truth[i].0,
            stamp2_ns: truth[i + 10].0,
            delta: truth[i].1.between(truth[i + 10].1),
        })
        .collect();
    // A window of scans 50..150 (samples 100..300), started at the true pose.
    let start = truth[100].1;
    let traj = odometry_trajectory(&log, 50..150, start);
    assert_eq!(traj.first().map(|p| p.0), Some(truth[100].0));
    assert!(
        traj.first()
            .unwrap()
            .1
            .position()
            .distance(start.position())
            < 1e-9
    );
    assert_eq!(traj.last().map(|p| p.0), Some(truth[298].0));
    let s = evaluate_relations(&traj, &relations, &relation_params());
    // Relations inside samples 100..298 are scored, the others skipped.
    let inside = relations
        .iter()
        .filter(|r| r.stamp1_ns >= truth[100].0 && r.stamp2_ns <= truth[298].0)
        .count();
    assert_eq!(s.used, inside);
    assert_eq!(s.used + s.skipped, relations.len());
    // The error of a relation is 2 % of its translation, whatever the frame.
    let expected: f64 = relations
        .iter()
        .filter(|r| r.stamp1_ns >= truth[100].0 && r.stamp2_ns <= truth[298].0)
        .map(|r| 0.02 * r.delta.x.hypot(r.delta.y))
        .sum::<f64>()
        / inside as f64;
    assert!(
        (s.trans_mean - expected).abs() < 0.1 * expected,
        "{} vs {expected}",
        s.trans_mean
    );
    assert!(s.rot_mean < 1e-6, "{}", s.rot_mean);
    // Read as map poses, the odometry would be hundreds of metres off; the
    // metric does not care, but the carried trajectory starts where told.
    let raw_first = log.odom[100].pose;
    assert!(raw_first.position().distance(start.position()) > 500.0);
}

#[test]
fn a_short_mit_window_in_lidar_map_mode_beats_odometry() {
    let dir = temp_dir("eval");
    let map = mit_map(&dir);
    let args = EvalLogArgs {
        log: radish("mit-csail.bag"),
        map,
        relations: radish("mit-csail.relations"),
        corrected: Some(radish("mit-csail-corrected.log.gz")),
        start_index: None,
        start: None,
        count: Some(400),
        json: Some(dir.join("eval.json")),
        trajectory_out: None,
        particles: Some(1000),
        beams: Some(60),
        config: None,
        seeds: mfnav_logeval::args::Seeds(vec![1, 2]),
        feedback_seeds: 1,
        waypoints_per_course: 2,
        waypoint_spacing: 4.0,
        max_waypoints: 4,
        max_wall_angle_deg: 90.0,
        waypoints_out: Some(dir.join("waypoints.yaml")),
    };
    let report = mfnav_logeval::evaluate(&args).unwrap();
    mfnav_logeval::report::print_report(&report);
    assert_eq!(report.runs.len(), 2, "one run per seed");
    assert!(report.lidar_map_worst >= report.lidar_map_mean);
    let r = &report.runs[1];
    assert_eq!(
        report.start_index, 61,
        "the first corrected scan is bag scan 61"
    );
    assert_eq!(r.timing.scans, 400);
    assert!(r.lidar_map.used > 100, "{} relations", r.lidar_map.used);
    assert_eq!(r.lidar_map.used, report.odometry.used);
    // Over a window this short the benchmark's relations are short too, and
    // the MIT odometry is locally good in translation (its 1.7 m over the
    // whole log come from the long relations between revisits): lidar-map
    // must be better on both parts, and far better in absolute terms.
    assert!(
        r.lidar_map.trans_mean < 0.08 && r.lidar_map.trans_mean < report.odometry.trans_mean,
        "lidar-map {:.3} m vs odometry {:.3} m",
        r.lidar_map.trans_mean,
        report.odometry.trans_mean
    );
    assert!(
        r.lidar_map.rot_mean_deg < 0.8 * report.odometry.rot_mean_deg,
        "{} vs {} deg",
        r.lidar_map.rot_mean_deg,
        report.odometry.rot_mean_deg
    );
    let (l, o) = (
        r.vs_corrected.unwrap(),
        report.odometry_vs_corrected.unwrap(),
    );
    assert!(l.0 < 0.15 && l.0 * 5.0 < o.0, "{l:?} vs {o:?}");
    assert!(r.timing.real_time_factor > 1.0);
    // The waypoint comparison ran on two courses of two waypoints, with
    // wall distances measured from the map.
    let f = report.feedback.as_ref().expect("comparison");
    assert_eq!(f.waypoints.len(), 4);
    assert_eq!((f.courses, f.rows.len()), (2, 2));
    for w in &f.waypoints {
        match w.waypoint.constraint {
            mfnav_world::Constraint::Wall { d } => assert!((0.4..=2.0).contains(&d), "{d}"),
            other => panic!("{other:?}"),
        }
    }
    // Every scan cycle of an ON run either measured the active waypoint or
    // says why not; here the robot passes each waypoint, so some measure.
    assert!(f.measurements > 0.0, "{f:?}");
    assert!(
        f.no_measurement.values().all(|n| *n > 0.0),
        "a reason never seen is left out: {:?}",
        f.no_measurement
    );
    assert!(
        f.feedback_applied <= f.measurements,
        "{} fed back of {} measured",
        f.feedback_applied,
        f.measurements
    );
    // The heading noise the ON runs learnt: within the learner's bounds.
    let (mean, least) = f.heading_noise_scale;
    let min = mfnav_estimation::heading_noise::MIN_SCALE;
    assert!(
        (min..=1.0).contains(&least) && least <= mean && mean <= 1.0,
        "learnt heading noise x{mean} (smallest x{least})"
    );
    let loaded = mfnav_world::load_waypoints(dir.join("waypoints.yaml"), None).unwrap();
    assert_eq!(loaded.waypoints.len(), 4);
    let json = serde_json::to_value(r).unwrap();
    assert!(json["lidar_map"]["trans_mean"].as_f64().unwrap() < 0.15);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn eval_log_without_a_start_is_an_error() {
    let dir = temp_dir("nostart");
    let map = mit_map(&dir);
    let e = mfnav_logeval::evaluate(&EvalLogArgs {
        log: radish("mit-csail.clf"),
        map,
        relations: radish("mit-csail.relations"),
        corrected: None,
        start_index: None,
        start: None,
        count: Some(10),
        json: None,
        trajectory_out: None,
        particles: Some(100),
        beams: Some(30),
        config: None,
        seeds: mfnav_logeval::args::Seeds(vec![1]),
        feedback_seeds: 0,
        waypoints_per_course: 10,
        waypoint_spacing: 4.0,
        max_waypoints: 0,
        max_wall_angle_deg: 90.0,
        waypoints_out: None,
    })
    .unwrap_err();
    assert!(e.to_string().contains("--corrected"), "{e}");
    std::fs::remove_dir_all(dir).ok();
}
