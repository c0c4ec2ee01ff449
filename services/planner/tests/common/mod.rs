//! A tiny closed-loop test bench: wall segments, a ray-cast LIDAR shaped
//! like the UTM-30LX (1081 beams over 270 degrees), and an ideal
//! differential drive that executes the commanded twist.

#![allow(dead_code)]

use mfnav_geom::{Point2, Pose2, Scan, Twist};
use mfnav_planner::{Footprint, Goal, PlanInput, PlanOutput, Planner, PlannerParams};

/// A straight wall from `a` to `b`.
#[derive(Debug, Clone, Copy)]
pub struct Segment {
    pub a: Point2,
    pub b: Point2,
}

/// A world made of wall segments.
#[derive(Debug, Clone, Default)]
pub struct World {
    pub segments: Vec<Segment>,
}

impl World {
    pub fn wall(mut self, ax: f64, ay: f64, bx: f64, by: f64) -> Self {
        self.segments.push(Segment {
            a: Point2::new(ax, ay),
            b: Point2::new(bx, by),
        });
        self
    }

    /// A solid rectangular block (four walls).
    pub fn block(self, x0: f64, y0: f64, x1: f64, y1: f64) -> Self {
        self.wall(x0, y0, x1, y0)
            .wall(x1, y0, x1, y1)
            .wall(x1, y1, x0, y1)
            .wall(x0, y1, x0, y0)
    }

    /// Distance along the ray `origin + t * dir` (unit `dir`) to the first wall.
    pub fn cast(&self, origin: Point2, dir: Point2, max: f64) -> Option<f64> {
        let mut best: Option<f64> = None;
        for s in &self.segments {
            let e = s.b - s.a;
            let denom = dir.cross(e);
            if denom.abs() < 1e-12 {
                continue;
            }
            let w = s.a - origin;
            let t = w.cross(e) / denom;
            let u = w.cross(dir) / denom;
            if t > 0.0 && t <= max && (0.0..=1.0).contains(&u) && best.is_none_or(|b| t < b) {
                best = Some(t);
            }
        }
        best
    }

    /// A 270 degree, 0.25 degree scan from a LIDAR at `base_link`.
    pub fn scan(&self, pose: Pose2, stamp_ns: u64) -> Scan {
        let n = 1081;
        let angle_min = (-135.0_f32).to_radians();
        let angle_increment = 0.25_f32.to_radians();
        let range_max = 30.0_f32;
        let ranges = (0..n)
            .map(|i| {
                let a = pose.yaw + angle_min as f64 + i as f64 * angle_increment as f64;
                self.cast(
                    pose.position(),
                    Point2::new(a.cos(), a.sin()),
                    range_max as f64,
                )
                .map_or(f32::INFINITY, |r| r as f32)
            })
            .collect();
        Scan {
            stamp_ns,
            angle_min,
            angle_increment,
            range_min: 0.1,
            range_max,
            scan_time: 0.025,
            ranges,
            ..Scan::default()
        }
    }

    /// True when the footprint at `pose` touches or crosses a wall.
    pub fn collides(&self, fp: &Footprint, pose: Pose2) -> bool {
        let corners = fp.corners().map(|c| pose.transform_point(c));
        for s in &self.segments {
            // A wall end inside the footprint.
            for end in [s.a, s.b] {
                if fp.contains(pose.inverse_transform_point(end)) {
                    return true;
                }
            }
            // A wall crossing a footprint edge.
            for k in 0..4 {
                if segments_cross(corners[k], corners[(k + 1) % 4], s.a, s.b) {
                    return true;
                }
            }
        }
        false
    }

    /// Smallest distance from the footprint at `pose` to any wall, sampled
    /// along the walls every 5 mm.
    pub fn clearance(&self, fp: &Footprint, pose: Pose2) -> f64 {
        let mut best = f64::INFINITY;
        for s in &self.segments {
            let len = s.a.distance(s.b);
            let n = (len / 0.005).ceil().max(1.0) as usize;
            for i in 0..=n {
                let p = s.a + (s.b - s.a).scale(i as f64 / n as f64);
                best = best.min(fp.distance_to(pose.inverse_transform_point(p)));
            }
        }
        best
    }
}

fn segments_cross(p1: Point2, p2: Point2, q1: Point2, q2: Point2) -> bool {
    let d1 = (p2 - p1).cross(q1 - p1);
    let d2 = (p2 - p1).cross(q2 - p1);
    let d3 = (q2 - q1).cross(p1 - q1);
    let d4 = (q2 - q1).cross(p2 - q1);
    d1 * d2 <= 0.0 && d3 * d4 <= 0.0
}

/// Exact unicycle integration of `cmd` over `dt` seconds.
pub fn integrate(pose: Pose2, cmd: Twist, dt: f64) -> Pose2 {
    let (v, w) = (cmd.linear, cmd.angular);
    if w.abs() < 1e-9 {
        let (s, c) = pose.yaw.sin_cos();
        Pose2::new(pose.x + v * dt * c, pose.y + v * dt * s, pose.yaw)
    } else {
        let yaw = pose.yaw + w * dt;
        Pose2::new(
            pose.x + v / w * (yaw.sin() - pose.yaw.sin()),
            pose.y - v / w * (yaw.cos() - pose.yaw.cos()),
            yaw,
        )
        .normalized()
    }
}

/// One closed-loop cycle.
#[derive(Debug, Clone, Copy)]
pub struct Step {
    pub t_s: f64,
    /// Pose the command was computed at.
    pub pose: Pose2,
    pub out: PlanOutput,
}

/// Control period of the closed-loop tests, s (20 Hz).
pub const DT: f64 = 0.05;

/// Runs the planner in closed loop towards a fixed goal until `done`
/// returns true or `max_s` seconds have passed. Panics on a collision.
pub fn simulate(
    params: PlannerParams,
    world: &World,
    start: Pose2,
    goal: Point2,
    max_s: f64,
    mut done: impl FnMut(&Step) -> bool,
) -> Vec<Step> {
    let fp = params.footprint;
    let mut planner = Planner::new(params).expect("valid params");
    let mut pose = start;
    let mut trace = Vec::new();
    let t0_ns = 1_000_000_000_u64;
    let steps = (max_s / DT).ceil() as u64;
    for k in 0..steps {
        let now_ns = t0_ns + k * (DT * 1e9) as u64;
        let scan = world.scan(pose, now_ns);
        let obstacles = scan.points_in_base();
        let out = planner.plan(PlanInput {
            now_ns,
            pose,
            pose_stamp_ns: now_ns,
            goal: Some(Goal {
                index: 0,
                position: goal,
            }),
            obstacles: &obstacles,
            scan_stamp_ns: now_ns,
            last_cmd: None,
        });
        let step = Step {
            t_s: k as f64 * DT,
            pose,
            out,
        };
        trace.push(step);
        pose = integrate(pose, out.cmd, DT);
        assert!(
            !world.collides(&fp, pose),
            "collision at t = {:.2} s, pose {pose:?}, last output {out:?}",
            step.t_s
        );
        if done(&step) {
            break;
        }
    }
    trace
}
