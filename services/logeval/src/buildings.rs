//! Simulated replays through real buildings: a robot driven along the
//! SLAM-corrected trajectory of a building's log, its scans ray-cast in the
//! map built from that log, its odometry corrupted as wheel odometry is;
//! the estimator replays the result and is scored against the true path.
//!
//! The corrected logs of `shared/datasets/buildings` have no usable stamps
//! (zeros, six digits, negative values), so the drive sets its own clock:
//! the robot goes from one corrected pose to the next at most
//! [`DriveParams::speed`] and [`DriveParams::turn_rate`], the poses between
//! interpolated. What a seed draws ([`OdometryErrors`]): a translation
//! scale error and a rotation scale error up to +-5 %, a heading drift per
//! metre like the Intel robot's wheel odometry (tens of degrees over a
//! building), per-step noise, and stamps delivered in bursts (the Intel
//! odometry is stamped on arrival: samples 0.3 ms apart carrying 50 ms of
//! motion each).

use crate::replay::replay;
use crate::source::RawLog;
use crate::truth::load_corrected;
use mfnav_estimation::{
    Estimator, EstimatorCycle, EstimatorParams, INITIAL_COV, Mode, estimator_seed,
};
use mfnav_geom::{OdomSample, Point2, Pose2, Scan, normalize_angle};
use mfnav_logs::mapping::MapParams;
use mfnav_world::{OccupancyGrid, Waypoint, WaypointList};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use std::path::Path;

/// A building: its map and the path its robot drove.
#[derive(Debug, Clone)]
pub struct Building {
    /// Name (the log's file name without `-corrected.log.gz`).
    pub name: String,
    /// The map built from the corrected log.
    pub map: OccupancyGrid,
    /// The corrected robot poses, in file order.
    pub path: Vec<Pose2>,
    /// Beams of the log's laser (over 180 degrees).
    pub beams: usize,
}

/// Reads a building's corrected log and builds its map (0.05 m).
pub fn load_building(log: &Path) -> anyhow::Result<Building> {
    let cor = load_corrected(log)?;
    anyhow::ensure!(
        cor.lasers.len() >= 2,
        "{}: fewer than two scans",
        log.display()
    );
    let map = mfnav_logs::mapping::build_map(
        cor.lasers.iter().map(|l| (l.robot_pose(), &l.scan)),
        0.05,
        &MapParams::default(),
    )?;
    let name = log
        .file_name()
        .map(|f| {
            f.to_string_lossy()
                .replace("-corrected.log.gz", "")
                .replace(".log.gz", "")
        })
        .unwrap_or_default();
    Ok(Building {
        name,
        map,
        path: cor.lasers.iter().map(|l| l.robot_pose()).collect(),
        beams: cor.lasers[0].scan.ranges.len(),
    })
}

/// How the simulated robot drives and senses.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveParams {
    /// Top speed along the path, m/s.
    pub speed: f64,
    /// Top turn rate, rad/s.
    pub turn_rate: f64,
    /// Odometry rate, Hz.
    pub odom_hz: f64,
    /// Odometry samples per delivered burst (1: no bursts).
    pub burst: usize,
    /// Scans per second.
    pub scan_hz: f64,
    /// Longest range, metres; beyond it the scanner reports `range_max`
    /// (no return), as SICK scanners do.
    pub range_max: f32,
    /// Range noise standard deviation, metres.
    pub range_sigma: f64,
    /// Largest translation and rotation scale error drawn, fraction.
    pub max_scale_error: f64,
    /// Largest heading drift drawn, radians per metre driven.
    pub max_drift_per_m: f64,
}

impl Default for DriveParams {
    fn default() -> Self {
        Self {
            speed: 0.5,
            turn_rate: 0.6,
            odom_hz: 20.0,
            burst: 3,
            scan_hz: 5.0,
            range_max: 40.0,
            range_sigma: 0.01,
            max_scale_error: 0.05,
            max_drift_per_m: 1.0f64.to_radians(),
        }
    }
}

/// The odometry errors one seed drew.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct OdometryErrors {
    /// Translation scale error (fraction).
    pub scale: f64,
    /// Rotation scale error (fraction).
    pub rotation_scale: f64,
    /// Heading drift, radians per metre.
    pub drift_per_m: f64,
}

