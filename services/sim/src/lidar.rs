//! LIDAR simulation by ray casting on the occupancy grid, with moving discs.

use crate::pedestrians::Pedestrian;
use mfnav_geom::{Point2, Pose2, Scan};
use mfnav_world::OccupancyGrid;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// What a planar scanner measures and how it is mounted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LidarProfile {
    /// Field of view, radians, centred on the sensor x axis.
    pub fov: f64,
    /// Number of beams (the first at `-fov/2`, the last at `+fov/2`).
    pub beams: usize,
    /// Shortest valid range, metres.
    pub range_min: f64,
    /// Longest valid range, metres.
    pub range_max: f64,
    /// Scans per second.
    pub scan_hz: f64,
    /// Standard deviation of the range noise, metres.
    pub range_sigma: f64,
    /// Pose of the sensor in `base_link`.
    pub mount: Pose2,
}

impl Default for LidarProfile {
    fn default() -> Self {
        Self::utm_30lx()
    }
}

impl LidarProfile {
    /// Hokuyo UTM-30LX: 270 degrees in 0.25 degree steps (1081 beams),
    /// 0.1-30 m, 40 Hz, about 30 mm range noise; mounted 0.45 m ahead of
    /// `base_link` on the centre line, facing forward.
    pub fn utm_30lx() -> Self {
        Self {
            fov: 270f64.to_radians(),
            beams: 1081,
            range_min: 0.1,
            range_max: 30.0,
            scan_hz: 40.0,
            range_sigma: 0.03,
            mount: Pose2::new(0.45, 0.0, 0.0),
        }
    }

    /// A 180-degree, 361-beam (0.5 degree) scanner, 0.1-30 m, 40 Hz, 30 mm
    /// noise, mounted like [`LidarProfile::utm_30lx`].
    pub fn half_circle_361() -> Self {
        Self {
            fov: 180f64.to_radians(),
            beams: 361,
            ..Self::utm_30lx()
        }
    }

    /// The value reported for a beam with no return: `range_max + 1`, above
    /// `range_max`, so every consumer (see `Scan::valid_range`) skips it, as
    /// many drivers do.
    pub fn no_return(&self) -> f32 {
        (self.range_max + 1.0) as f32
    }

    /// Angle between beams, radians.
    pub fn angle_increment(&self) -> f64 {
        if self.beams > 1 {
            self.fov / (self.beams - 1) as f64
        } else {
            0.0
        }
    }
}

/// A scanner with its beam directions precomputed.
#[derive(Debug, Clone)]
pub struct Lidar {
    profile: LidarProfile,
    /// `(cos, sin)` of each beam angle in the sensor frame.
    dirs: Vec<(f64, f64)>,
}

impl Lidar {
    /// Prepares a scanner from its profile.
    pub fn new(profile: LidarProfile) -> Self {
        let inc = profile.angle_increment();
        let a0 = -0.5 * profile.fov;
        let dirs = (0..profile.beams)
            .map(|i| {
                let (s, c) = (a0 + i as f64 * inc).sin_cos();
                (c, s)
            })
            .collect();
        Self { profile, dirs }
    }

    /// The profile.
    pub fn profile(&self) -> &LidarProfile {
        &self.profile
    }

    /// One scan from the sensor at `sensor_pose` (map frame; that is
    /// `robot.compose(profile.mount)`), seeing the grid and the discs
    /// `pedestrians` (their positions at the scan time). Ranges get Gaussian
    /// noise; a return below `range_min` or beyond `range_max` is reported
    /// as [`LidarProfile::no_return`]. `seq` and `stamp_ns` are left 0 for
    /// the caller.
    pub fn scan<R: Rng + ?Sized>(
        &self,
        grid: &OccupancyGrid,
        sensor_pose: Pose2,
        rng: &mut R,
        pedestrians: &[(Point2, f64)],
    ) -> Scan {
        let p = &self.profile;
        let (sy, cy) = sensor_pose.yaw.sin_cos();
        let from = sensor_pose.position();
        let none = p.no_return();
        let ranges = self
            .dirs
            .iter()
            .map(|&(c, s)| {
                // Beam direction in the map frame.
                let d = Point2::new(c * cy - s * sy, s * cy + c * sy);
                let mut r = grid
                    .raycast_dir(from, d, p.range_max)
                    .unwrap_or(f64::INFINITY);
                for &(centre, radius) in pedestrians {
                    if let Some(t) = ray_circle(from, d, centre, radius)
                        && t < r
                    {
                        r = t;
                    }
                }
                if !r.is_finite() {
                    return none;
                }
                let z: f64 = if p.range_sigma > 0.0 {
                    StandardNormal.sample(rng)
                } else {
                    0.0
                };
                let m = r + p.range_sigma * z;
                if m < p.range_min || m > p.range_max {
                    none
                } else {
                    m as f32
                }
            })
            .collect();
        Scan {
            seq: 0,
            stamp_ns: 0,
            angle_min: (-0.5 * p.fov) as f32,
            angle_increment: p.angle_increment() as f32,
            range_min: p.range_min as f32,
            range_max: p.range_max as f32,
            scan_time: if p.scan_hz > 0.0 {
                (1.0 / p.scan_hz) as f32
            } else {
                0.0
            },
            ranges,
            intensities: Vec::new(),
            mount: p.mount,
        }
    }

