//! Sensor readings in the form the algorithms consume.
//!
//! Field types mirror the wire messages in `ipc-types` (ranges and angles as
//! `f32`, like ROS `sensor_msgs/LaserScan`; poses as `f64`), so converting a
//! message into these types and back is lossless. That is what lets an
//! in-process run and a multi-process run of the same seed agree bit for bit.

use crate::{Point2, Pose2};
use serde::{Deserialize, Serialize};

/// A planar laser scan in the sensor frame.
///
/// Beam `i` points at `angle_min + i * angle_increment` (radians, counter-
/// clockwise, 0 = sensor x axis). A range that is NaN, infinite, below
/// `range_min` or at or above `range_max` means "no return" and is skipped by every
/// consumer (see [`Scan::valid_range`]).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Scan {
    /// Producer's sequence number.
    pub seq: u64,
    /// Acquisition time of the first beam, nanoseconds on the producer's clock.
    pub stamp_ns: u64,
    /// Angle of the first beam, radians.
    pub angle_min: f32,
    /// Angle between consecutive beams, radians.
    pub angle_increment: f32,
    /// Shortest valid range, metres.
    pub range_min: f32,
    /// Longest valid range, metres.
    pub range_max: f32,
    /// Time for one full revolution, seconds.
    pub scan_time: f32,
    /// Ranges, metres.
    pub ranges: Vec<f32>,
    /// Intensities (empty when the sensor gives none).
    pub intensities: Vec<f32>,
    /// Pose of the sensor on the robot (`base_link` -> laser).
    pub mount: Pose2,
}

impl Scan {
    /// The scan as a borrowed view (what the algorithms take, so a scan in
    /// shared memory is used in place, without a copy).
    pub fn view(&self) -> ScanView<'_> {
        ScanView {
            seq: self.seq,
            stamp_ns: self.stamp_ns,
            angle_min: self.angle_min,
            angle_increment: self.angle_increment,
            range_min: self.range_min,
            range_max: self.range_max,
            scan_time: self.scan_time,
            ranges: &self.ranges,
            intensities: &self.intensities,
            mount: self.mount,
        }
    }

    /// Angle of beam `i` in the sensor frame.
    pub fn beam_angle(&self, i: usize) -> f64 {
        self.view().beam_angle(i)
    }

    /// The range of beam `i` if it is a real return.
    pub fn valid_range(&self, i: usize) -> Option<f64> {
        self.view().valid_range(i)
    }

    /// End points of all valid beams in the robot (`base_link`) frame.
    pub fn points_in_base(&self) -> Vec<Point2> {
        self.view().points_in_base()
    }

    /// End points of all valid beams in the frame in which the robot is at `robot`.
    pub fn points_in_frame(&self, robot: Pose2) -> Vec<Point2> {
        self.view().points_in_frame(robot)
    }
}

/// A laser scan whose ranges are borrowed: from a [`Scan`] ([`Scan::view`])
/// or straight from a message in shared memory. Same fields and meaning as
/// [`Scan`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanView<'a> {
    /// Producer's sequence number.
    pub seq: u64,
    /// Acquisition time of the first beam, nanoseconds on the producer's clock.
    pub stamp_ns: u64,
    /// Angle of the first beam, radians.
    pub angle_min: f32,
    /// Angle between consecutive beams, radians.
    pub angle_increment: f32,
    /// Shortest valid range, metres.
    pub range_min: f32,
    /// Longest valid range, metres.
    pub range_max: f32,
    /// Time for one full revolution, seconds.
    pub scan_time: f32,
    /// Ranges, metres.
    pub ranges: &'a [f32],
    /// Intensities (empty when the sensor gives none).
    pub intensities: &'a [f32],
    /// Pose of the sensor on the robot (`base_link` -> laser).
    pub mount: Pose2,
}

impl<'a> From<&'a Scan> for ScanView<'a> {
    fn from(scan: &'a Scan) -> Self {
        scan.view()
    }
}

