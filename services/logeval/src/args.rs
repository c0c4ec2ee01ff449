//! The arguments of `mfnav eval-log`.

use std::path::PathBuf;

use mfnav_geom::Pose2;

/// Arguments of `mfnav eval-log`.
#[derive(Debug, Clone, clap::Args)]
pub struct EvalLogArgs {
    /// Raw log to replay (ROS 1 bag, or CARMEN `.clf`/`.log`/`.gz`).
    #[arg(long)]
    pub log: PathBuf,
    /// Map for `lidar-map` mode (map_server YAML, e.g. from `mfnav map build`).
    #[arg(long)]
    pub map: PathBuf,
    /// Ground-truth relations (Freiburg benchmark format).
    #[arg(long)]
    pub relations: PathBuf,
    /// Corrected CARMEN log: the replay starts at its first scan, found in
    /// the raw log by its ranges, with its pose; the waypoint comparison
    /// uses its poses as the reference.
    #[arg(long)]
    pub corrected: Option<PathBuf>,
    /// Without `--corrected`: index of the raw scan to start at.
    #[arg(long)]
    pub start_index: Option<usize>,
    /// Without `--corrected`: initial pose `x,y,yaw` in the map frame.
    #[arg(long)]
    pub start: Option<Pose2>,
    /// Replay at most this many scans (default: to the end of the log).
    #[arg(long)]
    pub count: Option<usize>,
    /// Write the results here as JSON (`-`: standard output, instead of the tables).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write each seed's estimated trajectory in TUM format (`t x y z qx qy
    /// qz qw` per line, as the `evo` tools read it) to `PATH.seed<N>.tum`.
    #[arg(long)]
    pub trajectory_out: Option<PathBuf>,
    /// Pose particles (default: the estimator's, `pose.particles`).
    #[arg(long)]
    pub particles: Option<usize>,
    /// Beams per LIDAR update (default: the estimator's, `lidar.max_beams`).
    #[arg(long)]
    pub beams: Option<usize>,
    /// TOML file whose `[estimator]` table sets the estimator parameters
    /// (the mode is forced per run; `--particles`/`--beams` override).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Seeds of the lidar-map replay: one (`3`), a range (`1-5`) or a list
    /// (`1,4,9`); the report gives every seed, the mean and the worst.
    #[arg(long, default_value = "1", value_parser = parse_seeds)]
    pub seeds: Seeds,
    /// Seeds per course and feedback setting of the waypoint comparison
    /// (dead-reckoning mode, feedback on and off; 0 skips it; needs
    /// `--corrected`).
    #[arg(long, default_value_t = 3)]
    pub feedback_seeds: usize,
    /// Waypoints per course of the comparison: the waypoints along the
    /// replayed path are cut into courses of this many, each driven from the
    /// corrected pose at the previous course's end. The paper's course has
    /// 10; the Radish robots' wheel odometry drifts in heading so fast that
    /// after about 20 m dead reckoning is off by more than the walls'
    /// distance, so the default is 5 at 4 m.
    #[arg(long, default_value_t = 5)]
    pub waypoints_per_course: usize,
    /// Path length between generated waypoints, metres.
    #[arg(long, default_value_t = crate::waypoints::WaypointGenParams::default().spacing)]
    pub waypoint_spacing: f64,
    /// At most this many waypoints (0: along the whole replayed path).
    #[arg(long, default_value_t = 0)]
    pub max_waypoints: usize,
    /// Only walls running within this many degrees of the robot's heading
    /// (beside the path, like corridor walls); 90 accepts any.
    #[arg(long, default_value_t = 90.0)]
    pub max_wall_angle_deg: f64,
    /// Write the generated waypoints here (YAML).
    #[arg(long)]
    pub waypoints_out: Option<PathBuf>,
}

/// A set of seeds from the command line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Seeds(pub Vec<u64>);

/// Parses `3`, `1-5` or `1,4,9`.
pub fn parse_seeds(s: &str) -> Result<Seeds, String> {
    let bad = || format!("{s:?}: expected a seed (3), a range (1-5) or a list (1,4,9)");
    let mut out = Vec::new();
    for part in s.split(',') {
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b): (u64, u64) = (
                    a.trim().parse().map_err(|_| bad())?,
                    b.trim().parse().map_err(|_| bad())?,
                );
                if a > b || b - a > 1000 {
                    return Err(bad());
                }
                out.extend(a..=b);
            }
            None => out.push(part.trim().parse().map_err(|_| bad())?),
        }
    }
    Ok(Seeds(out))
}
