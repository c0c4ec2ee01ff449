//! The estimator facade: configuration, bad input, GNSS, corners, spreads.

mod common;

use common::{ScanCfg, World, cov3, odom, p, rng};
use mfnav_estimation::{
    Estimator, EstimatorError, EstimatorParams, GnssFix, GnssOutcome, Mode, NoMeasurement,
    OdomOutcome, PoseFilterParams, ScanRejection, WaypointFilter, WaypointParams, WaypointStatus,
};
use mfnav_geom::{Gaussian2, Point2, Pose2, Scan, normalize_angle};
use mfnav_world::{Constraint, Waypoint, WaypointList};
use rand::RngExt;

fn list(wps: Vec<Waypoint>) -> WaypointList {
    WaypointList {
        frame: "map".into(),
        switch_radius: 0.25,
        waypoints: wps,
    }
}

fn dr(params: EstimatorParams, wps: Vec<Waypoint>, start: Pose2, sxy: f64) -> Estimator {
    Estimator::new(params, None, list(wps), start, cov3(sxy, 0.01), 1).unwrap()
}

#[test]
fn config_defaults_and_unknown_keys() {
    let p: EstimatorParams = toml::from_str("").unwrap();
    assert_eq!(p, EstimatorParams::default());
    assert_eq!(p.mode, Mode::DeadReckoning);
    assert!(p.feedback);
    let p: EstimatorParams = toml::from_str(
        "mode = \"lidar-map\"\nfeedback = false\n[pose]\nparticles = 300\n[lidar]\ncombine = \"amcl-cubes\"\n",
    )
    .unwrap();
    assert_eq!(p.mode, Mode::LidarMap);
    assert!(!p.feedback);
    assert_eq!(p.pose.particles, 300);
    assert_eq!(
        p.pose.max_particles,
        PoseFilterParams::default().max_particles
    );
    let e = toml::from_str::<EstimatorParams>("[waypoint]\nparticle = 3\n").unwrap_err();
    assert!(e.to_string().contains("particle"), "{e}");
    let e = toml::from_str::<EstimatorParams>("modee = \"lidar-map\"\n").unwrap_err();
    assert!(e.to_string().contains("modee"), "{e}");
    let e = toml::from_str::<EstimatorParams>("mode = \"slam\"\n").unwrap_err();
    assert!(e.to_string().contains("slam"), "{e}");
    // The whole default config round-trips.
    let s = toml::to_string(&EstimatorParams::default()).unwrap();
    assert_eq!(
        toml::from_str::<EstimatorParams>(&s).unwrap(),
        EstimatorParams::default()
    );
}

#[test]
fn invalid_parameters_are_named() {
    let mut params = EstimatorParams::default();
    params.lidar.sigma_hit = 0.0;
    let e = Estimator::new(
        params,
        None,
        list(vec![]),
        Pose2::default(),
        cov3(0.1, 0.1),
        1,
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            EstimatorError::InvalidParam {
                name: "lidar.sigma_hit",
                ..
            }
        ),
        "{e}"
    );
    let e = Estimator::new(
        EstimatorParams::default(),
        None,
        list(vec![]),
        Pose2::new(f64::NAN, 0.0, 0.0),
        cov3(0.1, 0.1),
        1,
    )
    .unwrap_err();
    assert_eq!(e, EstimatorError::InvalidInitialPose);
}

