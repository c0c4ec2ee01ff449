//! The scene of an mfnav stack in Foxglove's message schemas.
//!
//! One conversion from the stack's wire messages to what a viewer draws,
//! used by the live view (`mfnav view`, over Foxglove's WebSocket protocol)
//! and by the recorder (MCAP), so a recording and the live view show the
//! same scene:
//!
//! - the map as a `foxglove.Grid` (one int8 `occupancy` per cell with
//!   `nav_msgs/OccupancyGrid`'s values: -1 unknown, 0 free, 100 occupied);
//! - the scan as a `foxglove.LaserScan` in frame `laser`;
//! - the frame tree `map -> odom -> base_link -> laser` as
//!   `foxglove.FrameTransforms` (the laser mount is the static transform;
//!   `map -> odom` is what localisation adds to odometry), plus
//!   `map -> base_link_truth` from the simulator's ground truth;
//! - the pose as a `foxglove.PoseInFrame`, its covariance as an ellipse in a
//!   `foxglove.SceneUpdate`;
//! - both particle sets as `foxglove.PosesInFrame` (downsampled);
//! - the nominal and corrected waypoints with their covariance ellipses and
//!   the wall each one is constrained by, as a `foxglove.SceneUpdate`;
//! - the believed and the true path as `foxglove.PosesInFrame` trails.
//!
//! Topics without a Foxglove schema (odometry, GNSS, commands, navigator
//! status, waypoint states) get mfnav's own JSON rendering ([`json`]).
//!
//! Pure and clock-free: every message is stamped with its source message's
//! stamp.

#![forbid(unsafe_code)]

mod compose;
pub mod json;
mod scene;
mod trail;
mod walls;

pub use compose::{ChannelSpec, ComposeOptions, Composer, SceneMessage, channels, json_topics};
pub use foxglove::messages;
pub use scene::*;
pub use trail::Trail;
pub use walls::{SceneFiles, SceneFilesError, WallHints, wall_hints};

/// Frame ids of the scene.
pub mod frames {
    /// The map frame: the grid, the pose, the particles, the waypoints.
    pub const MAP: &str = "map";
    /// Odometry's frame (drifts against `map`).
    pub const ODOM: &str = "odom";
    /// The robot's base, as localisation believes it.
    pub const BASE_LINK: &str = "base_link";
    /// The LIDAR, at the scan's mount on `base_link`.
    pub const LASER: &str = "laser";
    /// The robot's base where the simulator really has it.
    pub const BASE_LINK_TRUTH: &str = "base_link_truth";
}

/// Viewer topic names, shared by the live view and the recorder.
pub mod topics {
    /// `foxglove.Grid`: the map (once, and to every new viewer).
    pub const MAP: &str = "/map";
    /// `foxglove.LaserScan`.
    pub const SCAN: &str = "/scan";
    /// `foxglove.FrameTransforms`: `map -> odom`, `odom -> base_link`, `map -> base_link_truth`.
    pub const TF: &str = "/tf";
    /// `foxglove.FrameTransforms`: the laser mount.
    pub const TF_STATIC: &str = "/tf_static";
    /// `foxglove.PoseInFrame`: the fused pose.
    pub const POSE: &str = "/pose";
    /// `foxglove.SceneUpdate`: the pose's covariance ellipse.
    pub const POSE_COVARIANCE: &str = "/pose/covariance";
    /// `foxglove.PoseInFrame`: the simulator's true pose.
    pub const GROUND_TRUTH: &str = "/ground_truth";
    /// `foxglove.PosesInFrame`: self-position particles (downsampled).
    pub const PARTICLES: &str = "/particles";
    /// `foxglove.PosesInFrame`: the active waypoint's particles.
    pub const WAYPOINT_PARTICLES: &str = "/waypoint_particles";
    /// `foxglove.SceneUpdate`: nominal and corrected waypoints, ellipses, walls.
    pub const WAYPOINTS: &str = "/waypoints";
    /// `foxglove.PosesInFrame`: the believed path.
    pub const PATH: &str = "/path";
    /// `foxglove.PosesInFrame`: the true path (simulation).
    pub const PATH_TRUTH: &str = "/path_truth";
}
