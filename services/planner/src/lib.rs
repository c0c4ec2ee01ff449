//! Artificial potential field planner and waypoint sequencing.