#[test]
fn odometry_gating_kidnap_and_time_going_backwards() {
    let mut est = dr(EstimatorParams::default(), vec![], Pose2::default(), 0.01);
    assert_eq!(est.on_odom(&odom(0, Pose2::default())), OdomOutcome::First);
    // 0.1 m in 0.1 s: below update_min_d (0.2 m).
    assert_eq!(
        est.on_odom(&odom(100_000_000, Pose2::new(0.1, 0.0, 0.0))),
        OdomOutcome::Accumulated
    );
    // The believed pose includes the pending motion even before the update.
    assert!((est.pose().mean.x - 0.1).abs() < 0.02);
    assert_eq!(
        est.on_odom(&odom(200_000_000, Pose2::new(0.2, 0.0, 0.0))),
        OdomOutcome::Predicted
    );
    assert_eq!(est.counters().motion_updates, 1);
    // Backwards in time.
    assert_eq!(
        est.on_odom(&odom(150_000_000, Pose2::new(0.3, 0.0, 0.0))),
        OdomOutcome::RejectedTimeBackwards
    );
    assert_eq!(
        est.on_odom(&odom(250_000_000, Pose2::new(f64::NAN, 0.0, 0.0))),
        OdomOutcome::RejectedInvalid
    );
    // 5 m in 0.1 s is not a motion: kidnap, particles spread, not integrated.
    let before = est.pose();
    let o = est.on_odom(&odom(300_000_000, Pose2::new(5.2, 0.0, 0.0)));
    let OdomOutcome::Kidnapped { step, allowed, .. } = o else {
        panic!("{o:?}")
    };
    // Judged over `jump_window_s`: max_speed · window + jump_margin
    // (2 m/s · 0.2 s + 0.4 m with the defaults).
    let d = EstimatorParams::default();
    let expected = d.motion.max_speed * d.motion.jump_window_s + d.motion.jump_margin;
    assert!(step > 4.9 && (allowed - expected).abs() < 1e-9, "{allowed}");
    let after = est.pose();
    assert!(
        (after.mean.x - before.mean.x).abs() < 0.5,
        "jump not integrated"
    );
    // Spread by what the robot can have moved in the window, not by the
    // 2 m kidnap default: a glitch must not throw the filter away.
    let (sx, sy) = (after.cov[0][0].sqrt(), after.cov[1][1].sqrt());
    assert!(
        sx > 0.5 * expected && sy > 0.5 * expected && sx < 1.2 * expected && sy < 1.2 * expected,
        "spread {sx} {sy} for an allowed step of {expected}"
    );
    assert_eq!(est.counters().kidnaps, 1);
    // Odometry continues from the new reading.
    assert_eq!(
        est.on_odom(&odom(400_000_000, Pose2::new(5.3, 0.0, 0.0))),
        OdomOutcome::Accumulated
    );
    assert_eq!(est.counters().odom_rejected, 2);
}

/// Odometry that freezes and then catches up has moved over the whole
/// freeze: its catch-up step is integrated, not taken for a jump. The
/// samples are the MIT CSAIL log's (574 m from its odometry's origin, where
/// the relative pose of two equal samples is not exactly zero): the pose
/// stood still for 1.07 s, then 0.855 m and 50 deg arrived at once; later
/// the position froze for 0.64 s while the heading still updated, then
/// 0.834 m arrived. Both were kidnaps when a freeze was told by the relative
/// pose, judged over the 0.2 s `jump_window_s` (0.8 m allowed).
#[test]
fn frozen_odometry_that_catches_up_is_integrated_not_a_kidnap() {
    let deg = |d: f64| d.to_radians();
    let ms = |t: u64| t * 1_000_000;
    let start = Pose2::new(574.078178, -2.712098, deg(165.24659));
    // The bug this guards against: equal samples, a relative pose not zero.
    assert_ne!(start.between(start), Pose2::default());
    let mut est = dr(EstimatorParams::default(), vec![], Pose2::default(), 0.01);
    assert_eq!(est.on_odom(&odom(0, start)), OdomOutcome::First);
    for k in 1..=5 {
        let o = est.on_odom(&odom(ms(210 * k), start));
        assert_eq!(o, OdomOutcome::Accumulated, "frozen sample {k}");
    }
    let caught_up = Pose2::new(573.246529, -2.515425, deg(-145.05446));
    let o = est.on_odom(&odom(ms(1070), caught_up));
    assert_eq!(o, OdomOutcome::Predicted);
    let moved = start.between(caught_up);
    let mean = est.pose().mean;
    assert!(
        (mean.position().norm() - moved.position().norm()).abs() < 0.15
            && normalize_angle(mean.yaw - moved.yaw).abs() < deg(10.0),
        "the catch-up was not integrated: {mean:?} against {moved:?}"
    );
    assert_eq!(est.counters().kidnaps, 0);
    // Only the position freezes; the heading keeps updating.
    let mut est = dr(EstimatorParams::default(), vec![], Pose2::default(), 0.01);
    let frozen_at = Pose2::new(563.9072, -11.2661, deg(-131.77));
    assert_eq!(est.on_odom(&odom(0, frozen_at)), OdomOutcome::First);
    // The log's stamps (from 1134864748.108 s): the last heading update
    // 0.21 s before the catch-up.
    for (t, yaw) in [(219, -132.45), (430, -134.54)] {
        let t = ms(t);
        let o = est.on_odom(&odom(
            t,
            Pose2 {
                yaw: deg(yaw),
                ..frozen_at
            },
        ));
        assert!(!matches!(o, OdomOutcome::Kidnapped { .. }), "{o:?}");
    }
    let here = Pose2::new(563.3184, -11.8574, deg(-135.76));
    let o = est.on_odom(&odom(ms(640), here));
    assert_eq!(o, OdomOutcome::Predicted);
    assert_eq!(est.counters().kidnaps, 0);
    // A freeze widens what counts as motion only by what the robot can
    // drive in it: 5 m after 1 s of standing still is still a jump.
    assert_eq!(est.on_odom(&odom(ms(1640), here)), OdomOutcome::Accumulated);
    let o = est.on_odom(&odom(
        ms(1660),
        Pose2 {
            x: here.x + 5.0,
            ..here
        },
    ));
    assert!(matches!(o, OdomOutcome::Kidnapped { .. }), "{o:?}");
}

