//! The estimator facade: both particle filters, the mutual feedback and the
//! waypoint sequencing behind three input methods (`on_odom`, `on_gnss`,
//! `on_scan`). The estimator process and the in-process experiment runner
//! both drive exactly this type.

use crate::constraint::{self, NoMeasurement, WallMeasurement};
use crate::field::{BeamSet, LikelihoodField};
use crate::heading_noise::HeadingNoiseLearner;
use crate::params::{EstimatorParams, Mode};
use crate::pose_filter::{PoseFilter, PoseParticle};
use crate::stamps::{StampGuard, StampVerdict};
use crate::waypoint_filter::{WaypointFilter, WaypointParticle};
use mfnav_geom::{BeamDirections, Gaussian2, OdomSample, Point2, Pose2, ScanView, normalize_angle};
use mfnav_world::{Constraint, OccupancyGrid, SequenceEvent, Sequencer, WaypointList};
use nalgebra::{Matrix2, Vector2};
use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};

/// Why an [`Estimator`] could not be built or (re)initialised.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimatorError {
    /// `mode = "lidar-map"` was configured without a map.
    #[error("mode lidar-map needs a map, none was given")]
    MapRequired,
    /// The map cannot be used (zero size or resolution).
    #[error("unusable map: {0}")]
    BadMap(String),
    /// A parameter is out of range.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParam {
        /// Dotted key, as in the config file.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The initial pose or covariance is not finite.
    #[error("initial pose or covariance is not finite")]
    InvalidInitialPose,
    /// Global initialisation needs a map with free cells.
    #[error("global initialisation needs a map with free space")]
    NoFreeSpace,
}

/// A GNSS position fix in the map frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GnssFix {
    /// Time of the fix, nanoseconds on the producer's clock.
    pub stamp_ns: u64,
    /// Position of `base_link` in the map frame, metres.
    pub position: Point2,
    /// Covariance of the position, m^2.
    pub cov: [[f64; 2]; 2],
}

/// What [`Estimator::on_odom`] did with a reading.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum OdomOutcome {
    /// First reading: it only sets the reference.
    First,
    /// Integrated into the pending motion; below the update thresholds.
    Accumulated,
    /// The pending motion crossed `update_min_d`/`update_min_a` and the
    /// particles were moved (a correction is now due).
    Predicted,
    /// The step was longer than physically possible in the elapsed time:
    /// not integrated; the particles were spread (kidnap).
    Kidnapped {
        /// Length of the step, metres.
        step: f64,
        /// Longest plausible step, metres.
        allowed: f64,
        /// Rotation of the step, radians.
        turn: f64,
    },
    /// The stamp is older than the previous reading's: rejected.
    RejectedTimeBackwards,
    /// The stamp is implausibly far after the previous reading's (held
    /// until the next reading confirms or refutes it): rejected.
    RejectedImplausibleStamp,
    /// The reading repeats the last one (same stamp and pose, a re-sent
    /// sample): ignored.
    Repeated,
    /// The readings before this one were rejected but agree with it: the
    /// stream's earlier time was the outlier. This reading is the new
    /// reference (no motion is integrated across the discontinuity).
    Reanchored,
    /// The pose is not finite: rejected.
    RejectedInvalid,
}

/// What [`Estimator::on_gnss`] did with a fix.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum GnssOutcome {
    /// GNSS is disabled in the configuration.
    Disabled,
    /// The particles were re-weighted by the fix.
    Applied {
        /// The filter resampled afterwards.
        resampled: bool,
        /// All weights had collapsed and were reset.
        recovered: bool,
    },
    /// Farther from the pose estimate than the gate allows.
    RejectedOutlier {
        /// Squared Mahalanobis distance of the fix.
        mahalanobis_sq: f64,
    },
    /// Not finite or a covariance that is not positive definite.
    RejectedInvalid,
    /// Older than the previous fix.
    RejectedTimeBackwards,
    /// Implausibly far after the previous fix.
    RejectedImplausibleStamp,
}

/// The self-position estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseEstimate {
    /// Believed pose of `base_link` in `map` (filter mean plus the odometry
    /// not yet applied to the particles).
    pub mean: Pose2,
    /// Covariance of (x, y, yaw).
    pub cov: [[f64; 3]; 3],
    /// Number of particles.
    pub particles: usize,
    /// Effective sample size.
    pub ess: f64,
    /// How well the estimate is supported by the scans.
    pub health: Health,
}

/// Localisation health (see `HealthParams`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Health {
    /// Smoothed share of the beams the map explains at the estimated pose,
    /// 0..1; negative when not measured (dead reckoning, or no LIDAR update
    /// yet).
    pub beam_match: f64,
    /// Share of the particles' weight in the hypothesis reported (the
    /// heaviest cluster in `lidar-map` mode; 1 otherwise). Low when the
    /// filter hesitates between places.
    pub hypothesis_weight: f64,
    /// The scans no longer support the estimate: `beam_match` fell below
    /// `health.lost_below` and has not yet risen above `health.found_above`.
    pub lost: bool,
}

impl Default for Health {
    /// Not measured, one hypothesis, not lost.
    fn default() -> Self {
        Self {
            beam_match: -1.0,
            hypothesis_weight: 1.0,
            lost: false,
        }
    }
}

/// Progress of one waypoint along the course.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum WaypointStatus {
    /// Not yet active.
    Pending,
    /// The waypoint the robot is driving to.
    Active,
    /// Reached (the switching rule fired).
    Reached,
    /// Passed over by [`Estimator::skip_active`].
    Skipped,
}

/// One waypoint as the estimator sees it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WaypointState {
    /// Nominal position from the waypoint file, map frame.
    pub nominal: Point2,
    /// Corrected position (believed map frame) and its covariance; for a
    /// pending waypoint the nominal one with the current pose spread, for a
    /// reached one the estimate at the moment it was reached.
    pub corrected: Gaussian2,
    /// The geometric constraint it carries.
    pub constraint: Constraint,
    /// Where it is in the course.
    pub status: WaypointStatus,
}

/// Why a scan was not used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ScanRejection {
    /// The stamp is older than the previous scan's.
    TimeWentBackwards,
    /// The stamp is implausibly far after the previous scan's (see
    /// [`crate::StampGuard`]).
    ImplausibleStamp,
    /// Non-finite angles or no beams.
    Malformed,
}

/// Summary of the waypoint measurement of one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeasurementSummary {
    /// Index of the waypoint measured.
    pub waypoint: usize,
    /// The measured position `D`, believed frame.
    pub measured: Point2,
    /// The foot point `q` (corner: the wall intersection).
    pub foot: Point2,
    /// 1 for a wall, 2 for a corner.
    pub walls: usize,
}

/// What the pose feedback did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FeedbackReport {
    /// Change of the pose mean position, metres.
    pub shift: Point2,
    /// Its length, metres.
    pub distance: f64,
    /// Change of the pose mean yaw, radians.
    pub yaw_shift: f64,
    /// Effective sample size the full re-weighting would have left in one
    /// step (below `feedback_min_ess` it was applied progressively).
    pub ess_after_reweight: f64,
    /// Tempered stages of the progressive correction (1 = one step).
    pub stages: usize,
    /// The unconstrained direction (along a single wall, as fitted in the
    /// believed frame) along which the pose was left alone; `None` for a
    /// corner, which constrains both directions.
    pub free_direction: Option<Point2>,
    /// The heading the wall measured (map frame, radians) and its standard
    /// deviation, when the heading feedback applied one.
    pub heading: Option<(f64, f64)>,
}

