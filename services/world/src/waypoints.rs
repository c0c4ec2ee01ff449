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
    /// For a [`Constraint::Wall`]: the map-frame direction of the wall's
    /// normal, pointing from the wall to the waypoint, radians. With it the
    /// wall fitted in a scan also measures the robot's heading (the
    /// estimator's `paper+heading` feedback). Corners have theirs in
    /// [`Waypoint::corner_yaws`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_yaw: Option<f64>,
    /// For a [`Constraint::Corner`]: the map-frame directions of the normals
    /// of the walls `d_x` and `d_y` are measured from (each pointing from
    /// its wall to the waypoint), radians. With them the corner's walls may
    /// meet at any angle; without them they are roughly perpendicular and
    /// told apart by the map axes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corner_yaws: Option<[f64; 2]>,
}

impl Waypoint {
    /// A waypoint without a wall direction.
    pub fn new(position: Point2, constraint: Constraint) -> Self {
        Self {
            position,
            constraint,
            wall_yaw: None,
            corner_yaws: None,
        }
    }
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

/// What happened to the active waypoint in one [`Sequencer::update`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SequenceEvent {
    /// Still driving towards waypoint `active`.
    Driving {
        /// Index of the active waypoint.
        active: usize,
    },
    /// Waypoint `reached` was reached; the next one is now active.
    Switched {
        /// The waypoint just reached.
        reached: usize,
        /// The new active waypoint.
        active: usize,
    },
    /// The last waypoint was reached: the course is finished.
    Finished,
}

/// The waypoint switching rule (paper, section 4.1): the active waypoint
/// switches to the next when the believed pose comes within the switch radius
/// of the active *corrected* waypoint. One implementation, used by the
/// estimator (which owns the active index it publishes) and by the in-process
/// runner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sequencer {
    active: usize,
    count: usize,
    switch_radius: f64,
    finished: bool,
}

impl Sequencer {
    /// A sequencer at the first of `count` waypoints.
    pub fn new(count: usize, switch_radius: f64) -> Self {
        Self {
            active: 0,
            count,
            switch_radius,
            finished: count == 0,
        }
    }
    /// Index of the active waypoint (equal to the count once finished).
    pub fn active(&self) -> usize {
        if self.finished {
            self.count
        } else {
            self.active
        }
    }
    /// True once the last waypoint was reached.
    pub fn is_finished(&self) -> bool {
        self.finished
    }
    /// Applies the switching rule for the believed position and the active
    /// waypoint's corrected position.
    pub fn update(&mut self, believed: Point2, corrected_active: Point2) -> SequenceEvent {
        if self.finished {
            return SequenceEvent::Finished;
        }
        if believed.distance(corrected_active) > self.switch_radius {
            return SequenceEvent::Driving {
                active: self.active,
            };
        }
        let reached = self.active;
        if reached + 1 >= self.count {
            self.finished = true;
            return SequenceEvent::Finished;
        }
        self.active += 1;
        SequenceEvent::Switched {
            reached,
            active: self.active,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sequencer_switches_inside_radius_and_finishes_after_last() {
        let mut s = Sequencer::new(2, 0.25);
        let wp0 = Point2::new(0.0, 5.0);
        let wp1 = Point2::new(3.0, 5.0);
        assert_eq!(
            s.update(Point2::new(0.0, 4.7), wp0),
            SequenceEvent::Driving { active: 0 }
        );
        assert_eq!(
            s.update(Point2::new(0.0, 4.8), wp0),
            SequenceEvent::Switched {
                reached: 0,
                active: 1
            }
        );
        assert_eq!(
            s.update(Point2::new(2.9, 5.1), wp1),
            SequenceEvent::Finished
        );
        assert!(s.is_finished());
        assert_eq!(s.active(), 2);
    }
}