#[test]
fn scans_going_back_in_time_or_malformed_are_rejected() {
    let mut est = dr(EstimatorParams::default(), vec![], Pose2::default(), 0.01);
    let s = Scan {
        stamp_ns: 10,
        ranges: vec![1.0; 10],
        angle_increment: 0.1,
        range_max: 10.0,
        ..Scan::default()
    };
    assert!(est.on_scan(&s).rejected.is_none());
    let old = Scan {
        stamp_ns: 5,
        ..s.clone()
    };
    assert_eq!(
        est.on_scan(&old).rejected,
        Some(ScanRejection::TimeWentBackwards)
    );
    let bad = Scan {
        stamp_ns: 20,
        angle_increment: f32::NAN,
        ..s.clone()
    };
    assert_eq!(est.on_scan(&bad).rejected, Some(ScanRejection::Malformed));
    assert_eq!(est.counters().scans_rejected, 2);
}

#[test]
fn gnss_fix_pulls_the_pose_and_outliers_are_gated() {
    let mut params = EstimatorParams::default();
    assert_eq!(
        dr(params.clone(), vec![], Pose2::default(), 1.0).on_gnss(&GnssFix {
            stamp_ns: 0,
            position: p(0.0, 0.0),
            cov: [[1.0, 0.0], [0.0, 1.0]],
        }),
        GnssOutcome::Disabled
    );
    params.gnss.enabled = true;
    let mut est = dr(params, vec![], Pose2::default(), 1.0);
    let fix = GnssFix {
        stamp_ns: 10,
        position: p(0.8, -0.5),
        cov: [[0.01, 0.0], [0.0, 0.01]],
    };
    assert!(matches!(est.on_gnss(&fix), GnssOutcome::Applied { .. }));
    let m = est.pose().mean;
    // Product of N(0, 1) and N(fix, 0.01): within ~1 % of the fix.
    assert!(m.position().distance(fix.position) < 0.05, "{m:?}");
    assert!(est.pose().cov[0][0] < 0.05);
    let far = GnssFix {
        stamp_ns: 20,
        position: p(50.0, 0.0),
        ..fix
    };
    assert!(matches!(
        est.on_gnss(&far),
        GnssOutcome::RejectedOutlier { .. }
    ));
    let old = GnssFix { stamp_ns: 5, ..fix };
    assert_eq!(est.on_gnss(&old), GnssOutcome::RejectedTimeBackwards);
    let bad = GnssFix {
        stamp_ns: 30,
        cov: [[0.0, 0.0], [0.0, 0.0]],
        ..fix
    };
    assert_eq!(est.on_gnss(&bad), GnssOutcome::RejectedInvalid);
    assert_eq!(est.counters().gnss_rejected, 3);
}