/// Running counters of an estimator, all since construction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Counters {
    /// Scans received.
    pub scans: u64,
    /// Scans rejected (time backwards, malformed).
    pub scans_rejected: u64,
    /// Odometry readings received.
    pub odom: u64,
    /// Odometry readings rejected (time backwards or implausible, not finite).
    pub odom_rejected: u64,
    /// Odometry readings ignored as repeats of the last one.
    pub odom_repeated: u64,
    /// Samples (odometry, scans, GNSS) rejected for an implausible stamp.
    pub stamps_implausible: u64,
    /// Streams re-anchored after their earlier time proved an outlier.
    pub stamp_reanchors: u64,
    /// Odometry jumps handled as kidnaps.
    pub kidnaps: u64,
    /// Motion updates of the particles.
    pub motion_updates: u64,
    /// LIDAR likelihood-field corrections.
    pub lidar_updates: u64,
    /// GNSS corrections applied.
    pub gnss_updates: u64,
    /// GNSS fixes rejected.
    pub gnss_rejected: u64,
    /// Pose filter resamplings.
    pub resamples: u64,
    /// Weight collapses recovered.
    pub recoveries: u64,
    /// Random particles injected.
    pub injected: u64,
    /// Waypoint measurements found.
    pub measurements: u64,
    /// Cycles without measurement, per reason, indexed by
    /// [`NoMeasurement::index`].
    pub no_measurement: [u64; NoMeasurement::ALL.len()],
    /// Feedback applications to the pose filter.
    pub feedback_applied: u64,
    /// Feedbacks that included a heading measurement from the wall.
    pub heading_applied: u64,
    /// Heading measurements rejected by the heading gate.
    pub heading_rejected: u64,
    /// Feedbacks from the end wall of the corner ahead (`wall_ahead_range`);
    /// not included in `feedback_applied`.
    pub wall_ahead_applied: u64,
    /// End walls ahead that the angle or plausibility gate rejected.
    pub wall_ahead_rejected: u64,
    /// Measurements of the active waypoint not fed back into the pose
    /// because it was too uncertain (`max_pose_sigma`; the wall ahead is
    /// not measured then).
    pub feedback_too_uncertain: u64,
    /// Waypoints reached.
    pub waypoints_reached: u64,
    /// Times the LOST flag was raised.
    pub lost_events: u64,
    /// LIDAR updates made while LOST.
    pub lost_updates: u64,
}

impl Counters {
    /// Cycles without measurement for `reason`.
    pub fn no_measurement(&self, reason: NoMeasurement) -> u64 {
        self.no_measurement[reason.index()]
    }
}

/// What one [`Estimator::on_scan`] cycle did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CycleReport {
    /// Stamp of the scan.
    pub stamp_ns: u64,
    /// Set when the scan was not used (nothing else happened then).
    pub rejected: Option<ScanRejection>,
    /// A LIDAR likelihood-field correction ran.
    pub lidar_applied: bool,
    /// The waypoint measurement, or why there was none.
    pub measurement: Result<MeasurementSummary, NoMeasurement>,
    /// The pose feedback, when applied.
    pub feedback: Option<FeedbackReport>,
    /// The pose filter resampled.
    pub resampled: bool,
    /// All pose weights had collapsed and were reset (never NaN).
    pub recovered: bool,
    /// Random particles injected.
    pub injected: usize,
    /// `(reached, now_active)` when the active waypoint switched.
    pub switched: Option<(usize, usize)>,
    /// The course is finished (after this cycle).
    pub finished: bool,
    /// `Some(true)` when this cycle raised the LOST flag, `Some(false)` when
    /// it cleared it.
    pub lost_changed: Option<bool>,
    /// Counters after this cycle.
    pub counters: Counters,
}

impl CycleReport {
    fn new(stamp_ns: u64) -> Self {
        Self {
            stamp_ns,
            rejected: None,
            lidar_applied: false,
            measurement: Err(NoMeasurement::NoActiveWaypoint),
            feedback: None,
            resampled: false,
            recovered: false,
            injected: 0,
            switched: None,
            finished: false,
            lost_changed: None,
            counters: Counters::default(),
        }
    }
}

/// Self-position and waypoint estimation with mutual feedback.
///
/// Processing order inside [`Estimator::on_scan`] (fixed, deterministic):
/// 1. reject a scan whose stamp goes backwards or that is malformed;
/// 2. LIDAR likelihood-field correction (`lidar-map` mode, when the robot
///    moved since the last correction);
/// 3. waypoint measurement of the active waypoint with the believed pose;
/// 4. waypoint filter: prediction with the pose spread, measurement update,
///    closed-form product (eq. 12);
/// 5. feedback (when on, measured and a correction is due): pose particles
///    re-weighted along the constrained directions, resampled; the waypoint
///    estimate moves with the believed frame; the narrowed pose spread sets
///    the waypoint spread;
/// 6. ESS-triggered resampling after a LIDAR correction;
/// 7. waypoint sequencing ([`Sequencer`]) with the believed pose and the
///    corrected active waypoint.
#[derive(Debug, Clone)]
pub struct Estimator {
    params: EstimatorParams,
    field: Option<LikelihoodField>,
    has_map: bool,
    beams: BeamSet,
    pose: PoseFilter,
    wp: WaypointFilter,
    ransac_rng: Xoshiro256PlusPlus,
    /// The LIDAR's beam directions, for the scan points of the waypoint and
    /// wall-ahead measurements.
    beam_dirs: BeamDirections,
    waypoints: WaypointList,
    states: Vec<WaypointState>,
    seq: Sequencer,
    last_odom: Option<OdomSample>,
    /// Stamp of the last odometry sample whose position differed from the
    /// one before it (odometry that froze and then catches up has moved
    /// over the whole freeze, not over the last period).
    odom_moved_ns: u64,
    /// The same for the heading: a position can freeze while the heading
    /// still updates (seen in the MIT CSAIL log), and then the catch-up
    /// step is judged over the position's freeze, the turn over its own.
    odom_turned_ns: u64,
    /// The last real odometry samples (at most `ODOM_RATE_SAMPLES`, within
    /// `ODOM_RATE_BASELINE_S` and a little more of the newest): the velocity
    /// that bridges the gap to a scan's stamp.
    recent_odom: std::collections::VecDeque<OdomSample>,
    pending: Pose2,
    correction_due: bool,
    odom_stamps: StampGuard,
    scan_stamps: StampGuard,
    gnss_stamps: StampGuard,
    counters: Counters,
    health: Health,
    /// The heading drift learnt from the walls (dead reckoning only).
    heading_noise: HeadingNoiseLearner,
}

/// Largest particle set of either filter.
const MAX_PARTICLES: usize = 1_000_000;

fn check(cond: bool, name: &'static str, reason: &str) -> Result<(), EstimatorError> {
    if cond {
        Ok(())
    } else {
        Err(EstimatorError::InvalidParam {
            name,
            reason: reason.to_string(),
        })
    }
}

