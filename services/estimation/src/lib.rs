//! Self-position and waypoint particle filters with mutual feedback: the
//! method of Demura & Komoriya, "A Navigation Method using the Mutual
//! Feedback of Waypoints and Self-positions" (Tsukuba Challenge 2010).
//!
//! A pure library: no shared memory, no clock (time comes from message
//! stamps), all randomness from a seed. The estimator process and the
//! in-process experiment runner both drive the same [`Estimator`]:
//!
//! ```
//! use mfnav_estimation::{Estimator, EstimatorParams};
//! use mfnav_geom::{OdomSample, Pose2, Scan};
//! use mfnav_world::WaypointList;
//!
//! let waypoints = WaypointList { frame: "map".into(), switch_radius: 0.25, waypoints: vec![] };
//! let cov = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.001]];
//! let mut est = Estimator::new(EstimatorParams::default(), None, waypoints, Pose2::default(), cov, 7)
//!     .unwrap();
//! est.on_odom(&OdomSample { stamp_ns: 0, ..OdomSample::default() });
//! let report = est.on_scan(&Scan { stamp_ns: 1, ranges: vec![1.0], range_max: 10.0, ..Scan::default() });
//! assert!(report.rejected.is_none());
//! let pose = est.pose();
//! assert!(pose.mean.is_finite());
//! ```
//!
//! The parts (method.md, "The parts"):
//!
//! - [`PoseFilter`] (the paper's STEP 1): particles over (x, y, yaw); the
//!   sampled odometry model of Thrun et al., Probabilistic Robotics,
//!   Table 5.6, with AMCL's `diff` conventions ([`motion`]); LIDAR
//!   likelihood field (Thrun et al. section 6.4, Table 6.3; AMCL's
//!   parameters and, optionally, its `1 + sum pz^3` combination)
//!   precomputed once per map ([`field`]); GNSS; ESS-triggered low-variance
//!   resampling (Table 4.4); optional KLD-adaptive particle count (Fox 2003)
//!   and AMCL's `alpha_slow`/`alpha_fast` random injection ([`resample`]).
//! - [`WaypointFilter`] (STEP 2, eqs. 1-11): particles around the active
//!   waypoint with the self-position spread, weighted by the geometric
//!   measurement of [`constraint`] (wall: paper Fig. 2; corner: Fig. 3).
//! - Mutual feedback (STEP 3, eq. 12, section 3.3) inside
//!   [`Estimator::on_scan`]: closed-form product of the measured and prior
//!   waypoint PDFs; pose particles re-weighted only along the directions the
//!   walls constrain, then resampled (progressively, Musso et al. 2001, when
//!   the constraint is much tighter than the pose spread); the narrowed pose
//!   spread sets the waypoint spread. `feedback = false` is the paper's "Feedback OFF"
//!   baseline.
//! - In dead reckoning, the heading drift learnt from the walls' heading
//!   measurements narrows the motion model's heading noise where the
//!   odometry is better than the configured worst case ([`heading_noise`]).
//!
//! Configuration is [`EstimatorParams`] (serde, every key defaulted and
//! documented, unknown keys rejected).

// Unsafe code is allowed only where an item says so, with its reason.
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod constraint;
pub mod cycle;
mod estimator;
pub mod field;
pub mod heading_noise;
pub mod motion;
mod params;
mod pose_filter;
pub mod resample;
pub mod stamps;
mod waypoint_filter;

pub use constraint::{LineFit, NoMeasurement, WallConstraint, WallMeasurement};
pub use cycle::{
    EstimatorCycle, INITIAL_COV, Next, RESUME_COV, ScanAnswer, ScanOutcome, estimator_seed,
    next_input,
};
pub use estimator::{
    Counters, CycleReport, Estimator, EstimatorError, FeedbackReport, GnssFix, GnssOutcome, Health,
    MeasurementSummary, OdomOutcome, PoseEstimate, ScanRejection, WaypointState, WaypointStatus,
};
pub use field::{BeamSet, LikelihoodField};
pub use params::{
    BeamCombination, EstimatorParams, GnssParams, HealthParams, LikelihoodParams, Mode,
    MotionParams, PoseFilterParams, Profile, WaypointParams,
};
pub use pose_filter::{OdomScale, PoseFilter, PoseParticle, ProgressiveOutcome, ResampleOutcome};
pub use stamps::{StampGuard, StampVerdict, TimeParams};
pub use waypoint_filter::{WaypointFilter, WaypointParticle};
