//! Estimator benchmarks (divan): `cargo bench -p mfnav-estimation`.
//!
//! - one LIDAR likelihood-field update, 2000 particles x 1081 beams and x 60
//!   beams (the per particle-beam cost is printed once at start-up from a
//!   separate timed loop, since divan reports per call);
//! - one dead-reckoning predict of 2000 particles;
//! - one waypoint measurement + feedback cycle (`Estimator::on_scan` in
//!   dead-reckoning mode next to a wall, feedback on).

use divan::{Bencher, black_box};
use mfnav_estimation::{
    BeamSet, Estimator, EstimatorParams, LikelihoodField, LikelihoodParams, MotionParams,
    PoseFilter, PoseFilterParams,
};
use mfnav_geom::{OdomSample, Point2, Pose2, Scan};
use mfnav_world::{Cell, Constraint, OccupancyGrid, Waypoint, WaypointList};
use std::time::Instant;

const PARTICLES: usize = 2000;

/// A 40 m x 30 m room at 5 cm with an inner block and posts.
fn room() -> OccupancyGrid {
    let res = 0.05;
    let (w, h) = (800, 600);
    let mut g = OccupancyGrid::new(w, h, res, Pose2::new(-2.0, -2.0, 0.0), Cell::Free);
    let wall = |a: Point2, b: Point2, g: &mut OccupancyGrid| {
        let n = ((b - a).norm() / (0.25 * res)).ceil() as usize + 1;
        for k in 0..=n {
            let q = a + (b - a).scale(k as f64 / n as f64);
            if let Some((c, r)) = g.cell_of(q) {
                g.set(c, r, Cell::Occupied);
            }
        }
    };
    for (a, b) in walls() {
        wall(a, b, &mut g);
    }
    g
}

/// The walls of [`room`]: the outer box and the inner block.
fn walls() -> [(Point2, Point2); 8] {
    let p = Point2::new;
    [
        (p(0.0, 0.0), p(36.0, 0.0)),
        (p(36.0, 0.0), p(36.0, 26.0)),
        (p(36.0, 26.0), p(0.0, 26.0)),
        (p(0.0, 26.0), p(0.0, 0.0)),
        (p(10.0, 8.0), p(26.0, 8.0)),
        (p(26.0, 8.0), p(26.0, 18.0)),
        (p(26.0, 18.0), p(10.0, 18.0)),
        (p(10.0, 18.0), p(10.0, 8.0)),
    ]
}

/// The range along `angle` (map frame) from `from` to the nearest wall of
/// [`room`], or `f32::INFINITY`.
fn cast(from: Point2, angle: f64) -> f32 {
    let d = Point2::new(angle.cos(), angle.sin());
    let cross = |a: Point2, b: Point2| a.x * b.y - a.y * b.x;
    walls()
        .iter()
        .filter_map(|&(a, b)| {
            let e = b - a;
            let den = cross(d, e);
            if den.abs() < 1e-12 {
                return None;
            }
            let w = a - from;
            let t = cross(w, e) / den;
            let u = cross(w, d) / den;
            (t > 0.0 && (0.0..=1.0).contains(&u)).then_some(t as f32)
        })
        .fold(f32::INFINITY, f32::min)
}

/// A scan of `beams` beams over 270 deg with plausible ranges.
fn scan(beams: usize) -> Scan {
    let inc = 270f32.to_radians() / (beams - 1) as f32;
    Scan {
        stamp_ns: 1,
        angle_min: -135f32.to_radians(),
        angle_increment: inc,
        range_min: 0.1,
        range_max: 30.0,
        ranges: (0..beams)
            .map(|i| 3.0 + 2.0 * ((i as f32) * 0.01).sin())
            .collect(),
        ..Scan::default()
    }
}

fn pose_filter() -> PoseFilter {
    let mut f = PoseFilter::new(
        PoseFilterParams {
            particles: PARTICLES,
            ..PoseFilterParams::default()
        },
        MotionParams::default(),
        1,
    );
    f.init_gaussian(
        Pose2::new(5.0, 4.0, 0.3),
        [[0.25, 0.0, 0.0], [0.0, 0.25, 0.0], [0.0, 0.0, 0.05]],
    );
    f
}

