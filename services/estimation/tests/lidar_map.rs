//! `lidar-map` mode: likelihood-field localisation on a synthetic map with
//! simulated Hokuyo scans and biased, noisy odometry.

mod common;

use common::{ScanCfg, World, cov3, odom, p, rng};
use mfnav_estimation::{Estimator, EstimatorError, EstimatorParams, Mode, PoseFilterParams};
use mfnav_geom::{Pose2, normalize_angle};
use mfnav_world::{Constraint, Waypoint, WaypointList};
use rand_distr::{Distribution, Normal};

fn room() -> World {
    let mut w = World::default()
        .boxed(0.0, 0.0, 36.0, 26.0)
        .boxed(10.0, 8.0, 26.0, 18.0);
    for &(x, y) in &[
        (3.0, 1.5),
        (14.0, 1.0),
        (22.0, 6.5),
        (34.0, 12.0),
        (28.0, 24.0),
        (17.0, 20.5),
        (2.0, 14.0),
    ] {
        w = w.boxed(x - 0.2, y - 0.2, x + 0.2, y + 0.2);
    }
    w
}

fn no_waypoints() -> WaypointList {
    WaypointList {
        frame: "map".into(),
        switch_radius: 0.25,
        waypoints: vec![],
    }
}

/// Straight legs and turns in place: (5,4) -> (31,4) -> (31,22) -> (23,22),
/// 52 m of driving. Returns the true pose per 25 ms tick.
fn path() -> Vec<Pose2> {
    let legs = [
        (p(5.0, 4.0), p(31.0, 4.0)),
        (p(31.0, 4.0), p(31.0, 22.0)),
        (p(31.0, 22.0), p(23.0, 22.0)),
    ];
    let (v, w, dt): (f64, f64, f64) = (1.0, 0.8, 0.025);
    let mut out = vec![];
    let mut yaw = 0.0f64;
    for (a, b) in legs {
        let heading = (b.y - a.y).atan2(b.x - a.x);
        while normalize_angle(heading - yaw).abs() > 1e-9 {
            let e = normalize_angle(heading - yaw);
            yaw = normalize_angle(yaw + e.signum() * (w * dt).min(e.abs()));
            out.push(Pose2::new(a.x, a.y, yaw));
        }
        let len = a.distance(b);
        let n = (len / (v * dt)).round() as usize;
        for k in 1..=n {
            let q = a + (b - a).scale(k as f64 / n as f64);
            out.push(Pose2::new(q.x, q.y, heading));
        }
    }
    out
}

#[test]
fn lidar_map_keeps_the_pose_error_under_ten_centimetres_over_fifty_metres() {
    let world = room();
    let map = world.grid(0.05, p(-1.0, -1.0), p(37.0, 27.0));
    let params = EstimatorParams {
        mode: Mode::LidarMap,
        pose: PoseFilterParams {
            particles: 1000,
            ..PoseFilterParams::default()
        },
        ..EstimatorParams::default()
    };
    let truth = path();
    let start = truth[0];
    let mut est = Estimator::new(
        params,
        Some(map),
        no_waypoints(),
        start,
        cov3(0.05, 0.02),
        5,
    )
    .unwrap();
    let cfg = ScanCfg {
        noise: 0.03,
        ..ScanCfg::default()
    };
    let mut srng = rng(21);
    let mut orng = rng(22);
    let noise = Normal::new(0.0, 1.0).unwrap();
    // Odometry: +3 % scale error, 0.01 rad/m heading drift, white noise.
    let mut odo = Pose2::default();
    let mut driven = 0.0;
    let mut max_err: f64 = 0.0;
    for (k, w) in truth.windows(2).enumerate() {
        let t = (k as u64 + 1) * 25_000_000;
        if k == 0 {
            est.on_odom(&odom(0, odo));
        }
        let d = w[0].between(w[1]);
        let dist = d.x.hypot(d.y);
        driven += dist;
        let noisy = Pose2::new(
            d.x * 1.03 + 0.002 * noise.sample(&mut orng) * dist.sqrt(),
            d.y,
            d.yaw * 1.01 + 0.01 * dist + 0.001 * noise.sample(&mut orng) * dist.sqrt(),
        );
        odo = odo.compose(noisy);
        est.on_odom(&odom(t, odo));
        let scan = world.scan(w[1], &cfg, &mut srng, t);
        let r = est.on_scan(&scan);
        assert!(r.rejected.is_none() && !r.recovered);
        let e = est.pose().mean.position().distance(w[1].position());
        max_err = max_err.max(e);
        assert!(
            e < 0.1,
            "pose error {e:.3} m after {driven:.1} m (tick {k})"
        );
    }
    assert!(driven > 50.0, "driven {driven}");
    let c = est.counters();
    assert!(c.lidar_updates > 200, "{c:?}");
    eprintln!("lidar-map: max position error {max_err:.3} m over {driven:.1} m, {c:?}");
}

