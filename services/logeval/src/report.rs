//! What `mfnav eval-log` reports: the scores, the timing, the feedback comparison, and their printing.

use mfnav_estimation::EstimatorParams;
use mfnav_geom::Pose2;
use mfnav_logs::relations::RelationStats;
use serde::Serialize;

use crate::replay::Replay;
use crate::truth::CorrectedPose;
use crate::waypoints::PlacedWaypoint;

/// The relation scores of one trajectory, as reported.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Score {
    /// Relations scored.
    pub used: usize,
    /// Relations skipped (outside the replayed window).
    pub skipped: usize,
    /// Mean translational error, metres.
    pub trans_mean: f64,
    /// Its standard deviation, metres.
    pub trans_std: f64,
    /// Mean rotational error, degrees.
    pub rot_mean_deg: f64,
    /// Its standard deviation, degrees.
    pub rot_std_deg: f64,
}

impl From<&RelationStats> for Score {
    fn from(s: &RelationStats) -> Self {
        Self {
            used: s.used,
            skipped: s.skipped,
            trans_mean: s.trans_mean,
            trans_std: s.trans_std,
            rot_mean_deg: s.rot_mean.to_degrees(),
            rot_std_deg: s.rot_std.to_degrees(),
        }
    }
}

/// Timing of a replay.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Timing {
    /// Scans replayed.
    pub scans: usize,
    /// Filter updates: LIDAR updates, or motion updates when there were none.
    pub updates: u64,
    /// Estimator CPU time, seconds.
    pub cpu_s: f64,
    /// CPU per filter update, milliseconds.
    pub cpu_ms_per_update: f64,
    /// CPU per scan cycle, milliseconds.
    pub cpu_ms_per_scan: f64,
    /// Log seconds replayed.
    pub log_s: f64,
    /// Log time over CPU time.
    pub real_time_factor: f64,
}

impl From<&Replay> for Timing {
    fn from(r: &Replay) -> Self {
        Self {
            scans: r.scans,
            updates: r
                .lidar_updates
                .max(r.motion_updates * (r.lidar_updates == 0) as u64),
            cpu_s: r.cpu_s,
            cpu_ms_per_update: r.cpu_ms_per_update(),
            cpu_ms_per_scan: r.cpu_ms_per_scan(),
            log_s: r.log_s,
            real_time_factor: r.real_time_factor(),
        }
    }
}

/// Mean and standard deviation over the runs at one waypoint.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct WaypointRow {
    /// Waypoint number, 1-based.
    pub number: usize,
    /// Self-position error, feedback OFF: mean, std (m).
    pub off_pose: (f64, f64),
    /// Self-position error, feedback ON: mean, std (m).
    pub on_pose: (f64, f64),
    /// Waypoint error, feedback OFF: mean, std (m).
    pub off_waypoint: (f64, f64),
    /// Waypoint error, feedback ON: mean, std (m).
    pub on_waypoint: (f64, f64),
}

/// The feedback ON/OFF comparison on one log.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FeedbackComparison {
    /// Courses (of `waypoints_per_course` waypoints each).
    pub courses: usize,
    /// Seeds per course and setting.
    pub seeds: usize,
    /// The generated waypoints (position, d, stamp), all courses in order.
    pub waypoints: Vec<PlacedWaypoint>,
    /// Per waypoint rows (Table 3 and 4 of the paper).
    pub rows: Vec<WaypointRow>,
    /// Average over waypoints of (mean, std) of the self-position error: OFF.
    pub off_pose_avg: (f64, f64),
    /// The same with feedback ON.
    pub on_pose_avg: (f64, f64),
    /// Average over waypoints of (mean, std) of the waypoint error: OFF.
    pub off_waypoint_avg: (f64, f64),
    /// The same with feedback ON.
    pub on_waypoint_avg: (f64, f64),
    /// Feedback corrections applied per ON run (mean).
    pub feedback_applied: f64,
    /// Measurements the plausibility gate rejected per ON run (mean): the
    /// wall fitted implied a correction beyond `gate_sigmas` (a wrong wall).
    pub implausible_rejected: f64,
    /// Cycles per ON run (mean) whose only walls near the waypoint crossed
    /// its `wall_yaw` (the wall-direction gate, `wall_angle_gate`).
    pub wrong_wall_rejected: f64,
    /// Measurements per ON run (mean) not fed back because the pose was
    /// too uncertain (`max_pose_sigma`).
    pub too_uncertain: f64,
    /// Measurements of the active waypoint per ON run (mean), fed back or
    /// not.
    pub measurements: f64,
    /// Scan cycles per ON run (mean) that measured no waypoint, by reason
    /// (`TooFar`, `NoWallNear`, `Implausible`, ...; the estimator's
    /// `NoMeasurement`); a reason never seen is left out.
    pub no_measurement: std::collections::BTreeMap<String, f64>,
    /// Heading measurements applied per ON run (`paper+heading` only).
    pub heading_applied: f64,
    /// Heading measurements the heading gates rejected per ON run.
    pub heading_rejected: f64,
    /// The factor on the motion model's heading noise each ON run had
    /// learnt from the walls by its end (`Estimator::heading_noise_scale`):
    /// (mean, smallest) over the ON runs; 1 is the configured model.
    pub heading_noise_scale: (f64, f64),
    /// CPU per scan cycle in the ON runs, milliseconds.
    pub on_cpu_ms_per_scan: f64,
}

