//! Planar geometry shared by every mfnav library.
//!
//! Frames and units follow ROS REP-103/REP-105: metres, radians, x forward,
//! y left, yaw counter-clockwise, poses of `base_link` in `map` or `odom`.
//! This crate is pure (no I/O, no clock, no shared memory) and tiny, so the
//! simulator, the filters and the planner can agree on one vocabulary:
//!
//! - [`Point2`] and [`Pose2`] with composition and inversion,
//! - [`Scan`], a laser scan in the sensor frame with its mount pose,
//! - [`OdomSample`], an odometry reading in the `odom` frame,
//! - [`Gaussian2`], a 2-D normal distribution with the closed-form product
//!   used by the mutual feedback (paper eq. 12).

#![forbid(unsafe_code)]

mod gaussian;
mod pose;
mod scan;

pub use gaussian::{Gaussian2, GaussianError};
pub use pose::{Frame2, ParsePoseError, Point2, Pose2, Twist, normalize_angle};
pub use scan::{BeamDirections, OdomSample, Scan, ScanView};