#[test]
fn lidar_map_without_a_map_is_an_error() {
    let params = EstimatorParams {
        mode: Mode::LidarMap,
        ..EstimatorParams::default()
    };
    let e = Estimator::new(
        params,
        None,
        no_waypoints(),
        Pose2::default(),
        cov3(0.1, 0.1),
        1,
    )
    .unwrap_err();
    assert_eq!(e, EstimatorError::MapRequired);
}

#[test]
fn lidar_and_waypoint_feedback_together_stay_accurate() {
    // A wall waypoint 1 m from the outer wall y = 0 on the first leg.
    let world = room();
    let map = world.grid(0.05, p(-1.0, -1.0), p(37.0, 27.0));
    let params = EstimatorParams {
        mode: Mode::LidarMap,
        pose: PoseFilterParams {
            particles: 800,
            ..PoseFilterParams::default()
        },
        ..EstimatorParams::default()
    };
    let wps = WaypointList {
        frame: "map".into(),
        switch_radius: 0.25,
        waypoints: vec![Waypoint {
            position: p(18.0, 1.0),
            constraint: Constraint::Wall { d: 1.0 },
        }],
    };
    let truth: Vec<Pose2> = (0..=800)
        .map(|k| Pose2::new(5.0 + k as f64 * 0.025, 1.0 + 0.0 * k as f64, 0.0))
        .collect();
    let mut est = Estimator::new(params, Some(map), wps, truth[0], cov3(0.05, 0.02), 8).unwrap();
    let cfg = ScanCfg::default();
    let mut srng = rng(2);
    let mut feedbacks = 0;
    for (k, w) in truth.iter().enumerate() {
        let t = k as u64 * 25_000_000;
        est.on_odom(&odom(t, Pose2::new(w.x - 5.0, 0.0, 0.0)));
        let r = est.on_scan(&world.scan(*w, &cfg, &mut srng, t));
        feedbacks += r.feedback.is_some() as usize;
        let e = est.pose().mean.position().distance(w.position());
        assert!(e < 0.1, "pose error {e:.3} at tick {k}");
    }
    assert!(feedbacks > 5);
    assert!(est.is_finished());
}

#[test]
fn lidar_map_with_the_simulated_utm30lx_on_the_grid() {
    // Same course, scans from mfnav-sim's grid ray caster with the UTM-30LX
    // profile (mounted 0.45 m ahead of base_link, 30 mm noise).
    use mfnav_sim::{Lidar, LidarProfile};
    let world = room();
    let map = world.grid(0.05, p(-1.0, -1.0), p(37.0, 27.0));
    let lidar = Lidar::new(LidarProfile::utm_30lx());
    let params = EstimatorParams {
        mode: Mode::LidarMap,
        pose: PoseFilterParams {
            particles: 1000,
            ..PoseFilterParams::default()
        },
        ..EstimatorParams::default()
    };
    let truth = path();
    let mut est = Estimator::new(
        params,
        Some(map.clone()),
        no_waypoints(),
        truth[0],
        cov3(0.05, 0.02),
        6,
    )
    .unwrap();
    let mut srng = rng(31);
    let mut odo = Pose2::default();
    let mut max_err: f64 = 0.0;
    est.on_odom(&odom(0, odo));
    for (k, w) in truth.windows(2).enumerate() {
        let t = (k as u64 + 1) * 25_000_000;
        let d = w[0].between(w[1]);
        // +2 % scale error and a slow heading drift.
        odo = odo.compose(Pose2::new(d.x * 1.02, d.y, d.yaw + 0.005 * d.x.abs()));
        est.on_odom(&odom(t, odo));
        let mut scan = lidar.scan(&map, w[1].compose(lidar.profile().mount), &mut srng, &[]);
        scan.stamp_ns = t;
        est.on_scan(&scan);
        let e = est.pose().mean.position().distance(w[1].position());
        max_err = max_err.max(e);
        assert!(e < 0.1, "pose error {e:.3} m at tick {k}");
    }
    eprintln!("lidar-map with mfnav-sim Lidar: max position error {max_err:.3} m");
}

#[test]
fn own_distance_transform_agrees_with_the_world_crate() {
    let map = room().grid(0.05, p(-1.0, -1.0), p(37.0, 27.0));
    let ours = mfnav_estimation::field::distance_transform(&map, 2.0);
    let theirs = map.distance_field();
    assert_eq!(ours.len(), theirs.len());
    for (a, b) in ours.iter().zip(&theirs) {
        assert!((a - b.min(2.0)).abs() < 1e-4, "{a} vs {b}");
    }
}