/// A drive: the log the estimator replays, and the truth at every scan.
#[derive(Debug, Clone)]
pub struct Drive {
    /// Scans and corrupted odometry, as a raw log.
    pub log: RawLog,
    /// True pose at every scan's stamp.
    pub truth: Vec<(u64, Pose2)>,
    /// What was drawn.
    pub errors: OdometryErrors,
}

/// The true pose at time `t` (seconds) along `path` with the times `at`.
fn pose_at(path: &[Pose2], at: &[f64], t: f64) -> Pose2 {
    let i = at.partition_point(|&a| a <= t).clamp(1, path.len() - 1);
    let (a, b) = (path[i - 1], path[i]);
    let span = (at[i] - at[i - 1]).max(1e-9);
    let u = ((t - at[i - 1]) / span).clamp(0.0, 1.0);
    Pose2::new(
        a.x + u * (b.x - a.x),
        a.y + u * (b.y - a.y),
        normalize_angle(a.yaw + u * normalize_angle(b.yaw - a.yaw)),
    )
}

/// Drives `b`'s path with the errors of `seed`.
pub fn simulate(b: &Building, seed: u64, p: &DriveParams) -> Drive {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0xB017_D146);
    let m = p.max_scale_error;
    let errors = OdometryErrors {
        scale: rng.random_range(-m..=m),
        rotation_scale: rng.random_range(-m..=m),
        drift_per_m: rng.random_range(-p.max_drift_per_m..=p.max_drift_per_m),
    };
    // The clock of the drive: each leg at the speed and turn-rate limits.
    let mut at = vec![0.0];
    for w in b.path.windows(2) {
        let d = w[0].position().distance(w[1].position());
        let r = normalize_angle(w[1].yaw - w[0].yaw).abs();
        at.push(at.last().copied().unwrap_or(0.0) + (d / p.speed).max(r / p.turn_rate).max(0.05));
    }
    let end = *at.last().unwrap_or(&0.0);
    let dt = 1.0 / p.odom_hz;
    let per_scan = (p.odom_hz / p.scan_hz).round().max(1.0) as usize;
    let noise = Normal::new(0.0, 1.0).expect("unit normal");
    let mut odom_pose = b.path[0];
    let mut prev = b.path[0];
    let (mut odom, mut scans, mut truth) = (Vec::new(), Vec::new(), Vec::new());
    let mut k = 0usize;
    let mut t = 0.0;
    while t < end {
        t += dt;
        k += 1;
        let now = pose_at(&b.path, &at, t);
        let delta = prev.between(now);
        let d = delta.x.hypot(delta.y);
        let s = 1.0 + errors.scale + 0.01 * noise.sample(&mut rng);
        let rot = delta.yaw * (1.0 + errors.rotation_scale)
            + errors.drift_per_m * d
            + 0.002 * d.sqrt() * noise.sample(&mut rng);
        odom_pose = odom_pose.compose(Pose2::new(delta.x * s, delta.y * s, rot));
        prev = now;
        let stamp = (t * 1e9) as u64;
        // Delivered in bursts: a burst's samples carry its last one's time.
        let burst = p.burst.max(1);
        let delivered = (k.div_ceil(burst) * burst) as f64 * dt;
        odom.push(OdomSample {
            seq: k as u64,
            stamp_ns: (delivered * 1e9) as u64 + (k % burst) as u64 * 300_000,
            pose: odom_pose,
            linear: d / dt,
            angular: delta.yaw / dt,
        });
        if k.is_multiple_of(per_scan) {
            scans.push(scan(b, now, stamp, scans.len() as u64, p, &mut rng));
            truth.push((stamp, now));
        }
    }
    // In time order, as a driver delivers them.
    odom.sort_by_key(|o| o.stamp_ns);
    Drive {
        log: RawLog {
            path: format!("{}-seed{seed}", b.name).into(),
            format: mfnav_logs::raw::LogFormat::Carmen,
            scans,
            odom,
            odom_from_laser: false,
            skipped: Default::default(),
            malformed: Default::default(),
        },
        truth,
        errors,
    }
}