fn field_and_beams(beams: usize) -> (LikelihoodField, BeamSet) {
    let p = LikelihoodParams {
        max_beams: beams,
        ..LikelihoodParams::default()
    };
    let mut field = LikelihoodField::new(&room(), &p);
    let mut b = BeamSet::default();
    field.prepare(&scan(beams).view(), &p, &mut b);
    assert_eq!(b.len(), beams);
    (field, b)
}

fn main() {
    // Per particle-beam figures, printed before divan's table.
    for beams in [1081, 60] {
        let (field, b) = field_and_beams(beams);
        let mut f = pose_filter();
        let reps = if beams > 100 { 20 } else { 200 };
        f.weigh_lidar(&field, &b);
        let t = Instant::now();
        for _ in 0..reps {
            black_box(f.weigh_lidar(&field, &b));
        }
        let ns = t.elapsed().as_nanos() as f64 / reps as f64;
        println!(
            "likelihood field {PARTICLES} x {beams}: {:.3} ms per update, {:.2} ns per particle-beam",
            ns * 1e-6,
            ns / (PARTICLES * beams) as f64
        );
    }
    divan::main();
}

#[divan::bench(args = [1081, 60])]
fn likelihood_field_update(bencher: Bencher, beams: usize) {
    let (field, b) = field_and_beams(beams);
    let mut f = pose_filter();
    bencher.bench_local(|| black_box(f.weigh_lidar(&field, &b)));
}

#[divan::bench]
fn dead_reckoning_predict(bencher: Bencher) {
    let mut f = pose_filter();
    bencher.bench_local(|| f.predict_delta(black_box(Pose2::new(0.2, 0.01, 0.02))));
}

/// `feedback`: `position` is the paper's feedback (the wall's distance);
/// `heading` adds the heading from the wall (the waypoint gives its wall's
/// direction, `paper+heading`); `heading+wall-ahead` also has a corner 19 m
/// ahead whose end wall is in the scan, so the wall-ahead feedback runs too
/// (the most work a cycle does). `N` is the self-position filter's particle
/// count: the defaults' 5000 and the 2000 the cycle bound is stated for.
#[divan::bench(args = ["position", "heading", "heading+wall-ahead"], consts = [2000, 5000])]
fn waypoint_measurement_and_feedback<const N: usize>(bencher: Bencher, feedback: &str) {
    let heading = feedback != "position";
    let wall_ahead = feedback == "heading+wall-ahead";
    // Wall along y = 0, waypoint 1 m from it, robot 2 m from it, a 1081-beam
    // scan of the wall; every cycle has a motion update, so feedback runs.
    let mut waypoints = vec![Waypoint {
        position: Point2::new(1000.0, 1.0),
        constraint: Constraint::Wall { d: 1.0 },
        wall_yaw: heading.then_some(std::f64::consts::FRAC_PI_2),
        corner_yaws: None,
    }];
    let mut params = EstimatorParams::default();
    params.pose.particles = N;
    params.waypoint.heading_feedback = heading;
    if wall_ahead {
        waypoints.push(Waypoint {
            position: Point2::new(1019.0, 1.0),
            constraint: Constraint::Corner { d_x: 1.0, d_y: 1.0 },
            wall_yaw: None,
            corner_yaws: None,
        });
    }
    let wps = WaypointList {
        frame: "map".into(),
        switch_radius: 0.25,
        waypoints,
    };
    let mut est = Estimator::new(
        params,
        None,
        wps,
        Pose2::new(998.0, 2.3, 0.0),
        [[0.25, 0.0, 0.0], [0.0, 0.25, 0.0], [0.0, 0.0, 0.001]],
        3,
    )
    .unwrap();
    let beams = 1081;
    let inc = 270f32.to_radians() / (beams - 1) as f32;
    let amin = -135f32.to_radians();
    // The scan at each stop along the wall, cast before timing (the end
    // wall's distance changes with x).
    let stops: Vec<f64> = (0..6).map(|k| 998.0 + 0.21 * k as f64).collect();
    let casts: Vec<Vec<f32>> = stops
        .iter()
        .map(|&x| {
            (0..beams)
                .map(|i| {
                    let a = amin + i as f32 * inc;
                    // Wall 2 m to the right (y = 0 with the robot at y = 2),
                    // and with the corner ahead its end wall at x = 1020.
                    let side = if a.sin() < -0.05 {
                        -2.0 / a.sin()
                    } else {
                        f32::INFINITY
                    };
                    let end = if wall_ahead && a.cos() > 0.05 {
                        (1020.0 - x) as f32 / a.cos()
                    } else {
                        f32::INFINITY
                    };
                    let r = side.min(end);
                    if r > 30.0 { f32::INFINITY } else { r }
                })
                .collect()
        })
        .collect();
    let mut t = 0u64;
    // Back and forth, one stop per cycle: 0 1 2 3 4 5 4 3 2 1 0 ...
    let order: Vec<usize> = (0..stops.len()).chain((1..stops.len() - 1).rev()).collect();
    let mut step = 0usize;
    est.on_odom(&OdomSample {
        stamp_ns: t,
        pose: Pose2::new(stops[0], 2.0, 0.0),
        ..OdomSample::default()
    });
    bencher.bench_local(|| {
        t += 250_000_000;
        // Keep the robot near the waypoint: drive back and forth.
        step += 1;
        let k = order[step % order.len()];
        est.on_odom(&OdomSample {
            stamp_ns: t,
            pose: Pose2::new(stops[k], 2.0, 0.0),
            ..OdomSample::default()
        });
        let s = Scan {
            stamp_ns: t,
            angle_min: amin,
            angle_increment: inc,
            range_min: 0.1,
            range_max: 30.0,
            ranges: casts[k].clone(),
            ..Scan::default()
        };
        black_box(est.on_scan(&s))
    });
}