#[test]
fn corner_feedback_corrects_both_directions() {
    // Corridor along x ending at x = 20; corner waypoint 1 m from the end
    // wall and 1 m from the side wall y = 0. The belief is off by
    // (+0.5, +0.7).
    let world = World::default()
        .wall(p(-10.0, 0.0), p(20.0, 0.0))
        .wall(p(-10.0, 3.0), p(20.0, 3.0))
        .wall(p(20.0, 0.0), p(20.0, 3.0));
    let wp = Waypoint {
        position: p(19.0, 1.0),
        constraint: Constraint::Corner { d_x: 1.0, d_y: 1.0 },
        wall_yaw: None,
        corner_yaws: None,
    };
    let start = Pose2::new(14.5, 1.0, 0.0);
    let believed = Pose2::new(15.0, 1.7, 0.0);
    let mut est = Estimator::new(
        EstimatorParams::default(),
        None,
        list(vec![wp]),
        believed,
        cov3(0.7, 0.01),
        3,
    )
    .unwrap();
    let cfg = ScanCfg::default();
    let mut r = rng(4);
    let mut walls = 0;
    for k in 0..=40 {
        let t = k as u64 * 25_000_000;
        let x = 14.5 + k as f64 * 0.025;
        est.on_odom(&odom(t, Pose2::new(x - start.x, 0.0, 0.0)));
        let rep = est.on_scan(&world.scan(Pose2::new(x, 1.0, 0.0), &cfg, &mut r, t));
        if let Ok(m) = rep.measurement {
            walls = m.walls;
        }
        if let Some(f) = rep.feedback {
            assert!(f.free_direction.is_none());
        }
    }
    assert_eq!(walls, 2);
    let e = est.pose().mean.position() - p(15.5, 1.0);
    assert!(
        e.x.abs() < 0.1 && e.y.abs() < 0.1,
        "error after corner feedback {e:?}"
    );
    assert!(est.counters().feedback_applied > 0);
}

