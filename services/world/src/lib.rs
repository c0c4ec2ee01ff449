//! The static world the robot moves in: occupancy grid maps and waypoint lists.
//!
//! - [`OccupancyGrid`]: a 2-D grid in the ROS `map_server` convention (row 0
//!   is the bottom row at `origin.y`, cell `(col,row)` covers
//!   `origin + [col, col+1) x [row, row+1) * resolution`).
//! - [`WaypointList`]: the ordered waypoints of a course with the geometric
//!   constraint each one carries (the distance `d` to a wall, or `d_x`, `d_y`
//!   to two walls of a corner).
//!
//! Pure library: no clock, no shared memory.

mod grid;
mod waypoints;

pub use grid::{Cell, OccupancyGrid};
pub use waypoints::{
    Constraint, DEFAULT_SWITCH_RADIUS, SequenceEvent, Sequencer, Waypoint, WaypointList,
};
