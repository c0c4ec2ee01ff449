//! Self-position and waypoint particle filters with mutual feedback.