#[test]
fn waypoint_spread_follows_the_pose_spread() {
    // No wall anywhere: no measurement, the waypoint particles just follow
    // the growing dead-reckoning spread.
    let wp = Waypoint {
        position: p(30.0, 1.0),
        constraint: Constraint::Wall { d: 1.0 },
        wall_yaw: None,
        corner_yaws: None,
    };
    let mut est = dr(EstimatorParams::default(), vec![wp], Pose2::default(), 0.05);
    let spread = |est: &Estimator| {
        let ps = est.waypoint_particles();
        let n = ps.len() as f64;
        let m = ps
            .iter()
            .fold(Point2::default(), |a, q| a + q.position)
            .scale(1.0 / n);
        (ps.iter()
            .map(|q| (q.position - m).norm().powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    };
    let empty = |t| Scan {
        stamp_ns: t,
        ranges: vec![f32::NAN; 100],
        angle_increment: 0.01,
        range_max: 30.0,
        ..Scan::default()
    };
    est.on_odom(&odom(0, Pose2::default()));
    est.on_scan(&empty(0));
    let s0 = spread(&est);
    let pose_s0 = (est.pose().cov[0][0] + est.pose().cov[1][1]).sqrt();
    for k in 1..=800 {
        let t = k as u64 * 25_000_000;
        est.on_odom(&odom(t, Pose2::new(k as f64 * 0.025, 0.0, 0.0)));
        let r = est.on_scan(&empty(t));
        assert!(r.measurement.is_err());
    }
    let s1 = spread(&est);
    let pose_s1 = (est.pose().cov[0][0] + est.pose().cov[1][1]).sqrt();
    assert!(s1 > 3.0 * s0, "waypoint spread {s0} -> {s1}");
    assert!(
        (s1 / pose_s1 - 1.0).abs() < 0.15,
        "waypoint {s1} vs pose {pose_s1}"
    );
    assert!(
        (s0 / pose_s0 - 1.0).abs() < 0.25,
        "waypoint {s0} vs pose {pose_s0}"
    );
    let c = est.counters();
    assert!(
        c.no_measurement(NoMeasurement::NoScanPoints) + c.no_measurement(NoMeasurement::TooFar)
            == 801
    );
    // The waypoint estimate stayed at the nominal position.
    assert!(est.waypoints()[0].corrected.mean.distance(p(30.0, 1.0)) < 1e-9);
    assert_eq!(est.waypoints()[0].status, WaypointStatus::Active);
}

#[test]
fn waypoint_particle_mean_matches_the_closed_form_product() {
    use mfnav_estimation::{LineFit, WallConstraint, WallMeasurement};
    let params = WaypointParams {
        particles: 20000,
        ..WaypointParams::default()
    };
    let mut f = WaypointFilter::new(params, 5);
    let nominal = p(10.0, 1.0);
    let pose_cov = [[0.09, 0.02], [0.02, 0.16]];
    f.activate(nominal, pose_cov);
    f.predict(pose_cov);
    // A wall measurement (normal +y) with sigma 0.2 at D = (10, 1.4).
    let line = LineFit {
        point: p(10.0, 0.4),
        direction: p(1.0, 0.0),
        normal: p(0.0, 1.0),
        points: 100,
        inliers: 100,
        rms: 0.0,
        length: 2.0,
    };
    let m = WallMeasurement {
        measured: p(10.0, 1.4),
        foot: p(10.0, 0.4),
        constraints: vec![WallConstraint { line, d: 1.0 }],
        information: [[0.0, 0.0], [0.0, 1.0 / 0.04]],
    };
    let est = f.update(&m, pose_cov);
    let closed = f.last_product().unwrap();
    assert!(
        est.mean.distance(closed.mean) < 0.01,
        "{est:?} vs {closed:?}"
    );
    // Closed form along y: (0.16 * 1.4 + 0.04 * 1.0) / 0.2 = 1.32; x moves
    // through the correlation: 10 + 0.02 / 0.16 * 0.32 = 10.04 (to within
    // the min_sigma floor added to the prior).
    assert!(
        (closed.mean.y - 1.32).abs() < 1e-3 && (closed.mean.x - 10.04).abs() < 1e-3,
        "{closed:?}"
    );
}

#[test]
fn gaussian_product_is_never_wider_than_either_factor() {
    let mut r = rng(77);
    for _ in 0..2000 {
        let mut g = || {
            let a: f64 = r.random_range(0.01..3.0);
            let b: f64 = r.random_range(0.01..3.0);
            let th: f64 = r.random_range(0.0..std::f64::consts::PI);
            let (s, c) = th.sin_cos();
            let cov = [
                [a * c * c + b * s * s, (a - b) * s * c],
                [(a - b) * s * c, a * s * s + b * c * c],
            ];
            Gaussian2::new(p(r.random_range(-5.0..5.0), r.random_range(-5.0..5.0)), cov).unwrap()
        };
        let (x, y) = (g(), g());
        let z = x.product(&y).unwrap();
        for f in [x, y] {
            let d = f.cov_matrix() - z.cov_matrix();
            let ev = d.symmetric_eigenvalues();
            assert!(ev.iter().all(|&e| e >= -1e-9), "{ev:?}");
        }
        // Closed form: Sigma = (Sa^-1 + Sb^-1)^-1, mu = Sigma (Sa^-1 a + Sb^-1 b).
        let (ia, ib) = (x.information(), y.information());
        let cov = (ia + ib).try_inverse().unwrap();
        let mu = cov
            * (ia * nalgebra::Vector2::new(x.mean.x, x.mean.y)
                + ib * nalgebra::Vector2::new(y.mean.x, y.mean.y));
        assert!((mu[0] - z.mean.x).abs() < 1e-9 && (mu[1] - z.mean.y).abs() < 1e-9);
    }
}

#[test]
fn reinitialize_and_global_initialisation() {
    let mut est = dr(EstimatorParams::default(), vec![], Pose2::default(), 0.01);
    est.reinitialize(Pose2::new(3.0, 4.0, 1.0), cov3(0.01, 0.01))
        .unwrap();
    assert!(est.pose().mean.position().distance(p(3.0, 4.0)) < 0.01);
    assert_eq!(est.initialize_global(), Err(EstimatorError::NoFreeSpace));
    let world = World::default().boxed(0.0, 0.0, 10.0, 5.0);
    let map = world.grid(0.1, p(-0.5, -0.5), p(10.5, 5.5));
    let mut est = Estimator::new(
        EstimatorParams::default(),
        Some(map.clone()),
        list(vec![]),
        Pose2::default(),
        cov3(0.1, 0.1),
        1,
    )
    .unwrap();
    est.initialize_global().unwrap();
    let c = est.pose().cov;
    assert!(c[0][0] > 5.0 && c[1][1] > 1.0, "{c:?}");
    assert!(
        est.pose_particles()
            .iter()
            .all(|q| map.is_free(q.pose.position()))
    );
}

#[test]
fn random_injection_after_a_kidnap_in_lidar_mode() {
    let world = World::default()
        .boxed(0.0, 0.0, 20.0, 12.0)
        .boxed(6.0, 4.0, 8.0, 6.0)
        .boxed(13.0, 7.0, 14.0, 9.0);
    let map = world.grid(0.05, p(-0.5, -0.5), p(20.5, 12.5));
    let mut params = EstimatorParams {
        mode: Mode::LidarMap,
        ..EstimatorParams::default()
    };
    params.pose.particles = 500;
    params.pose.alpha_slow = 0.001;
    params.pose.alpha_fast = 0.1;
    let start = Pose2::new(3.0, 2.0, 0.0);
    let mut est =
        Estimator::new(params, Some(map), list(vec![]), start, cov3(0.05, 0.02), 2).unwrap();
    let cfg = ScanCfg::default();
    let mut r = rng(5);
    let mut injected = 0;
    for k in 0..400 {
        let t = k as u64 * 25_000_000;
        let x = 3.0 + k as f64 * 0.025;
        // At k = 100 the robot is carried 6 m up (odometry does not see it).
        let truth = if k < 100 {
            Pose2::new(x, 2.0, 0.0)
        } else {
            Pose2::new(x, 8.5, 0.0)
        };
        est.on_odom(&odom(t, Pose2::new(x - 3.0, 0.0, 0.0)));
        let rep = est.on_scan(&world.scan(truth, &cfg, &mut r, t));
        injected += rep.injected;
        assert!(est.pose().mean.is_finite());
    }
    assert!(
        injected > 0,
        "no random particles injected after the kidnap"
    );
    assert_eq!(est.counters().injected as usize, injected);
}

#[test]
fn resume_and_skip_advance_the_course() {
    let wps: Vec<Waypoint> = (0..3)
        .map(|k| Waypoint {
            position: p(5.0 * k as f64, 1.0),
            constraint: Constraint::Wall { d: 1.0 },
            wall_yaw: None,
            corner_yaws: None,
        })
        .collect();
    let mut est = dr(EstimatorParams::default(), wps, Pose2::default(), 0.1);
    assert_eq!(est.active_index(), 0);
    assert_eq!(est.resume_at(2), 2);
    let st: Vec<_> = est.waypoints().iter().map(|w| w.status).collect();
    assert_eq!(
        st,
        vec![
            WaypointStatus::Reached,
            WaypointStatus::Reached,
            WaypointStatus::Active
        ]
    );
    assert_eq!(est.skip_active(), 3);
    assert!(est.is_finished());
    assert_eq!(est.waypoints()[2].status, WaypointStatus::Skipped);
    assert_eq!(est.resume_at(10), 3);
}

#[test]
fn a_pose_too_uncertain_to_tell_the_walls_apart_is_not_fed_back() {
    // A corridor wall waypoint 1 m from the wall y = 0, the robot beside it
    // and the belief exact: only the spread differs.
    let world = World::default()
        .wall(p(-10.0, 0.0), p(30.0, 0.0))
        .wall(p(-10.0, 3.0), p(30.0, 3.0));
    let wp = Waypoint {
        position: p(10.0, 1.0),
        constraint: Constraint::Wall { d: 1.0 },
        wall_yaw: None,
        corner_yaws: None,
    };
    let run = |sxy: f64| {
        let params = EstimatorParams::default();
        let mut est = dr(params, vec![wp], Pose2::new(9.0, 1.0, 0.0), sxy);
        let mut r = rng(2);
        for k in 0..4u64 {
            let t = k * 25_000_000;
            est.on_odom(&odom(t, Pose2::new(0.0, 0.0, 0.0)));
            est.on_scan(&world.scan(Pose2::new(9.0, 1.0, 0.0), &ScanCfg::default(), &mut r, t));
        }
        est.counters()
    };
    let sure = run(1.0);
    assert!(sure.feedback_applied > 0, "{sure:?}");
    assert_eq!(sure.feedback_too_uncertain, 0);
    // Beyond `max_pose_sigma` (5 m) the wall in the scan may be any wall of
    // the building: measured for the waypoint filter, never fed back.
    let lost = run(6.0);
    assert!(lost.measurements > 0, "{lost:?}");
    assert_eq!(lost.feedback_applied, 0, "{lost:?}");
    assert!(lost.feedback_too_uncertain > 0);
}
