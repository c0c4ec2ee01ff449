//! Aggregation of trial results per mode, like the paper's Tables 3 and 4.

use mfnav_trial::{Failure, Outcome, TrialResult};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Statistics of one waypoint over the trials of one mode that reached it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WaypointStats {
    /// Waypoint number, 1-based as in the paper.
    pub index: usize,
    /// Mean self-position error, metres (`None` without samples).
    pub loc_mean_m: Option<f64>,
    /// Sample standard deviation (n - 1) of the self-position error, metres
    /// (`None` with fewer than two samples).
    pub loc_std_m: Option<f64>,
    /// Mean waypoint estimation error, metres.
    pub wp_mean_m: Option<f64>,
    /// Sample standard deviation of the waypoint estimation error, metres.
    pub wp_std_m: Option<f64>,
    /// Trials that reached (switched away from) this waypoint.
    pub samples: usize,
}

/// Everything one mode (feedback on or off) of an experiment reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeReport {
    /// Whether the mutual feedback was on (the key under `runs`, not serialised).
    #[serde(skip)]
    pub feedback: bool,
    /// Trials run.
    pub trials: usize,
    /// Trials that reached the last waypoint.
    pub finished: usize,
    /// Failed trials by reason ([`failure_name`], or [`ABORTED`]), only
    /// reasons that occurred.
    pub failures: BTreeMap<String, usize>,
    /// Mean over the waypoints of the per-waypoint mean self-position error,
    /// metres (the paper's average row mu); waypoints without samples are left out.
    pub loc_error_mean_m: Option<f64>,
    /// Mean over the waypoints of the per-waypoint standard deviations, metres.
    pub loc_error_std_m: Option<f64>,
    /// Population standard deviation of the per-waypoint means, metres: how
    /// the paper's average-row sigma is computed (see [`crate::PAPER_AVERAGE_NOTE`]).
    pub loc_error_std_across_waypoints_m: Option<f64>,
    /// As `loc_error_mean_m`, for the waypoint estimation error.
    pub wp_error_mean_m: Option<f64>,
    /// As `loc_error_std_m`, for the waypoint estimation error.
    pub wp_error_std_m: Option<f64>,
    /// As `loc_error_std_across_waypoints_m`, for the waypoint estimation error.
    pub wp_error_std_across_waypoints_m: Option<f64>,
    /// One entry per waypoint of the course, in order.
    pub per_waypoint: Vec<WaypointStats>,
    /// Wall-clock time of this mode's trials, seconds (the only
    /// non-deterministic field; [`crate::to_json`] can leave it out).
    #[serde(default, skip_serializing_if = "crate::run::omit_wall_time")]
    pub wall_time_s: f64,
    /// The trials in trial order. Only the first keeps its trajectory (for
    /// the map figure); the others have it emptied. Not serialised.
    #[serde(skip)]
    pub results: Vec<TrialResult>,
}

impl ModeReport {
    /// The first trial of the mode (with its trajectory), if any ran.
    pub fn first_trial(&self) -> Option<&TrialResult> {
        self.results.first()
    }

    /// `"on"` or `"off"`.
    pub fn label(&self) -> &'static str {
        mode_label(self.feedback)
    }
}

/// `"on"` for feedback on, `"off"` for off (the keys under `runs`).
pub fn mode_label(feedback: bool) -> &'static str {
    if feedback { "on" } else { "off" }
}

/// The failure name of a trial that did not end: it panicked (a bug in a
/// stage; [`crate::run_experiment`] catches it), or its result was taken
/// before the end.
pub const ABORTED: &str = "aborted";

/// The name a failure is counted under: its serde name (`collision`,
/// `left_map`, `stuck`, `time_limit`).
pub fn failure_name(failure: Failure) -> &'static str {
    match failure {
        Failure::Collision => "collision",
        Failure::LeftMap => "left_map",
        Failure::Stuck => "stuck",
        Failure::TimeLimit => "time_limit",
    }
}

/// Mean of `values` (`None` when empty).
pub fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// Sample standard deviation (n - 1) of `values` (`None` with fewer than two).
pub fn sample_std(values: &[f64]) -> Option<f64> {
    if values.len() < 2 {
        return None;
    }
    let m = mean(values)?;
    let ss: f64 = values.iter().map(|v| (v - m) * (v - m)).sum();
    Some((ss / (values.len() - 1) as f64).sqrt())
}

/// Population standard deviation (n) of `values` (`None` when empty).
pub fn population_std(values: &[f64]) -> Option<f64> {
    let m = mean(values)?;
    let ss: f64 = values.iter().map(|v| (v - m) * (v - m)).sum();
    Some((ss / values.len() as f64).sqrt())
}

/// Aggregates the trials of one mode on a course of `waypoint_count`
/// waypoints. Records of a trial with an index outside the course are
/// ignored; a waypoint recorded twice by one trial counts once (the first).
pub fn aggregate_mode(
    feedback: bool,
    results: Vec<TrialResult>,
    waypoint_count: usize,
    wall_time_s: f64,
) -> ModeReport {
    let mut finished = 0;
    let mut failures = BTreeMap::new();
    for r in &results {
        match r.outcome {
            Outcome::Finished => finished += 1,
            Outcome::Failed(f) => *failures.entry(failure_name(f).to_owned()).or_insert(0) += 1,
            Outcome::Running => *failures.entry(ABORTED.to_owned()).or_insert(0) += 1,
        }
    }
    let mut loc: Vec<Vec<f64>> = vec![Vec::new(); waypoint_count];
    let mut wp: Vec<Vec<f64>> = vec![Vec::new(); waypoint_count];
    for r in &results {
        let mut seen = vec![false; waypoint_count];
        for rec in &r.waypoints {
            if rec.index < waypoint_count && !seen[rec.index] {
                seen[rec.index] = true;
                loc[rec.index].push(rec.loc_error_m);
                wp[rec.index].push(rec.wp_error_m);
            }
        }
    }
    let per_waypoint: Vec<WaypointStats> = (0..waypoint_count)
        .map(|i| WaypointStats {
            index: i + 1,
            loc_mean_m: mean(&loc[i]),
            loc_std_m: sample_std(&loc[i]),
            wp_mean_m: mean(&wp[i]),
            wp_std_m: sample_std(&wp[i]),
            samples: loc[i].len(),
        })
        .collect();
    let column = |f: fn(&WaypointStats) -> Option<f64>| -> Vec<f64> {
        per_waypoint.iter().filter_map(f).collect()
    };
    let loc_means = column(|s| s.loc_mean_m);
    let wp_means = column(|s| s.wp_mean_m);
    ModeReport {
        feedback,
        trials: results.len(),
        finished,
        failures,
        loc_error_mean_m: mean(&loc_means),
        loc_error_std_m: mean(&column(|s| s.loc_std_m)),
        loc_error_std_across_waypoints_m: population_std(&loc_means),
        wp_error_mean_m: mean(&wp_means),
        wp_error_std_m: mean(&column(|s| s.wp_std_m)),
        wp_error_std_across_waypoints_m: population_std(&wp_means),
        per_waypoint,
        wall_time_s,
        results,
    }
}