/// Everything `eval-log` reports.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct EvalReport {
    /// The raw log.
    pub log: String,
    /// Raw scans in it.
    pub log_scans: usize,
    /// First replayed raw scan.
    pub start_index: usize,
    /// Initial pose (map frame).
    pub initial: Pose2,
    /// The laser's pose on the robot, from the log's transforms (identity
    /// when the log has none).
    pub laser_mount: Pose2,
    /// Messages skipped while reading, by topic or message name.
    pub skipped: std::collections::BTreeMap<String, usize>,
    /// The estimator parameters of the lidar-map runs.
    pub params: EstimatorParams,
    /// One lidar-map run per seed.
    pub runs: Vec<SeedRun>,
    /// Over the seeds: mean of the mean translational relation errors, m.
    pub lidar_map_mean: f64,
    /// The worst seed's mean translational relation error, m.
    pub lidar_map_worst: f64,
    /// The worst seed's largest position error against the corrected
    /// poses, m (`None` without `--corrected`).
    pub lidar_map_worst_max_error: Option<f64>,
    /// Odometry alone over the same window.
    pub odometry: Score,
    /// The same for odometry alone: (mean, max) metres.
    pub odometry_vs_corrected: Option<(f64, f64)>,
    /// The waypoint feedback comparison, when run.
    pub feedback: Option<FeedbackComparison>,
}

/// One seed's lidar-map replay.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SeedRun {
    /// The seed.
    pub seed: u64,
    /// Its relation scores.
    pub lidar_map: Score,
    /// Absolute position error against the corrected (SLAM) poses in the
    /// window: (mean, max) metres; `None` without `--corrected`.
    pub vs_corrected: Option<(f64, f64)>,
    /// Its timing.
    pub timing: Timing,
    /// The estimator's counters (kidnaps, recoveries, injected particles...).
    pub counters: mfnav_estimation::Counters,
    /// Localisation health over the run: (lowest, 5th percentile) of the
    /// smoothed beam-match share; `None` when never measured.
    pub beam_match: Option<(f64, f64)>,
}

/// (lowest, 5th percentile) of a health series.
pub(crate) fn low_tail(v: &[f64]) -> Option<(f64, f64)> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    Some((s[0], s[(s.len() - 1) / 20]))
}

/// Mean and population standard deviation (NaN for no values).
pub(crate) fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
    (m, var.sqrt())
}

/// Position error of `traj` at the corrected poses it covers: (mean, max).
pub fn error_vs_corrected(traj: &[(u64, Pose2)], corrected: &[CorrectedPose]) -> (f64, f64) {
    let (t0, t1) = match (traj.first(), traj.last()) {
        (Some(a), Some(b)) => (a.0, b.0),
        _ => return (f64::NAN, f64::NAN),
    };
    let errs: Vec<f64> = corrected
        .iter()
        .filter(|c| (t0..=t1).contains(&c.stamp_ns))
        .filter_map(|c| {
            crate::waypoints::lookup(traj, c.stamp_ns)
                .map(|p| p.position().distance(c.pose.position()))
        })
        .collect();
    let max = errs.iter().copied().fold(f64::NAN, f64::max);
    (mean_std(&errs).0, max)
}