    /// Like [`Lidar::scan`] with the pedestrians given as walkers at time `t`.
    pub fn scan_with_walkers<R: Rng + ?Sized>(
        &self,
        grid: &OccupancyGrid,
        sensor_pose: Pose2,
        rng: &mut R,
        walkers: &[Pedestrian],
        t: f64,
    ) -> Scan {
        let discs: Vec<(Point2, f64)> = walkers.iter().map(|w| (w.position(t), w.radius)).collect();
        self.scan(grid, sensor_pose, rng, &discs)
    }
}

/// Distance along the unit ray `from + t d` (t >= 0) to the circle of
/// `radius` around `centre`; `None` when missed. A start inside the circle
/// gives 0.
pub fn ray_circle(from: Point2, d: Point2, centre: Point2, radius: f64) -> Option<f64> {
    let m = from - centre;
    let b = m.dot(d);
    let c = m.dot(m) - radius * radius;
    if c <= 0.0 {
        return Some(0.0);
    }
    if b > 0.0 {
        return None;
    }
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    Some(-b - disc.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use mfnav_world::Cell;
    use rand::SeedableRng;
    use rand::rngs::Xoshiro256PlusPlus;

    fn room() -> OccupancyGrid {
        let mut g = OccupancyGrid::new(200, 200, 0.05, Pose2::new(-5.0, -5.0, 0.0), Cell::Free);
        for i in 0..200 {
            for k in [0, 199] {
                g.set(i, k, Cell::Occupied);
                g.set(k, i, Cell::Occupied);
            }
        }
        g
    }

    #[test]
    fn noiseless_scan_matches_walls_and_sees_discs() {
        let prof = LidarProfile {
            range_sigma: 0.0,
            ..LidarProfile::utm_30lx()
        };
        let lidar = Lidar::new(prof.clone());
        let g = room();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let s = lidar.scan(&g, Pose2::new(0.0, 0.0, 0.0), &mut rng, &[]);
        assert_eq!(s.ranges.len(), 1081);
        let mid = 540;
        assert!((s.beam_angle(mid)).abs() < 1e-6);
        // Inner face of the east wall at x = 4.95.
        assert!((s.ranges[mid] - 4.95).abs() < 1e-5, "{}", s.ranges[mid]);
        // Beam 180 points at -90 deg: south face at y = -4.95.
        assert!((s.ranges[180] - 4.95).abs() < 1e-4, "{}", s.ranges[180]);
        let s = lidar.scan(
            &g,
            Pose2::default(),
            &mut rng,
            &[(Point2::new(2.0, 0.0), 0.25)],
        );
        assert!((s.ranges[mid] - 1.75).abs() < 1e-5);
        // Out of range: no return above range_max.
        let short = Lidar::new(LidarProfile {
            range_max: 2.0,
            range_sigma: 0.0,
            ..LidarProfile::half_circle_361()
        });
        let s = short.scan(&g, Pose2::default(), &mut rng, &[]);
        assert_eq!(s.ranges.len(), 361);
        assert!(s.ranges.iter().all(|&r| r == 3.0));
        assert_eq!(s.valid_range(180), None);
    }

    #[test]
    fn range_noise_has_configured_sigma() {
        let lidar = Lidar::new(LidarProfile::utm_30lx());
        let g = room();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        let mut errs = Vec::new();
        for _ in 0..50 {
            let s = lidar.scan(&g, Pose2::default(), &mut rng, &[]);
            errs.push(s.ranges[540] as f64 - 4.95);
        }
        let sd = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
        assert!((sd - 0.03).abs() < 0.01, "{sd}");
    }

    #[test]
    fn ray_circle_cases() {
        let o = Point2::new(0.0, 0.0);
        let x = Point2::new(1.0, 0.0);
        assert_eq!(ray_circle(o, x, Point2::new(3.0, 0.0), 1.0), Some(2.0));
        assert_eq!(ray_circle(o, x, Point2::new(-3.0, 0.0), 1.0), None);
        assert_eq!(ray_circle(o, x, Point2::new(3.0, 1.5), 1.0), None);
        assert_eq!(ray_circle(o, x, Point2::new(0.2, 0.0), 1.0), Some(0.0));
    }
}
