//! Waypoint lists and the geometric constraint each waypoint carries.

use mfnav_geom::Point2;
use serde::{Deserialize, Serialize};

/// Switch radius used when a waypoint file gives none (the paper: 0.25 m).
pub const DEFAULT_SWITCH_RADIUS: f64 = 0.25;

/// What the LIDAR can check about a waypoint's position (paper, section 3.2.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Constraint {
    /// Nothing: the waypoint filter has no measurement for it.
    None,
    /// The waypoint lies `d` metres from one straight wall (paper Fig. 2).
    Wall {
        /// Distance to the wall, metres.
        d: f64,
    },
    /// The waypoint lies in a corner (paper Fig. 3): `d_x` from the wall whose
    /// normal is closer to the map x axis, `d_y` from the wall whose normal is
    /// closer to the map y axis.
    Corner {
        /// Distance to the wall with the (mostly) x-pointing normal, metres.
        d_x: f64,
        /// Distance to the wall with the (mostly) y-pointing normal, metres.
        d_y: f64,
    },
}

/// One waypoint in the map frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Waypoint {
    /// Nominal position from the file, map frame, metres.
    pub position: Point2,
    /// The geometric constraint the waypoint carries.
    pub constraint: Constraint,
}

/// An ordered list of waypoints (a course).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaypointList {
    /// Frame the coordinates are given in (always `map` for now).
    pub frame: String,
    /// The active waypoint switches to the next one when the believed pose is
    /// within this distance of the corrected waypoint, metres.
    pub switch_radius: f64,
    /// The waypoints in driving order.
    pub waypoints: Vec<Waypoint>,
}