/// Prints the report as tables.
pub fn print_report(r: &EvalReport) {
    println!(
        "{}: {} scans, replayed from scan {} at ({:.3}, {:.3}, {:.1} deg)",
        r.log,
        r.log_scans,
        r.start_index,
        r.initial.x,
        r.initial.y,
        r.initial.yaw.to_degrees()
    );
    let m = r.laser_mount;
    println!(
        "laser mount ({:.3}, {:.3}, {:.1} deg){}",
        m.x,
        m.y,
        m.yaw.to_degrees(),
        if m == Pose2::default() {
            " (none in the log: identity)"
        } else {
            " from the log's transforms"
        }
    );
    if !r.skipped.is_empty() {
        let s: Vec<String> = r.skipped.iter().map(|(k, v)| format!("{k}: {v}")).collect();
        println!("skipped while reading: {}", s.join(", "));
    }
    println!(
        "relation error         used  trans mean  trans std  rot mean  rot std   vs corrected mean / max   CPU per update"
    );
    for run in &r.runs {
        let s = &run.lidar_map;
        println!(
            "lidar-map seed {:<5} {:>6}  {:>8.3} m  {:>7.3} m  {:>6.2} d  {:>5.2} d   {:>22}   {:>6.2} ms",
            run.seed,
            s.used,
            s.trans_mean,
            s.trans_std,
            s.rot_mean_deg,
            s.rot_std_deg,
            run.vs_corrected
                .map_or("-".to_string(), |(m, x)| format!("{m:.3} / {x:.3} m")),
            run.timing.cpu_ms_per_update
        );
        print_counters(run);
    }
    let s = &r.odometry;
    println!(
        "{:<20} {:>6}  {:>8.3} m  {:>7.3} m  {:>6.2} d  {:>5.2} d   {:>22}",
        "odometry",
        s.used,
        s.trans_mean,
        s.trans_std,
        s.rot_mean_deg,
        s.rot_std_deg,
        r.odometry_vs_corrected
            .map_or("-".to_string(), |(m, x)| format!("{m:.3} / {x:.3} m"))
    );
    println!(
        "lidar-map over {} seeds: mean {:.3} m, worst seed {:.3} m{}",
        r.runs.len(),
        r.lidar_map_mean,
        r.lidar_map_worst,
        r.lidar_map_worst_max_error
            .map_or(String::new(), |x| format!(
                ", worst max error vs corrected {x:.3} m"
            ))
    );
    if let Some(t) = r.runs.first().map(|run| &run.timing) {
        println!(
            "lidar-map: {} scans, {} filter updates, {:.2} ms CPU per update ({:.2} ms per scan), {:.1} s CPU for {:.1} s of log: {:.1}x real time (first seed)",
            t.scans,
            t.updates,
            t.cpu_ms_per_update,
            t.cpu_ms_per_scan,
            t.cpu_s,
            t.log_s,
            t.real_time_factor
        );
    }
    if let Some(f) = &r.feedback {
        print_feedback(f);
    }
}

/// The counters line under a seed's row.
fn print_counters(run: &SeedRun) {
    let c = &run.counters;
    println!(
        "    kidnaps {} recoveries {} injected {} odom rejected {} resamples {} lost {} ({} updates) beam match min / p5 {}",
        c.kidnaps,
        c.recoveries,
        c.injected,
        c.odom_rejected,
        c.resamples,
        c.lost_events,
        c.lost_updates,
        run.beam_match
            .map_or("-".to_string(), |(lo, p5)| format!("{lo:.2} / {p5:.2}"))
    );
}

/// The waypoint feedback tables.
fn print_feedback(f: &FeedbackComparison) {
    println!(
        "waypoint feedback, dead-reckoning mode: {} waypoints, {} courses x {} seeds per setting",
        f.waypoints.len(),
        f.courses,
        f.seeds
    );
    println!("waypoint    self-position error (m)         waypoint error (m)");
    println!("            OFF mu  sigma   ON mu  sigma    OFF mu  sigma   ON mu  sigma");
    for w in &f.rows {
        println!(
            "{:>8}    {:>6.2} {:>6.2}  {:>6.2} {:>6.2}    {:>6.2} {:>6.2}  {:>6.2} {:>6.2}",
            w.number,
            w.off_pose.0,
            w.off_pose.1,
            w.on_pose.0,
            w.on_pose.1,
            w.off_waypoint.0,
            w.off_waypoint.1,
            w.on_waypoint.0,
            w.on_waypoint.1
        );
    }
    println!(
        "{:>8}    {:>6.2} {:>6.2}  {:>6.2} {:>6.2}    {:>6.2} {:>6.2}  {:>6.2} {:>6.2}",
        "average",
        f.off_pose_avg.0,
        f.off_pose_avg.1,
        f.on_pose_avg.0,
        f.on_pose_avg.1,
        f.off_waypoint_avg.0,
        f.off_waypoint_avg.1,
        f.on_waypoint_avg.0,
        f.on_waypoint_avg.1
    );
    println!(
        "{:.1} feedback corrections per ON run, {:.3} ms CPU per scan; per ON run the gates rejected {:.1} implausible walls and {:.1} crossing walls, {:.1} measurements were not fed back (pose too uncertain); heading measurements {:.1} applied, {:.1} rejected",
        f.feedback_applied,
        f.on_cpu_ms_per_scan,
        f.implausible_rejected,
        f.wrong_wall_rejected,
        f.too_uncertain,
        f.heading_applied,
        f.heading_rejected
    );
    println!("{}", measurement_line(f));
}

/// How often the ON runs measured the waypoint, why they did not, and the
/// heading noise they learnt from the walls.
pub fn measurement_line(f: &FeedbackComparison) -> String {
    let reasons: Vec<String> = f
        .no_measurement
        .iter()
        .map(|(reason, n)| format!("{reason} {n:.1}"))
        .collect();
    format!(
        "per ON run {:.1} waypoint measurements, {:.1} fed back; cycles without one: {}; learnt heading noise x{:.2} (smallest x{:.2})",
        f.measurements,
        f.feedback_applied,
        if reasons.is_empty() {
            "none".to_string()
        } else {
            reasons.join(", ")
        },
        f.heading_noise_scale.0,
        f.heading_noise_scale.1
    )
}