impl ScanView<'_> {
    /// An owned copy.
    pub fn to_scan(&self) -> Scan {
        Scan {
            seq: self.seq,
            stamp_ns: self.stamp_ns,
            angle_min: self.angle_min,
            angle_increment: self.angle_increment,
            range_min: self.range_min,
            range_max: self.range_max,
            scan_time: self.scan_time,
            ranges: self.ranges.to_vec(),
            intensities: self.intensities.to_vec(),
            mount: self.mount,
        }
    }

    /// Angle of beam `i` in the sensor frame.
    pub fn beam_angle(&self, i: usize) -> f64 {
        self.angle_min as f64 + i as f64 * self.angle_increment as f64
    }

    /// The range of beam `i` if it is a real return: finite, at least
    /// `range_min` and below `range_max`. A reading at `range_max` is the
    /// sensor's "nothing within range" (laser drivers clamp misses to it; some
    /// logs have about 1 % of their beams there), not a wall at that distance
    /// (the ROS `sensor_msgs/LaserScan` convention; AMCL skips them too).
    pub fn valid_range(&self, i: usize) -> Option<f64> {
        let r = *self.ranges.get(i)?;
        (r.is_finite() && r >= self.range_min && r < self.range_max).then_some(r as f64)
    }

    /// End points of all valid beams in the robot (`base_link`) frame.
    pub fn points_in_base(&self) -> Vec<Point2> {
        self.points_from(self.mount)
    }

    /// End points of all valid beams, from the sensor at `sensor`.
    fn points_from(&self, sensor: Pose2) -> Vec<Point2> {
        let sensor = sensor.frame();
        (0..self.ranges.len())
            .filter_map(|i| {
                let r = self.valid_range(i)?;
                let a = self.beam_angle(i);
                Some(sensor.transform_point(Point2::new(r * a.cos(), r * a.sin())))
            })
            .collect()
    }

    /// End points of all valid beams in the frame in which the robot is at `robot`.
    pub fn points_in_frame(&self, robot: Pose2) -> Vec<Point2> {
        self.points_from(robot.compose(self.mount))
    }
}

/// One odometry reading: the robot pose in the `odom` frame and its velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct OdomSample {
    /// Producer's sequence number.
    pub seq: u64,
    /// Time of the reading, nanoseconds on the producer's clock.
    pub stamp_ns: u64,
    /// Pose of `base_link` in `odom`.
    pub pose: Pose2,
    /// Forward velocity, m/s.
    pub linear: f64,
    /// Yaw rate, rad/s.
    pub angular: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_ranges_are_skipped() {
        let scan = Scan {
            angle_min: 0.0,
            angle_increment: std::f32::consts::FRAC_PI_2,
            range_min: 0.1,
            range_max: 10.0,
            ranges: vec![1.0, f32::NAN, 11.0, 0.05, f32::INFINITY, 2.0],
            ..Scan::default()
        };
        let pts = scan.points_in_base();
        assert_eq!(pts.len(), 2);
        assert!((pts[0].x - 1.0).abs() < 1e-9 && pts[0].y.abs() < 1e-9);
    }

    #[test]
    fn a_reading_at_range_max_is_no_return() {
        let scan = Scan {
            angle_increment: 0.1,
            range_min: 0.1,
            range_max: 50.0,
            ranges: vec![49.99, 50.0, 50.5, f32::NEG_INFINITY],
            ..Scan::default()
        };
        assert_eq!(scan.valid_range(0), Some(49.99f32 as f64));
        assert_eq!(scan.valid_range(1), None, "clamped miss");
        assert_eq!(scan.valid_range(2), None);
        assert_eq!(scan.valid_range(3), None);
    }

    #[test]
    fn mount_pose_moves_points() {
        let scan = Scan {
            angle_min: 0.0,
            angle_increment: 0.1,
            range_min: 0.1,
            range_max: 10.0,
            ranges: vec![1.0],
            mount: Pose2::new(0.5, 0.0, 0.0),
            ..Scan::default()
        };
        let p = scan.points_in_frame(Pose2::new(1.0, 1.0, std::f64::consts::FRAC_PI_2));
        assert!((p[0].x - 1.0).abs() < 1e-9 && (p[0].y - 2.5).abs() < 1e-9);
    }
}