/// Random free-space poses tried per particle injected while LOST (the best
/// under the scan is kept): 250 injected particles cost 4000 scan
/// evaluations, less than one update of 5000 particles.
const LOST_CANDIDATES: usize = 16;

/// Odometry samples kept for the velocity that bridges to a scan's stamp.
const ODOM_RATE_SAMPLES: usize = 64;
/// Time span of those samples, seconds: long enough to average over a few
/// periods of 10-50 Hz odometry, short enough to follow a turn.
const ODOM_RATE_BASELINE_S: f64 = 0.2;

/// Keeps `odom` among the recent real odometry samples, dropping those older
/// than the velocity baseline needs (a free function: the odometry step
/// holds a borrow of the parameters while it records the sample).
fn remember_odom(recent: &mut std::collections::VecDeque<OdomSample>, odom: OdomSample) {
    recent.push_back(odom);
    let newest = odom.stamp_ns;
    while recent.len() > ODOM_RATE_SAMPLES
        || recent.len() > 2
            && (newest.saturating_sub(recent[1].stamp_ns) as f64) * 1e-9 >= ODOM_RATE_BASELINE_S
    {
        recent.pop_front();
    }
}

fn validate(p: &EstimatorParams) -> Result<(), EstimatorError> {
    validate_filter(p)?;
    validate_measurements(p)
}

/// The pose filter's and the motion model's parameters.
fn validate_filter(p: &EstimatorParams) -> Result<(), EstimatorError> {
    let m = &p.motion;
    // Upper bounds keep a typo from exhausting memory (every particle and
    // beam is stored, every iteration runs each cycle).
    check(
        p.pose.particles > 0 && p.pose.particles <= MAX_PARTICLES,
        "pose.particles",
        "must be positive and at most 1000000",
    )?;
    check(
        p.pose.max_particles <= MAX_PARTICLES,
        "pose.max_particles",
        "must be at most 1000000",
    )?;
    check(
        p.lidar.max_beams <= 100_000,
        "lidar.max_beams",
        "must be at most 100000",
    )?;
    check(
        p.waypoint.particles <= MAX_PARTICLES,
        "waypoint.particles",
        "must be at most 1000000",
    )?;
    check(
        p.waypoint.ransac_iterations <= 100_000,
        "waypoint.ransac_iterations",
        "must be at most 100000",
    )?;
    check(
        p.waypoint.feedback_max_stages <= 1000,
        "waypoint.feedback_max_stages",
        "must be at most 1000",
    )?;
    check(
        (0.0..=1.0).contains(&p.pose.resample_ess_ratio),
        "pose.resample_ess_ratio",
        "must be in [0, 1]",
    )?;
    check(
        !p.pose.kld || (p.pose.min_particles > 0 && p.pose.min_particles <= p.pose.max_particles),
        "pose.min_particles",
        "must be positive and not above max_particles",
    )?;
    check(p.pose.kld_err > 0.0, "pose.kld_err", "must be positive")?;
    check(
        p.pose.kld_bin_xy > 0.0,
        "pose.kld_bin_xy",
        "must be positive",
    )?;
    check(
        p.pose.kld_bin_yaw > 0.0,
        "pose.kld_bin_yaw",
        "must be positive",
    )?;
    check(
        p.pose.alpha_slow >= 0.0 && p.pose.alpha_fast >= 0.0,
        "pose.alpha_slow",
        "recovery rates must be non-negative",
    )?;
    for (v, name) in [
        (m.alpha1, "motion.alpha1"),
        (m.alpha2, "motion.alpha2"),
        (m.alpha3, "motion.alpha3"),
        (m.alpha4, "motion.alpha4"),
        (m.update_min_d, "motion.update_min_d"),
        (m.update_min_a, "motion.update_min_a"),
        (m.jump_margin, "motion.jump_margin"),
        (m.kidnap_sigma_xy, "motion.kidnap_sigma_xy"),
        (m.kidnap_sigma_yaw, "motion.kidnap_sigma_yaw"),
        (m.jump_window_s, "motion.jump_window_s"),
        (m.scale_walk, "motion.scale_walk"),
        (m.extrapolate_s, "motion.extrapolate_s"),
    ] {
        check(
            v.is_finite() && v >= 0.0,
            name,
            "must be finite and non-negative",
        )?;
    }
    for (v, name) in [
        (m.scale_sigma, "motion.scale_sigma"),
        (m.rotation_scale_sigma, "motion.rotation_scale_sigma"),
    ] {
        // A scale error of 50 % is not odometry; the factor must stay positive.
        check(
            v.is_finite() && (0.0..=0.5).contains(&v),
            name,
            "must be in [0, 0.5]",
        )?;
    }
    check(
        (0.0..=1.0).contains(&m.lying_share),
        "motion.lying_share",
        "must be in [0, 1]",
    )?;
    check(m.max_speed > 0.0, "motion.max_speed", "must be positive")?;
    check(
        m.max_yaw_rate > 0.0,
        "motion.max_yaw_rate",
        "must be positive",
    )?;
    Ok(())
}

/// The LIDAR, waypoint, GNSS and health parameters.
fn validate_measurements(p: &EstimatorParams) -> Result<(), EstimatorError> {
    let l = &p.lidar;
    check(l.sigma_hit > 0.0, "lidar.sigma_hit", "must be positive")?;
    check(l.max_dist > 0.0, "lidar.max_dist", "must be positive")?;
    check(
        l.z_hit >= 0.0 && l.z_rand >= 0.0,
        "lidar.z_hit",
        "mixture weights must be non-negative",
    )?;
    let w = &p.waypoint;
    check(w.particles > 0, "waypoint.particles", "must be positive")?;
    check(
        w.measurement_sigma > 0.0,
        "waypoint.measurement_sigma",
        "must be positive",
    )?;
    check(w.min_sigma > 0.0, "waypoint.min_sigma", "must be positive")?;
    check(
        w.inlier_dist > 0.0,
        "waypoint.inlier_dist",
        "must be positive",
    )?;
    check(
        w.segment_radius > 0.0,
        "waypoint.segment_radius",
        "must be positive",
    )?;
    check(p.gnss.gate > 0.0, "gnss.gate", "must be positive")?;
    check(
        w.heading_sigma > 0.0 && w.heading_sigma.is_finite(),
        "waypoint.heading_sigma",
        "must be positive",
    )?;
    check(
        w.heading_gate_floor >= 0.0 && w.heading_gate_floor.is_finite(),
        "waypoint.heading_gate_floor",
        "must be finite and non-negative",
    )?;
    check(
        w.wall_ahead_range >= 0.0 && w.wall_ahead_range.is_finite(),
        "waypoint.wall_ahead_range",
        "must be finite and non-negative (0: off)",
    )?;
    check(
        w.wall_angle_gate > 0.0 && w.wall_angle_gate.is_finite(),
        "waypoint.wall_angle_gate",
        "must be a positive angle in radians",
    )?;
    check(
        w.max_pose_sigma > 0.0,
        "waypoint.max_pose_sigma",
        "must be positive, metres (inf: no limit)",
    )?;
    let h = &p.health;
    check(
        h.match_dist > 0.0 && h.match_dist < l.max_dist,
        "health.match_dist",
        "must be positive and below lidar.max_dist",
    )?;
    check(
        h.smoothing > 0.0 && h.smoothing <= 1.0,
        "health.smoothing",
        "must be in (0, 1]",
    )?;
    check(
        (0.0..=1.0).contains(&h.lost_below)
            && h.lost_below <= h.found_above
            && h.found_above <= 1.0,
        "health.lost_below",
        "must satisfy 0 <= lost_below <= found_above <= 1",
    )?;
    check(
        (0.0..=1.0).contains(&h.lost_injection),
        "health.lost_injection",
        "must be in [0, 1]",
    )?;
    Ok(())
}

