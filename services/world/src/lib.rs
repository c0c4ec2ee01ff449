//! The static world the robot moves in: occupancy grid maps and waypoint lists.
//!
//! - [`OccupancyGrid`]: a 2-D grid in the ROS `map_server` convention (row 0
//!   is the bottom row at `origin.y`, cell `(col,row)` covers
//!   `origin + [col, col+1) x [row, row+1) * resolution`).
//! - [`WaypointList`]: the ordered waypoints of a course with the geometric
//!   constraint each one carries (the distance `d` to a wall, or `d_x`, `d_y`
//!   to two walls of a corner).
//!
//! - Files: [`load_map`] / [`save_map`] for ROS `map_server` maps (YAML plus
//!   an image in any format map_server reads; saved as PGM), [`load_waypoints`] / [`save_waypoints_yaml`] for waypoint files
//!   (YAML or CSV), with errors that name the file, line and field.
//! - Geometry on the grid: [`OccupancyGrid::raycast`] (exact grid traversal,
//!   used by the LIDAR simulator) and [`OccupancyGrid::distance_field`] (exact
//!   Euclidean distance transform, used by likelihood-field models).
//!
//! Pure library: no clock, no shared memory; the only I/O is the explicit
//! load and save functions.

#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod grid;
mod map_io;
mod waypoint_io;
mod waypoints;

pub use grid::{Cell, GridTraversal, OccupancyGrid};
pub use map_io::{MAX_MAP_CELLS, MapError, load_map, map_from_parts, map_image_path, save_map};
pub use waypoint_io::{
    INFER_SEARCH_RADIUS, WaypointError, duplicate_waypoints, infer_constraint, load_waypoints,
    parse_waypoints, save_waypoints_yaml, waypoints_yaml_string,
};
pub use waypoints::{
    Constraint, DEFAULT_SWITCH_RADIUS, SequenceEvent, Sequencer, Waypoint, WaypointList,
};
