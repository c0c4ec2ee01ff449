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
        self.points_from(self.mount, None)
    }

    /// End points of all valid beams in the frame in which the robot is at `robot`.
    pub fn points_in_frame(&self, robot: Pose2) -> Vec<Point2> {
        self.points_from(robot.compose(self.mount), None)
    }

    /// [`ScanView::points_in_frame`] with the beams' cosines and sines
    /// taken from `directions` (computed there once per scan geometry, not
    /// twice per beam per call): the same points, bit for bit.
    pub fn points_in_frame_with(
        &self,
        robot: Pose2,
        directions: &mut BeamDirections,
    ) -> Vec<Point2> {
        self.points_from(robot.compose(self.mount), Some(directions.of(self)))
    }

    /// End points of all valid beams, from the sensor at `sensor`; the
    /// beams' `(cos, sin)` from `directions` when given.
    fn points_from(&self, sensor: Pose2, directions: Option<&[(f64, f64)]>) -> Vec<Point2> {
        let sensor = sensor.frame();
        (0..self.ranges.len())
            .filter_map(|i| {
                let r = self.valid_range(i)?;
                let (c, s) = match directions {
                    Some(d) => d[i],
                    None => {
                        let a = self.beam_angle(i);
                        (a.cos(), a.sin())
                    }
                };
                Some(sensor.transform_point(Point2::new(r * c, r * s)))
            })
            .collect()
    }
}

/// The cosine and sine of every beam angle of a scan geometry (`angle_min`,
/// `angle_increment`, beam count), kept until the geometry changes: a LIDAR
/// sends the same angles in every scan, so a consumer that maps every scan's
/// points ([`ScanView::points_in_frame_with`]) pays for them once.
#[derive(Debug, Clone, Default)]
pub struct BeamDirections {
    geometry: Option<(u32, u32)>,
    dirs: Vec<(f64, f64)>,
}

impl BeamDirections {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// `(cos, sin)` of [`ScanView::beam_angle`] for every beam of `scan`.
    pub fn of(&mut self, scan: &ScanView<'_>) -> &[(f64, f64)] {
        let geometry = (scan.angle_min.to_bits(), scan.angle_increment.to_bits());
        if self.geometry != Some(geometry) || self.dirs.len() != scan.ranges.len() {
            self.dirs = (0..scan.ranges.len())
                .map(|i| {
                    let a = scan.beam_angle(i);
                    (a.cos(), a.sin())
                })
                .collect();
            self.geometry = Some(geometry);
        }
        &self.dirs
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

    /// The kept directions give the points computed afresh, bit for bit,
    /// and follow a change of the scan geometry.
    #[test]
    fn kept_beam_directions_give_the_same_points() {
        let mut scan = Scan {
            angle_min: -2.356,
            angle_increment: 0.004363,
            range_min: 0.1,
            range_max: 30.0,
            ranges: (0..1081).map(|i| 0.5 + (i % 97) as f32 * 0.3).collect(),
            mount: Pose2::new(0.2, -0.05, 0.01),
            ..Scan::default()
        };
        scan.ranges[7] = f32::NAN;
        let robot = Pose2::new(3.0, -4.0, 2.5);
        let bits = |p: &[Point2]| {
            p.iter()
                .map(|q| (q.x.to_bits(), q.y.to_bits()))
                .collect::<Vec<_>>()
        };
        let mut dirs = BeamDirections::new();
        for _ in 0..2 {
            let kept = scan.view().points_in_frame_with(robot, &mut dirs);
            assert_eq!(bits(&kept), bits(&scan.points_in_frame(robot)));
            assert_eq!(kept.len(), 1080);
        }
        // Another sensor: fewer beams, another start angle.
        scan.angle_min = -1.0;
        scan.ranges.truncate(500);
        let kept = scan.view().points_in_frame_with(robot, &mut dirs);
        assert_eq!(bits(&kept), bits(&scan.points_in_frame(robot)));
    }
}