impl Estimator {
    /// Builds the estimator. `map` is required in `lidar-map` mode (the
    /// likelihood field is precomputed here, once); in `dead-reckoning` mode
    /// it is optional and only used for global initialisation and random
    /// injection. Particles start around `initial` with covariance
    /// `initial_cov` (x, y, yaw). All randomness derives from `seed`.
    pub fn new(
        params: EstimatorParams,
        map: Option<OccupancyGrid>,
        waypoints: WaypointList,
        initial: Pose2,
        initial_cov: [[f64; 3]; 3],
        seed: u64,
    ) -> Result<Self, EstimatorError> {
        validate(&params)?;
        if params.mode == Mode::LidarMap && map.is_none() {
            return Err(EstimatorError::MapRequired);
        }
        if !initial.is_finite() || initial_cov.iter().flatten().any(|v| !v.is_finite()) {
            return Err(EstimatorError::InvalidInitialPose);
        }
        if let Some(m) = &map
            && (m.width == 0
                || m.height == 0
                || m.resolution.is_nan()
                || m.resolution <= 0.0
                || m.cells.len() != m.width * m.height)
        {
            return Err(EstimatorError::BadMap(format!(
                "{}x{} cells at {} m with {} values",
                m.width,
                m.height,
                m.resolution,
                m.cells.len()
            )));
        }
        // Particles that doubt the odometry's distance need a scan against a
        // map to be sorted out; without one they only widen the set.
        let mut motion = params.motion.clone();
        if params.mode != Mode::LidarMap {
            motion.lying_share = 0.0;
        }
        let mut pose = PoseFilter::new(params.pose.clone(), motion, seed);
        if let Some(m) = &map {
            pose.set_free_space(m);
        }
        // Against a map the set can hold several hypotheses (injected
        // particles, look-alike corridors): report the heaviest. Dead
        // reckoning has one hypothesis by construction; its estimate stays
        // the mean of the whole set.
        pose.set_cluster_estimate(params.mode == Mode::LidarMap);
        pose.init_gaussian(initial, initial_cov);
        let field = match (&map, params.mode) {
            (Some(m), Mode::LidarMap) => Some(LikelihoodField::new(m, &params.lidar)),
            _ => None,
        };
        let wp = WaypointFilter::new(params.waypoint.clone(), seed ^ 0x9E37_79B9_7F4A_7C15);
        let ransac_rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0xD1B5_4A32_D192_ED03);
        let seq = Sequencer::new(waypoints.waypoints.len(), waypoints.switch_radius);
        let mut est = Self {
            params,
            field,
            has_map: map.is_some(),
            beams: BeamSet::default(),
            pose,
            wp,
            ransac_rng,
            beam_dirs: BeamDirections::new(),
            states: Vec::new(),
            waypoints,
            seq,
            last_odom: None,
            odom_moved_ns: 0,
            odom_turned_ns: 0,
            recent_odom: Default::default(),
            pending: Pose2::default(),
            correction_due: true,
            odom_stamps: StampGuard::default(),
            scan_stamps: StampGuard::default(),
            gnss_stamps: StampGuard::default(),
            counters: Counters::default(),
            health: Health::default(),
            heading_noise: HeadingNoiseLearner::default(),
        };
        est.reset_waypoint_states();
        Ok(est)
    }

    fn reset_waypoint_states(&mut self) {
        let g = self.pose.position_gaussian(self.params.waypoint.min_sigma);
        self.states = self
            .waypoints
            .waypoints
            .iter()
            .map(|w| WaypointState {
                nominal: w.position,
                corrected: Gaussian2 {
                    mean: w.position,
                    cov: g.cov,
                },
                constraint: w.constraint,
                status: WaypointStatus::Pending,
            })
            .collect();
        self.activate_current();
    }

    fn activate_current(&mut self) {
        let a = self.seq.active();
        if a < self.states.len() {
            self.states[a].status = WaypointStatus::Active;
            let cov = self.pose_cov_xy();
            self.wp.activate(self.states[a].nominal, cov);
            self.states[a].corrected = self.wp.estimate();
        }
    }

    /// Standard deviation of the pose filter's heading, radians.
    fn heading_sd(&self) -> f64 {
        self.pose.covariance()[2][2].max(0.0).sqrt()
    }

    fn pose_cov_xy(&self) -> [[f64; 2]; 2] {
        let c = self.pose.covariance();
        [[c[0][0], c[0][1]], [c[1][0], c[1][1]]]
    }

    /// The parameters in force.
    pub fn params(&self) -> &EstimatorParams {
        &self.params
    }

    /// The believed pose: filter mean composed with the odometry not yet
    /// applied to the particles.
    pub fn pose(&self) -> PoseEstimate {
        PoseEstimate {
            mean: self.pose.mean().compose(self.pending),
            cov: self.pose.covariance(),
            particles: self.pose.len(),
            ess: self.pose.ess(),
            health: Health {
                hypothesis_weight: self.pose.summary().weight,
                ..self.health
            },
        }
    }

    /// All waypoints with their corrected positions and status.
    pub fn waypoints(&self) -> &[WaypointState] {
        &self.states
    }

    /// The radius within which a waypoint counts as reached, metres (from
    /// the waypoint file).
    pub fn switch_radius(&self) -> f64 {
        self.waypoints.switch_radius
    }

    /// Index of the active waypoint (the waypoint count once finished).
    pub fn active_index(&self) -> usize {
        self.seq.active()
    }

    /// True once the last waypoint was reached.
    pub fn is_finished(&self) -> bool {
        self.seq.is_finished()
    }

    /// The self-position particles (odometry pending since the last motion
    /// update not applied).
    pub fn pose_particles(&self) -> &[PoseParticle] {
        self.pose.particles()
    }

    /// The particles of the active waypoint's filter.
    pub fn waypoint_particles(&self) -> &[WaypointParticle] {
        self.wp.particles()
    }

    /// Counters since construction.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// Restarts the pose filter around `pose` with covariance `cov` (after a
    /// process restart from the last published pose). The waypoint progress
    /// is kept; the active waypoint's filter restarts with the new spread.
    pub fn reinitialize(&mut self, pose: Pose2, cov: [[f64; 3]; 3]) -> Result<(), EstimatorError> {
        if !pose.is_finite() || cov.iter().flatten().any(|v| !v.is_finite()) {
            return Err(EstimatorError::InvalidInitialPose);
        }
        self.pose.init_gaussian(pose, cov);
        self.pending = Pose2::default();
        self.correction_due = true;
        self.activate_current();
        Ok(())
    }

    /// Global initialisation: particles uniform over the map's free space.
    pub fn initialize_global(&mut self) -> Result<(), EstimatorError> {
        if !self.has_map || !self.pose.init_uniform() {
            return Err(EstimatorError::NoFreeSpace);
        }
        // Nowhere yet: LOST until the scans single out a place.
        self.health = Health {
            lost: true,
            ..Health::default()
        };
        self.pending = Pose2::default();
        self.correction_due = true;
        self.activate_current();
        Ok(())
    }

    /// Marks the active waypoint skipped and activates the next one (for a
    /// navigator that gives up on a waypoint). Returns the new active index.
    pub fn skip_active(&mut self) -> usize {
        let a = self.seq.active();
        if a < self.states.len() {
            // The switching rule fires when the believed position is on the
            // corrected waypoint: use it to advance by exactly one.
            let at = self.states[a].corrected.mean;
            let ev = self.seq.update(at, at);
            self.states[a].status = WaypointStatus::Skipped;
            if let SequenceEvent::Switched { .. } = ev {
                self.activate_current();
            }
        }
        self.seq.active()
    }

    /// Continues a course at waypoint `index` (a restarted estimator process
    /// resumes where its predecessor was): every earlier waypoint is marked
    /// reached. Returns the active index, which is `index` clamped to the
    /// course (equal to the count when the course was finished).
    pub fn resume_at(&mut self, index: usize) -> usize {
        while self.seq.active() < index.min(self.states.len()) {
            let a = self.seq.active();
            let at = self.states[a].corrected.mean;
            let ev = self.seq.update(at, at);
            self.states[a].status = WaypointStatus::Reached;
            if let SequenceEvent::Switched { .. } = ev {
                self.activate_current();
            }
        }
        self.seq.active()
    }

    /// Feeds one odometry reading. The relative motion since the previous
    /// reading accumulates until it exceeds `update_min_d` or `update_min_a`
    /// (AMCL's gating); then the particles move by one noisy sample of it.
    pub fn on_odom(&mut self, odom: &OdomSample) -> OdomOutcome {
        self.counters.odom += 1;
        if !odom.pose.is_finite() {
            self.counters.odom_rejected += 1;
            return OdomOutcome::RejectedInvalid;
        }
        let verdict = self.odom_stamps.check(odom.stamp_ns, &self.params.time);
        let Some(last) = self.last_odom else {
            self.last_odom = Some(*odom);
            self.odom_moved_ns = odom.stamp_ns;
            self.odom_turned_ns = odom.stamp_ns;
            remember_odom(&mut self.recent_odom, *odom);
            return OdomOutcome::First;
        };
        match verdict {
            StampVerdict::Accept => {}
            // Odometry stamped in bursts repeats stamps with new poses.
            StampVerdict::Repeat if last.pose != odom.pose => {}
            StampVerdict::Repeat => {
                self.counters.odom_repeated += 1;
                return OdomOutcome::Repeated;
            }
            StampVerdict::Backwards => {
                self.counters.odom_rejected += 1;
                return OdomOutcome::RejectedTimeBackwards;
            }
            StampVerdict::Implausible => {
                self.counters.odom_rejected += 1;
                self.counters.stamps_implausible += 1;
                return OdomOutcome::RejectedImplausibleStamp;
            }
            StampVerdict::Reanchored => {
                self.counters.stamp_reanchors += 1;
                self.flush_pending();
                self.last_odom = Some(*odom);
                self.odom_moved_ns = odom.stamp_ns;
                self.odom_turned_ns = odom.stamp_ns;
                self.recent_odom.clear();
                remember_odom(&mut self.recent_odom, *odom);
                return OdomOutcome::Reanchored;
            }
        }
        let m = &self.params.motion;
        let delta = last.pose.between(odom.pose);
        let step = delta.x.hypot(delta.y);
        let turn = normalize_angle(delta.yaw).abs();
        // The motion since the odometry last moved: a frozen odometry that
        // catches up reports the motion of the whole freeze; samples stamped
        // in bursts (on arrival) are judged over at least `jump_window_s`.
        let since = |t: u64| (odom.stamp_ns.saturating_sub(t) as f64 * 1e-9).max(m.jump_window_s);
        let (window, turn_window) = (since(self.odom_moved_ns), since(self.odom_turned_ns));
        let allowed = m.max_speed * window + m.jump_margin;
        let allowed_turn = m.max_yaw_rate * turn_window + m.jump_margin;
        self.last_odom = Some(*odom);
        remember_odom(&mut self.recent_odom, *odom);
        // The samples themselves, not `delta`: the relative pose of two
        // equal poses is not exactly zero in floating point (1e-14 to 5e-14
        // m at 574 m from the odometry's origin), so a frozen odometry
        // looked as if it moved at every sample and its catch-up, the
        // motion of the whole freeze, as a jump.
        if odom.pose.position() != last.pose.position() {
            self.odom_moved_ns = odom.stamp_ns;
        }
        if odom.pose.yaw != last.pose.yaw {
            self.odom_turned_ns = odom.stamp_ns;
        }
        if step > allowed || turn > allowed_turn {
            self.counters.kidnaps += 1;
            // The robot moved at most what it physically can in the window:
            // spread by that, not by a fixed guess (a glitch of the odometry
            // must not throw a localised filter across the building).
            let sxy = m.kidnap_sigma_xy.min(allowed);
            let syaw = m.kidnap_sigma_yaw.min(allowed_turn);
            // Apply what is pending, then spread: the jump itself is not
            // integrated (it is not a motion the robot can have made).
            self.flush_pending();
            self.recent_odom.clear();
            remember_odom(&mut self.recent_odom, *odom);
            self.pose.spread(sxy, syaw);
            self.correction_due = true;
            return OdomOutcome::Kidnapped {
                step,
                allowed,
                turn,
            };
        }
        self.pending = self.pending.compose(delta);
        if self.pending.x.hypot(self.pending.y) >= m.update_min_d
            || normalize_angle(self.pending.yaw).abs() >= m.update_min_a
        {
            self.flush_pending();
            OdomOutcome::Predicted
        } else {
            OdomOutcome::Accumulated
        }
    }

    /// Moves the odometry on to `stamp_ns` with its recent velocity (see
    /// `MotionParams::extrapolate_s`): the bridged motion joins the pending
    /// motion and the bridged pose becomes the last odometry sample, so the
    /// next real sample's step corrects the extrapolation.
    fn extrapolate_odometry_to(&mut self, stamp_ns: u64) {
        let max_gap = self.params.motion.extrapolate_s;
        let (Some(last), Some(newest), Some(oldest)) = (
            self.last_odom,
            self.recent_odom.back(),
            self.recent_odom.front(),
        ) else {
            return;
        };
        let gap = stamp_ns.saturating_sub(last.stamp_ns) as f64 * 1e-9;
        let baseline = newest.stamp_ns.saturating_sub(oldest.stamp_ns) as f64 * 1e-9;
        // A short baseline (odometry stamped in bursts) gives no velocity;
        // a long gap is a stalled odometry, not one to bridge.
        if max_gap <= 0.0 || gap <= 0.0 || gap > max_gap || baseline < 0.5 * ODOM_RATE_BASELINE_S {
            return;
        }
        // Velocity in the robot frame of `oldest`, applied from `last` (the
        // newest real sample, or an earlier bridge).
        let rate = oldest.pose.between(newest.pose);
        let f = gap / baseline;
        let bridge = Pose2::new(rate.x * f, rate.y * f, normalize_angle(rate.yaw) * f);
        if bridge == Pose2::default() {
            return;
        }
        self.pending = self.pending.compose(bridge);
        self.last_odom = Some(OdomSample {
            stamp_ns,
            pose: last.pose.compose(bridge),
            ..last
        });
    }

    fn flush_pending(&mut self) {
        if self.pending != Pose2::default() {
            self.pose.predict_delta(self.pending);
            self.pending = Pose2::default();
            self.counters.motion_updates += 1;
            self.correction_due = true;
        }
    }

    /// Feeds a GNSS fix (when enabled): the particles are re-weighted by
    /// `N(fix, cov)` after an outlier gate on the squared Mahalanobis distance
    /// of the fix from the pose estimate (pose and fix covariances summed).
    pub fn on_gnss(&mut self, fix: &GnssFix) -> GnssOutcome {
        if !self.params.gnss.enabled {
            return GnssOutcome::Disabled;
        }
        match self.gnss_stamps.check(fix.stamp_ns, &self.params.time) {
            StampVerdict::Backwards => {
                self.counters.gnss_rejected += 1;
                return GnssOutcome::RejectedTimeBackwards;
            }
            StampVerdict::Implausible => {
                self.counters.gnss_rejected += 1;
                self.counters.stamps_implausible += 1;
                return GnssOutcome::RejectedImplausibleStamp;
            }
            StampVerdict::Reanchored => self.counters.stamp_reanchors += 1,
            StampVerdict::Accept | StampVerdict::Repeat => {}
        }
        let Ok(g) = Gaussian2::new(fix.position, fix.cov) else {
            self.counters.gnss_rejected += 1;
            return GnssOutcome::RejectedInvalid;
        };
        let pending = self.pending;
        let believed = self.pose.mean().compose(pending).position();
        let pc = self.pose_cov_xy();
        let sum = Matrix2::new(
            pc[0][0] + g.cov[0][0],
            pc[0][1] + g.cov[0][1],
            pc[1][0] + g.cov[1][0],
            pc[1][1] + g.cov[1][1],
        );
        let d = Vector2::new(fix.position.x - believed.x, fix.position.y - believed.y);
        let m2 = sum
            .try_inverse()
            .map_or(f64::INFINITY, |i| (d.transpose() * i * d)[(0, 0)]);
        if m2.is_nan() || m2 > self.params.gnss.gate {
            self.counters.gnss_rejected += 1;
            return GnssOutcome::RejectedOutlier { mahalanobis_sq: m2 };
        }
        let info = g.information();
        let z = fix.position;
        let norm = self.pose.reweight_log(|p| {
            let q = p.compose(pending);
            let v = Vector2::new(q.x - z.x, q.y - z.y);
            -0.5 * (v.transpose() * info * v)[(0, 0)]
        });
        self.counters.gnss_updates += 1;
        if norm.collapsed {
            self.counters.recoveries += 1;
        }
        let resampled = self.pose.needs_resampling();
        if resampled {
            let out = self.pose.resample();
            self.counters.resamples += 1;
            self.counters.injected += out.injected as u64;
        }
        GnssOutcome::Applied {
            resampled,
            recovered: norm.collapsed,
        }
    }

    /// One estimator cycle on a scan (see the type's documentation for the
    /// order of the steps).
    pub fn on_scan<'a>(&mut self, scan: impl Into<ScanView<'a>>) -> CycleReport {
        let scan = scan.into();
        self.counters.scans += 1;
        let mut rep = CycleReport::new(scan.stamp_ns);
        if !(scan.angle_min.is_finite() && scan.angle_increment.is_finite())
            || scan.ranges.is_empty()
        {
            return self.reject(rep, ScanRejection::Malformed);
        }
        match self.scan_stamps.check(scan.stamp_ns, &self.params.time) {
            StampVerdict::Backwards => return self.reject(rep, ScanRejection::TimeWentBackwards),
            StampVerdict::Implausible => {
                self.counters.stamps_implausible += 1;
                return self.reject(rep, ScanRejection::ImplausibleStamp);
            }
            StampVerdict::Reanchored => self.counters.stamp_reanchors += 1,
            // A scan with the stamp of the last one (a LIDAR stamped in
            // bursts) is a new scan: the cycle tells true repeats apart.
            StampVerdict::Accept | StampVerdict::Repeat => {}
        }
        if self.field.is_some() {
            // Everything about this scan happens at its own stamp: the
            // odometry is bridged to it, and a correction weighs the
            // particles after the motion since the last motion update.
            self.extrapolate_odometry_to(scan.stamp_ns);
        }
        let due = self.correction_due;
        if due && self.field.is_some() {
            self.flush_pending();
            self.correct_with_lidar(&scan, &mut rep);
        }
        let believed = self.pose.mean().compose(self.pending);
        let active = self.seq.active();
        let measurement = self.measure_waypoint(&scan, believed, active, &mut rep);
        // 4. Waypoint filter.
        if active < self.states.len() {
            let cov = self.pose_cov_xy();
            match &measurement {
                Ok(m) => {
                    self.wp.update(m, cov);
                }
                Err(_) => self.wp.predict(cov),
            }
        }
        // 5. Mutual feedback into the pose filter, while the pose is known
        // well enough to tell the waypoint's wall from the others.
        let feedback_due = self.params.feedback && due;
        let certain =
            constraint::largest_sigma(self.pose_cov_xy()) <= self.params.waypoint.max_pose_sigma;
        if feedback_due && !certain && measurement.is_ok() {
            self.counters.feedback_too_uncertain += 1;
        }
        let feed_back = feedback_due && certain;
        if feed_back && let Ok(m) = &measurement {
            let fb = self.feedback(m, believed);
            self.carry_pose_shift(fb.shift);
            rep.feedback = Some(fb);
            rep.resampled = true;
            self.counters.feedback_applied += 1;
            self.counters.resamples += 1;
        }
        // 5b. The wall ahead of the next corner fixes the position along
        // the corridor that leads to it.
        if feed_back && self.params.waypoint.wall_ahead_range > 0.0 {
            self.wall_ahead(&scan, active, measurement.is_ok(), &mut rep);
        }
        // 6. ESS-triggered resampling after a LIDAR correction; while LOST,
        // every correction resamples and injects random poses.
        let lost = self.health.lost;
        if rep.lidar_applied && !rep.resampled && (lost || self.pose.needs_resampling()) {
            let floor = if lost {
                self.params.health.lost_injection
            } else {
                0.0
            };
            let out = match (&self.field, lost) {
                // While LOST the injected poses are chosen by this scan.
                (Some(field), true) => {
                    let beams = &self.beams;
                    let loglik = |q: Pose2| field.weigh(q, beams);
                    self.pose
                        .resample_injecting_scored(floor, Some((&loglik, LOST_CANDIDATES)))
                }
                _ => self.pose.resample_injecting(floor),
            };
            rep.resampled = true;
            rep.injected = out.injected;
            self.counters.resamples += 1;
            self.counters.injected += out.injected as u64;
        }
        if due {
            self.correction_due = false;
        }
        self.sequence(active, &mut rep);
        rep.finished = self.seq.is_finished();
        rep.counters = self.counters;
        rep
    }

    /// Step 2: the LIDAR likelihood-field correction (`lidar-map` mode).
    fn correct_with_lidar(&mut self, scan: &ScanView<'_>, rep: &mut CycleReport) {
        let Some(field) = &mut self.field else {
            return;
        };
        field.prepare(scan, &self.params.lidar, &mut self.beams);
        if self.beams.is_empty() {
            return;
        }
        let norm = self.pose.weigh_lidar(field, &self.beams);
        rep.lidar_applied = true;
        self.counters.lidar_updates += 1;
        if norm.collapsed {
            rep.recovered = true;
            self.counters.recoveries += 1;
        }
        let h = &self.params.health;
        let matched = field.matched_fraction(self.pose.mean(), &self.beams, h.match_dist);
        let smoothed = if self.health.beam_match < 0.0 {
            matched
        } else {
            self.health.beam_match + h.smoothing * (matched - self.health.beam_match)
        };
        self.health.beam_match = smoothed;
        if !self.health.lost && smoothed < h.lost_below {
            self.health.lost = true;
            self.counters.lost_events += 1;
            rep.lost_changed = Some(true);
        } else if self.health.lost && smoothed > h.found_above {
            self.health.lost = false;
            rep.lost_changed = Some(false);
        }
        if self.health.lost {
            self.counters.lost_updates += 1;
        }
    }

    /// Step 3: the measurement of the active waypoint in the scan, seen from the
    /// believed pose.
    fn measure_waypoint(
        &mut self,
        scan: &ScanView<'_>,
        believed: Pose2,
        active: usize,
        rep: &mut CycleReport,
    ) -> Result<WallMeasurement, NoMeasurement> {
        let measurement = if active >= self.states.len() {
            Err(NoMeasurement::NoActiveWaypoint)
        } else {
            let wp = self.waypoints.waypoints[active];
            if matches!(wp.constraint, Constraint::None) {
                Err(NoMeasurement::NoConstraint)
            } else if believed.position().distance(wp.position)
                > self.params.waypoint.max_robot_distance
            {
                Err(NoMeasurement::TooFar)
            } else {
                let pts = scan.points_in_frame_with(believed, &mut self.beam_dirs);
                constraint::measure_with_heading(
                    &pts,
                    &wp,
                    believed.position(),
                    self.pose_cov_xy(),
                    self.heading_sd(),
                    &self.params.waypoint,
                    &mut self.ransac_rng,
                )
            }
        };
        match &measurement {
            Ok(m) => {
                self.counters.measurements += 1;
                rep.measurement = Ok(MeasurementSummary {
                    waypoint: active,
                    measured: m.measured,
                    foot: m.foot,
                    walls: m.constraints.len(),
                });
            }
            Err(r) => {
                self.counters.no_measurement[r.index()] += 1;
                rep.measurement = Err(*r);
            }
        }
        measurement
    }

    /// Step 7: pending waypoints carry the current pose spread; the active one is
    /// switched when the believed pose reaches its corrected position.
    fn sequence(&mut self, active: usize, rep: &mut CycleReport) {
        let spread = self
            .pose
            .position_gaussian(self.params.waypoint.min_sigma)
            .cov;
        for st in &mut self.states {
            if st.status == WaypointStatus::Pending {
                st.corrected.cov = spread;
            }
        }
        if active >= self.states.len() {
            return;
        }
        self.states[active].corrected = self.wp.estimate();
        let believed = self.pose.mean().compose(self.pending).position();
        match self.seq.update(believed, self.wp.estimate().mean) {
            SequenceEvent::Driving { .. } => {}
            SequenceEvent::Switched { reached, active } => {
                self.states[reached].status = WaypointStatus::Reached;
                self.counters.waypoints_reached += 1;
                rep.switched = Some((reached, active));
                self.activate_current();
            }
            SequenceEvent::Finished => {
                self.states[active].status = WaypointStatus::Reached;
                self.counters.waypoints_reached += 1;
            }
        }
    }

    fn reject(&mut self, mut rep: CycleReport, why: ScanRejection) -> CycleReport {
        self.counters.scans_rejected += 1;
        rep.rejected = Some(why);
        rep.measurement = Err(NoMeasurement::NoScanPoints);
        rep.finished = self.seq.is_finished();
        rep.counters = self.counters;
        rep
    }

    /// Re-weights the pose particles by how well each explains the sensed
    /// wall geometry given the nominal waypoint, then resamples (in tempered
    /// stages when the re-weighting alone would leave too few particles, see
    /// [`PoseFilter::correct_progressive`]).
    ///
    /// The wall lines were measured in the believed frame (pose `believed`).
    /// For particle `x_i`, the same lines seen from `x_i` are
    /// `x_i * believed^-1 * line`; the residual of constraint `k` is
    /// `n_k . (W - q_k) - d_k` (signed distance of the nominal waypoint `W`
    /// from the wall, minus the distance it should have). For the mean
    /// particle that is `n . (W - D)`: the believed-pose correction implied
    /// by the waypoint is `pose + (W - D)` projected on the normal. Only the
    /// constrained directions enter the weights; the Monte Carlo drift of
    /// the mean along a single wall, which the measurement says nothing
    /// about, is removed after resampling.
    fn feedback(&mut self, m: &WallMeasurement, believed: Pose2) -> FeedbackReport {
        let w = self.states[self.seq.active()].nominal;
        let heading = self.heading_measurement(m, believed);
        self.feedback_at(m, believed, w, heading)
    }

    /// The feedback of measurement `m` of the waypoint whose nominal
    /// position is `w`, with an optional heading measurement beside it.
    fn feedback_at(
        &mut self,
        m: &WallMeasurement,
        believed: Pose2,
        w: Point2,
        heading: Option<(f64, f64)>,
    ) -> FeedbackReport {
        let pending = self.pending;
        let inv = believed.inverse();
        // Lines in the robot frame of the believed pose.
        let rel: Vec<(Point2, Point2, f64)> = m
            .constraints
            .iter()
            .map(|c| {
                let q = inv.transform_point(c.line.point);
                let n = Pose2::new(0.0, 0.0, -believed.yaw).transform_point(c.line.normal);
                (q, n, c.d)
            })
            .collect();
        let s2 = self.params.waypoint.measurement_sigma.powi(2);
        let before = self.pose.mean();
        let normals: Vec<Point2> = m.constraints.iter().map(|c| c.line.normal).collect();
        let wpp = &self.params.waypoint;
        let out = self.pose.correct_progressive(
            |p, (ps, pc)| {
                // `p.compose(pending)`, with the filter's kept sine and
                // cosine of the particle's heading (same bits); the composed
                // heading's are the same ones when the pending motion does
                // not turn. One sine and cosine serve every line (what
                // `transform_point` would compute again for each).
                let x = Pose2::new(
                    p.x + pc * pending.x - ps * pending.y,
                    p.y + ps * pending.x + pc * pending.y,
                    normalize_angle(p.yaw + pending.yaw),
                );
                let (s, c) = if x.yaw.to_bits() == p.yaw.to_bits() {
                    (ps, pc)
                } else {
                    x.yaw.sin_cos()
                };
                rel.iter()
                    .map(|(q, n, d)| {
                        let qi = Point2::new(x.x + c * q.x - s * q.y, x.y + s * q.x + c * q.y);
                        let ni = Point2::new(c * n.x - s * n.y, s * n.x + c * n.y);
                        let r = ni.dot(w - qi) - d;
                        -0.5 * r * r / s2
                    })
                    .sum::<f64>()
                    + heading.map_or(0.0, |(yaw, sd)| {
                        let r = normalize_angle(x.yaw - yaw);
                        -0.5 * r * r / (sd * sd)
                    })
            },
            &normals,
            wpp.feedback_min_ess,
            wpp.feedback_max_stages,
            wpp.roughening,
        );
        let ess = out.ess_single_step;
        self.counters.injected += out.injected as u64;
        let after = match m.free_direction() {
            Some(t) => {
                // Only the position is needed before the translation: the
                // full summary is formed once, after it.
                let drift = t.dot(self.pose.mean_position() - before.position());
                self.pose.translate(t.scale(-drift));
                self.pose.mean()
            }
            None => self.pose.mean(),
        };
        let shift = after.position() - before.position();
        FeedbackReport {
            shift,
            distance: shift.norm(),
            yaw_shift: normalize_angle(after.yaw - before.yaw),
            ess_after_reweight: ess,
            stages: out.stages,
            free_direction: m.free_direction(),
            heading,
        }
    }

    /// After a feedback moved the pose filter by `shift`: the active
    /// waypoint's particles (believed frame) move with it and take the
    /// narrowed pose spread (the paper's feedback the other way).
    fn carry_pose_shift(&mut self, shift: Point2) {
        self.wp.shift(shift);
        let cov = self.pose_cov_xy();
        self.wp.follow_pose_spread(cov);
    }

    /// Step 5b: the end wall of the next corner waypoint (the active one
    /// when it is too far for its own measurement, or the one after an
    /// active wall waypoint, at any distance) as a single constraint on the
    /// pose. Counted in `wall_ahead_applied`, not in `feedback_applied`.
    fn wall_ahead(
        &mut self,
        scan: &ScanView<'_>,
        active: usize,
        measured_active: bool,
        rep: &mut CycleReport,
    ) {
        let wps = &self.waypoints.waypoints;
        let is_corner = |i: usize| {
            wps.get(i)
                .is_some_and(|w| matches!(w.constraint, Constraint::Corner { .. }))
        };
        let target = if is_corner(active) {
            if measured_active {
                return;
            }
            active
        } else if active < wps.len() && is_corner(active + 1) {
            active + 1
        } else {
            return;
        };
        let corner = wps[target];
        let believed = self.pose.mean().compose(self.pending);
        if believed.position().distance(corner.position) <= self.params.waypoint.max_robot_distance
            && target == active
        {
            return;
        }
        let pts = scan.points_in_frame_with(believed, &mut self.beam_dirs);
        let m = match constraint::measure_wall_ahead(
            &pts,
            &corner,
            believed.position(),
            self.pose_cov_xy(),
            self.heading_sd(),
            &self.params.waypoint,
            &mut self.ransac_rng,
        ) {
            Ok(m) => m,
            Err(NoMeasurement::Implausible | NoMeasurement::WrongWall) => {
                self.counters.wall_ahead_rejected += 1;
                return;
            }
            Err(_) => return,
        };
        // Only while it tells the filter something: once the spread along
        // the wall's normal is within twice the measurement's, another
        // application would only make the filter more sure of itself (and
        // costs a progressive correction, ~0.8 ms at the defaults).
        let n = m.constraints[0].line.normal;
        let spread = constraint::variance_along(self.pose_cov_xy(), n);
        if spread < (2.0 * self.params.waypoint.measurement_sigma).powi(2) {
            return;
        }
        let fb = self.feedback_at(&m, believed, corner.position, None);
        if active < self.states.len() {
            self.carry_pose_shift(fb.shift);
        }
        rep.resampled = true;
        self.counters.wall_ahead_applied += 1;
        self.counters.resamples += 1;
    }

    /// The factor on the motion model's heading noise learnt from the
    /// walls' heading measurements in dead reckoning
    /// ([`crate::heading_noise`]); 1 with a map (the learner is never fed
    /// there), or before any was learnt.
    pub fn heading_noise_scale(&self) -> f64 {
        self.heading_noise.scale()
    }

    /// The robot's heading measured by the first wall of `m` (map frame) and
    /// its standard deviation, when the heading feedback is on, the active
    /// waypoint gives its wall's map direction and the heading passes the
    /// gate. Counts applied and rejected measurements.
    fn heading_measurement(&mut self, m: &WallMeasurement, believed: Pose2) -> Option<(f64, f64)> {
        let wp = &self.params.waypoint;
        if !wp.heading_feedback {
            return None;
        }
        let wp_active = self.waypoints.waypoints[self.seq.active()];
        if !matches!(wp_active.constraint, Constraint::Wall { .. }) {
            return None;
        }
        let wall_yaw = wp_active.wall_yaw?;
        let c = m.constraints.first()?;
        // The fitted normal in the robot frame of the believed pose, and the
        // heading that puts it on the wall's map direction.
        let n = c.line.normal;
        let relative = normalize_angle(n.y.atan2(n.x) - believed.yaw);
        let mut measured = normalize_angle(wall_yaw - relative);
        // The far side of a corridor is parallel to the waypoint's wall and
        // its normal (oriented towards the robot) opposite: it gives the
        // heading as well, half a turn away.
        if normalize_angle(believed.yaw - measured).abs() > FRAC_PI_2 {
            measured = normalize_angle(measured + PI);
        }
        let fit = 12f64.sqrt() * c.line.rms
            / (c.line.length.max(1e-3) * (c.line.inliers.max(1) as f64).sqrt());
        let sd = wp.heading_sigma.hypot(fit);
        let predicted = self.pose.covariance()[2][2].max(0.0);
        let spread = predicted + wp.heading_gate_floor.powi(2);
        let r = normalize_angle(believed.yaw - measured);
        // In dead reckoning, the first heading measurement at a waypoint
        // says how well the motion model predicted the heading, also when
        // it is gated out: an overconfident model shows exactly there.
        // Beyond `heading_gate_max` the line may be another wall, or the
        // heading that far off: it counts as an error of `heading_gate_max`
        // (never narrowing the model on a drift too large to measure).
        // With a map, the LIDAR bounds the spread and the model stays.
        if self.field.is_none() {
            let active = self.seq.active();
            let r_learnt = r.clamp(-wp.heading_gate_max, wp.heading_gate_max);
            if let Some(k) = self.heading_noise.observe(active, r_learnt, sd, predicted) {
                self.pose.set_heading_noise_scale(k);
            }
        }
        // Beyond `heading_gate_max` the line is another wall (the far side
        // of a corridor, a crossing wall): still good for the position
        // product when its distance fits, never for the heading.
        if r.abs() > wp.heading_gate_max || r * r > wp.gate_sigmas.powi(2) * (spread + sd * sd) {
            self.counters.heading_rejected += 1;
            return None;
        }
        self.counters.heading_applied += 1;
        Some((measured, sd))
    }
}
