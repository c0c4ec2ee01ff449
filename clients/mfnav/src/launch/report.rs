//! The run's report: the final table and the `--report` JSON.

use super::monitor::{RunMonitor, WaypointError};
use serde::Serialize;
use std::collections::BTreeMap;

/// The run's report (`--report`).
#[derive(Debug, Serialize)]
pub struct Report {
    /// The descriptor that was run.
    pub descriptor: String,
    /// The namespace.
    pub namespace: String,
    /// lockstep or realtime.
    pub mode: &'static str,
    /// Mutual feedback on?
    pub feedback: bool,
    /// The seed.
    pub seed: u64,
    /// True when the last waypoint was reached.
    pub finished: bool,
    /// Why the run ended: finished, collision, failed, time_limit,
    /// interrupted, or `process_failed: <name> ...`.
    pub reason: String,
    /// Waypoints reached.
    pub waypoints_reached: usize,
    /// Waypoints of the course.
    pub waypoint_count: u32,
    /// Simulated (or log) time at the end, seconds.
    pub sim_time_s: f64,
    /// Wall-clock time of the run, seconds.
    pub wall_time_s: f64,
    /// Errors at each reached waypoint (where ground truth is known).
    pub waypoints: Vec<WaypointError>,
    /// Mean localisation error over the reached waypoints, metres.
    pub loc_error_mean_m: Option<f64>,
    /// Mean waypoint error over the reached waypoints, metres.
    pub wp_error_mean_m: Option<f64>,
    /// The last true pose `[x, y, yaw]`, where known.
    pub final_truth: Option<[f64; 3]>,
    /// The last believed pose `[x, y, yaw]`.
    pub final_believed: Option<[f64; 3]>,
    /// Restarts per process.
    pub restarts: BTreeMap<String, u32>,
}

/// What the report says besides what the monitor saw.
pub struct RunFacts<'a> {
    /// The descriptor's path.
    pub descriptor: String,
    /// The namespace.
    pub namespace: String,
    /// lockstep or realtime.
    pub mode: &'static str,
    /// Feedback on?
    pub feedback: bool,
    /// The seed.
    pub seed: u64,
    /// Finished?
    pub finished: bool,
    /// Why it ended.
    pub reason: String,
    /// Wall time, seconds.
    pub wall_time_s: f64,
    /// Restarts per process.
    pub restarts: BTreeMap<String, u32>,
    /// What was observed.
    pub monitor: &'a RunMonitor,
}

impl Report {
    /// The report of a run.
    pub fn new(f: RunFacts<'_>) -> Self {
        let m = f.monitor;
        // A run counts as finished only if the launcher saw the course's
        // last waypoint passed: a navigator saying "finished" about a course
        // this run never drove is not a success.
        let finished = f.finished && m.waypoint_count > 0 && m.active() >= m.waypoint_count;
        let reason = if f.finished && !finished {
            format!(
                "the navigator reported finished, but this run saw {} of {} waypoints passed",
                m.active().min(m.waypoint_count),
                m.waypoint_count
            )
        } else {
            f.reason
        };
        let mean = |g: fn(&WaypointError) -> f64| {
            (!m.reached.is_empty())
                .then(|| m.reached.iter().map(g).sum::<f64>() / m.reached.len() as f64)
        };
        Report {
            descriptor: f.descriptor,
            namespace: f.namespace,
            mode: f.mode,
            feedback: f.feedback,
            seed: f.seed,
            finished,
            reason,
            waypoints_reached: m.reached.len(),
            waypoint_count: m.waypoint_count,
            sim_time_s: m.sim_time_ns as f64 * 1e-9,
            wall_time_s: f.wall_time_s,
            loc_error_mean_m: mean(|w| w.loc_error_m),
            wp_error_mean_m: mean(|w| w.wp_error_m),
            waypoints: m.reached.clone(),
            final_truth: m.truth.map(|p| [p.x, p.y, p.yaw]),
            final_believed: m.believed.map(|p| [p.x, p.y, p.yaw]),
            restarts: f.restarts,
        }
    }

    /// The final table as text.
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "\n{} ({} mode, feedback {}, seed {}): {} — {} of {} waypoints, {:.1} s simulated in {:.1} s",
            self.descriptor,
            self.mode,
            if self.feedback { "on" } else { "off" },
            self.seed,
            self.reason,
            self.waypoints_reached,
            self.waypoint_count,
            self.sim_time_s,
            self.wall_time_s
        );
        if self.waypoints.is_empty() {
            return out;
        }
        let _ = writeln!(
            out,
            "  waypoint   sim time   localisation error   waypoint error"
        );
        for w in &self.waypoints {
            let _ = writeln!(
                out,
                "  {:>8}   {:>7.1} s   {:>16.3} m   {:>12.3} m",
                w.index, w.sim_time_s, w.loc_error_m, w.wp_error_m
            );
        }
        if let (Some(l), Some(w)) = (self.loc_error_mean_m, self.wp_error_mean_m) {
            let _ = writeln!(
                out,
                "  {:>8}   {:>9}   {:>16.3} m   {:>12.3} m",
                "mean", "", l, w
            );
        }
        out
    }
}
