//! One `Planner::plan` cycle with a full UTM-30LX scan (1081 points) of a
//! corridor, the size of input the navigator handles at 40 Hz.

use mfnav_geom::{Point2, Pose2};
use mfnav_planner::{Goal, PlanInput, Planner, PlannerParams};

fn main() {
    divan::main();
}

/// 1081 beams over 270 degrees in a 2.4 m wide corridor.
fn corridor_scan() -> Vec<Point2> {
    (0..1081)
        .map(|i| {
            let a = (-135.0_f64 + 0.25 * i as f64).to_radians();
            let (s, c) = a.sin_cos();
            // Walls at y = +-1.2, an end wall at x = 8.
            let mut r = 30.0_f64;
            if s.abs() > 1e-9 {
                r = r.min(1.2 / s.abs());
            }
            if c > 1e-9 {
                r = r.min(8.0 / c);
            }
            Point2::new(r * c, r * s)
        })
        .collect()
}

#[divan::bench]
fn plan_1081_points(bencher: divan::Bencher) {
    let obstacles = corridor_scan();
    let mut planner = Planner::new(PlannerParams::default()).unwrap();
    let mut now_ns = 1_000_000_000_u64;
    bencher.bench_local(|| {
        now_ns += 25_000_000;
        planner.plan(divan::black_box(PlanInput {
            now_ns,
            pose: Pose2::new(0.0, 0.3, 0.1),
            pose_stamp_ns: now_ns,
            goal: Some(Goal {
                index: 0,
                position: Point2::new(6.0, 0.0),
            }),
            obstacles: &obstacles,
            scan_stamp_ns: now_ns,
            last_cmd: None,
        }))
    });
}