#[divan::bench]
fn full_lidar_map_cycle(bencher: Bencher) {
    // One estimator cycle in lidar-map mode with the wheel-odometry
    // defaults (5000 particles, 60 of 1081 beams, odometry-scale state,
    // cluster estimate, health, waypoint measurement and feedback): odom
    // past the update threshold, then the scan. The figure the README gives
    // as "CPU per filter update".
    let wps = WaypointList {
        frame: "map".into(),
        switch_radius: 0.25,
        waypoints: vec![Waypoint {
            position: Point2::new(5.0, 1.0),
            constraint: Constraint::Wall { d: 1.0 },
            wall_yaw: None,
            corner_yaws: None,
        }],
    };
    let params = EstimatorParams {
        mode: mfnav_estimation::Mode::LidarMap,
        ..EstimatorParams::default()
    };
    let mut est = Estimator::new(
        params,
        Some(room()),
        wps,
        Pose2::new(4.0, 2.0, 0.0),
        [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.001]],
        4,
    )
    .unwrap();
    let beams = 1081;
    let inc = 270f32.to_radians() / (beams - 1) as f32;
    let amin = -135f32.to_radians();
    // The room as seen from the true pose, at stops 0.21 m apart along
    // y = 2 (past update_min_d), driven forth and back: the filter stays
    // localised, as in normal operation (a scan the map does not explain
    // raises LOST and adds the recovery's injection). Cast before timing.
    let stops: Vec<(f64, Vec<f32>)> = (0..100)
        .map(|k| {
            let x = 4.0 + 0.21 * k as f64;
            let ranges = (0..beams)
                .map(|i| cast(Point2::new(x, 2.0), (amin + i as f32 * inc) as f64).min(29.0))
                .collect();
            (x, ranges)
        })
        .collect();
    let mut t = 0u64;
    let mut k = 0usize;
    let mut forward = true;
    est.on_odom(&OdomSample {
        stamp_ns: t,
        pose: Pose2::new(stops[0].0, 2.0, 0.0),
        ..OdomSample::default()
    });
    bencher.bench_local(|| {
        t += 250_000_000;
        if (forward && k + 1 == stops.len()) || (!forward && k == 0) {
            forward = !forward;
        }
        k = if forward { k + 1 } else { k - 1 };
        let (x, ranges) = &stops[k];
        est.on_odom(&OdomSample {
            stamp_ns: t,
            pose: Pose2::new(*x, 2.0, 0.0),
            ..OdomSample::default()
        });
        let s = Scan {
            stamp_ns: t,
            angle_min: amin,
            angle_increment: inc,
            range_min: 0.1,
            range_max: 30.0,
            ranges: ranges.clone(),
            ..Scan::default()
        };
        black_box(est.on_scan(&s))
    });
    assert!(!est.pose().health.lost, "{:?}", est.pose().health);
}
