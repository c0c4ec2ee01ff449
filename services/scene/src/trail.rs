//! A path drawn behind the robot.

use crate::frames;
use crate::scene::{pose3, timestamp};
use foxglove::messages::PosesInFrame;
use ipc_types::Pose2D;
use std::collections::VecDeque;

/// The poses a robot went through, one kept every `min_step` metres, at
/// most `max_len` (the oldest forgotten): a bounded trail however long the
/// run.
#[derive(Debug, Clone)]
pub struct Trail {
    poses: VecDeque<Pose2D>,
    min_step: f64,
    max_len: usize,
    stamp_ns: u64,
}

impl Trail {
    /// An empty trail.
    pub fn new(min_step: f64, max_len: usize) -> Self {
        Self {
            poses: VecDeque::new(),
            min_step,
            max_len: max_len.max(1),
            stamp_ns: 0,
        }
    }

    /// Adds `p` if it is at least `min_step` from the last kept pose (or
    /// the trail is empty); non-finite poses are ignored. Returns whether
    /// it was kept.
    pub fn push(&mut self, stamp_ns: u64, p: &Pose2D) -> bool {
        if !(p.x.is_finite() && p.y.is_finite() && p.yaw.is_finite()) {
            return false;
        }
        // The trail is as recent as the last pose offered, kept or not.
        self.stamp_ns = stamp_ns;
        if let Some(last) = self.poses.back()
            && (p.x - last.x).hypot(p.y - last.y) < self.min_step
        {
            return false;
        }
        if self.poses.len() == self.max_len {
            self.poses.pop_front();
        }
        self.poses.push_back(*p);
        true
    }

    /// Number of poses kept.
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    /// Whether nothing was kept yet.
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// The trail as a `foxglove.PosesInFrame` in frame `map`, stamped with
    /// the last pose offered.
    pub fn to_poses(&self) -> PosesInFrame {
        PosesInFrame {
            timestamp: Some(timestamp(self.stamp_ns)),
            frame_id: frames::MAP.into(),
            poses: self
                .poses
                .iter()
                .map(|p| pose3(p.x, p.y, 0.0, p.yaw))
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trail_keeps_one_pose_per_step_and_forgets_the_oldest() {
        let mut t = Trail::new(0.1, 3);
        let at = |x: f64| Pose2D {
            x,
            y: 0.0,
            yaw: 0.0,
        };
        assert!(t.push(1, &at(0.0)));
        assert!(!t.push(2, &at(0.05)));
        assert!(t.push(3, &at(0.1)));
        assert!(!t.push(
            4,
            &Pose2D {
                x: f64::NAN,
                y: 0.0,
                yaw: 0.0
            }
        ));
        assert!(t.push(5, &at(0.3)));
        assert!(t.push(6, &at(0.5)));
        assert!(!t.push(7, &at(0.52)));
        assert_eq!(t.len(), 3);
        let poses = t.to_poses();
        assert_eq!(poses.poses[0].position.unwrap().x, 0.1);
        assert_eq!(poses.timestamp.unwrap().nsec(), 7);
    }
}