/// One scan ray-cast from `pose` in the building's map.
fn scan(
    b: &Building,
    pose: Pose2,
    stamp_ns: u64,
    seq: u64,
    p: &DriveParams,
    rng: &mut Xoshiro256PlusPlus,
) -> Scan {
    let n = b.beams.max(2);
    let inc = std::f64::consts::PI / (n - 1) as f64;
    let noise = Normal::new(0.0, p.range_sigma.max(1e-9)).expect("finite sigma");
    let ranges = (0..n)
        .map(|i| {
            let a = pose.yaw - std::f64::consts::FRAC_PI_2 + i as f64 * inc;
            match b.map.raycast(pose.position(), a, p.range_max as f64) {
                Some(r) => ((r + noise.sample(rng)).max(0.0) as f32).min(p.range_max),
                None => p.range_max,
            }
        })
        .collect();
    Scan {
        seq,
        stamp_ns,
        angle_min: -std::f32::consts::FRAC_PI_2,
        angle_increment: inc as f32,
        range_min: 0.0,
        range_max: p.range_max,
        scan_time: 0.0,
        ranges,
        intensities: Vec::new(),
        mount: Pose2::default(),
    }
}

/// How one replay of a drive did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DriveScore {
    /// The seed.
    pub seed: u64,
    /// What the seed drew.
    pub errors: OdometryErrors,
    /// Mean position error at the scans, metres.
    pub mean_error_m: f64,
    /// Largest position error at the scans, metres.
    pub max_error_m: f64,
    /// Odometry alone, mean position error, metres.
    pub odometry_mean_error_m: f64,
    /// Scans replayed.
    pub scans: usize,
    /// Estimator CPU per scan, milliseconds.
    pub cpu_ms_per_scan: f64,
    /// LIDAR updates made while the estimator reported LOST (a false LOST
    /// stops the robot).
    pub lost_updates: u64,
    /// Lowest smoothed beam-match share of the run (-1 when never measured).
    pub lowest_beam_match: f64,
}

/// Replays `drive` through the estimator (lidar-map mode from the first
/// true pose) and scores it against the truth.
pub fn score_drive(
    b: &Building,
    drive: &Drive,
    params: &EstimatorParams,
    seed: u64,
) -> anyhow::Result<DriveScore> {
    let start = drive.truth.first().map(|t| t.1).unwrap_or_default();
    let params = EstimatorParams {
        mode: Mode::LidarMap,
        ..params.clone()
    };
    let waypoints = WaypointList {
        frame: "map".into(),
        switch_radius: 0.25,
        waypoints: vec![Waypoint {
            position: start.position(),
            constraint: mfnav_world::Constraint::None,
            wall_yaw: None,
            corner_yaws: None,
        }],
    };
    let est = Estimator::new(
        params,
        Some(b.map.clone()),
        waypoints,
        start,
        INITIAL_COV,
        estimator_seed(seed),
    )?;
    let mut cycle = EstimatorCycle::new(est, 0);
    let rp = replay(&drive.log, 0..drive.log.scans.len(), &mut cycle, |_, _| {})?;
    let errs: Vec<f64> = drive
        .truth
        .iter()
        .filter_map(|(t, truth)| {
            crate::waypoints::lookup(&rp.trajectory, *t)
                .map(|p| p.position().distance(truth.position()))
        })
        .collect();
    let odo = crate::source::odometry_trajectory(&drive.log, 0..drive.log.scans.len(), start);
    let odo_errs: Vec<f64> = drive
        .truth
        .iter()
        .filter_map(|(t, truth)| {
            crate::waypoints::lookup(&odo, *t).map(|p| p.position().distance(truth.position()))
        })
        .collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    Ok(DriveScore {
        seed,
        errors: drive.errors,
        mean_error_m: mean(&errs),
        max_error_m: errs.iter().copied().fold(0.0, f64::max),
        odometry_mean_error_m: mean(&odo_errs),
        scans: rp.scans,
        cpu_ms_per_scan: rp.cpu_ms_per_scan(),
        lost_updates: rp.counters.lost_updates,
        lowest_beam_match: crate::report::low_tail(&rp.beam_match).map_or(-1.0, |(lo, _)| lo),
    })
}

/// Where the path of a building goes (for reports): its length, metres.
pub fn path_length(b: &Building) -> f64 {
    b.path
        .windows(2)
        .map(|w| w[0].position().distance(w[1].position()))
        .sum()
}

/// The start of the path (for tests).
pub fn start_point(b: &Building) -> Point2 {
    b.path[0].position()
}
