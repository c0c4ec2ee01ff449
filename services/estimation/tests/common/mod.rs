//! Synthetic worlds for the estimator tests: walls as line segments, an exact
//! ray caster against them, a rasteriser into an occupancy grid, and a
//! Hokuyo-like scan generator.
#![allow(dead_code)]

use mfnav_geom::{OdomSample, Point2, Pose2, Scan};
use mfnav_world::{Cell, OccupancyGrid};
use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rand_distr::{Distribution, Normal};

/// Walls as segments.
#[derive(Debug, Clone, Default)]
pub struct World {
    pub segs: Vec<(Point2, Point2)>,
}

pub fn p(x: f64, y: f64) -> Point2 {
    Point2::new(x, y)
}

impl World {
    pub fn wall(mut self, a: Point2, b: Point2) -> Self {
        self.segs.push((a, b));
        self
    }
    /// Axis-aligned box outline.
    pub fn boxed(self, x0: f64, y0: f64, x1: f64, y1: f64) -> Self {
        self.wall(p(x0, y0), p(x1, y0))
            .wall(p(x1, y0), p(x1, y1))
            .wall(p(x1, y1), p(x0, y1))
            .wall(p(x0, y1), p(x0, y0))
    }

    /// Distance along unit `dir` from `o` to the first wall, if within `max`.
    pub fn raycast(&self, o: Point2, dir: Point2, max: f64) -> Option<f64> {
        let mut best = f64::INFINITY;
        for &(a, b) in &self.segs {
            let e = b - a;
            let den = dir.cross(e);
            if den.abs() < 1e-12 {
                continue;
            }
            let ao = a - o;
            let t = ao.cross(e) / den;
            let s = ao.cross(dir) / den;
            if t > 1e-9 && (-1e-9..=1.0 + 1e-9).contains(&s) && t < best {
                best = t;
            }
        }
        (best <= max).then_some(best)
    }

    /// A scan from the sensor at `pose` (mount at the robot origin).
    pub fn scan(
        &self,
        pose: Pose2,
        cfg: &ScanCfg,
        rng: &mut Xoshiro256PlusPlus,
        stamp_ns: u64,
    ) -> Scan {
        let noise = Normal::new(0.0, cfg.noise).unwrap();
        let ranges = (0..cfg.beams)
            .map(|i| {
                let a = cfg.angle_min as f64 + i as f64 * cfg.increment() as f64;
                let (s, c) = (pose.yaw + a).sin_cos();
                match self.raycast(pose.position(), p(c, s), cfg.range_max) {
                    Some(r) => (r + noise.sample(rng)) as f32,
                    None => f32::INFINITY,
                }
            })
            .collect();
        Scan {
            seq: stamp_ns / 1000,
            stamp_ns,
            angle_min: cfg.angle_min,
            angle_increment: cfg.increment(),
            range_min: 0.1,
            range_max: cfg.range_max as f32,
            scan_time: 0.025,
            ranges,
            intensities: vec![],
            mount: Pose2::default(),
        }
    }

    /// Rasterises the walls into a grid covering `[min, max]`.
    pub fn grid(&self, res: f64, min: Point2, max: Point2) -> OccupancyGrid {
        let w = ((max.x - min.x) / res).ceil() as usize;
        let h = ((max.y - min.y) / res).ceil() as usize;
        let mut g = OccupancyGrid::new(w, h, res, Pose2::new(min.x, min.y, 0.0), Cell::Free);
        for &(a, b) in &self.segs {
            let n = ((b - a).norm() / (0.25 * res)).ceil() as usize + 1;
            for k in 0..=n {
                let q = a + (b - a).scale(k as f64 / n as f64);
                if let Some((c, r)) = g.cell_of(q) {
                    g.set(c, r, Cell::Occupied);
                }
            }
        }
        g
    }
}

/// Scan geometry (default: Hokuyo UTM-30LX, 270 deg in 1081 beams).
#[derive(Debug, Clone)]
pub struct ScanCfg {
    pub beams: usize,
    pub angle_min: f32,
    pub fov: f32,
    pub range_max: f64,
    pub noise: f64,
}

impl Default for ScanCfg {
    fn default() -> Self {
        Self {
            beams: 1081,
            angle_min: -135f32.to_radians(),
            fov: 270f32.to_radians(),
            range_max: 30.0,
            noise: 0.01,
        }
    }
}

impl ScanCfg {
    pub fn increment(&self) -> f32 {
        self.fov / (self.beams - 1) as f32
    }
}

pub fn rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

pub fn odom(stamp_ns: u64, pose: Pose2) -> OdomSample {
    OdomSample {
        seq: stamp_ns / 1000,
        stamp_ns,
        pose,
        linear: 0.0,
        angular: 0.0,
    }
}

pub fn cov3(sxy: f64, syaw: f64) -> [[f64; 3]; 3] {
    [
        [sxy * sxy, 0.0, 0.0],
        [0.0, sxy * sxy, 0.0],
        [0.0, 0.0, syaw * syaw],
    ]
}
