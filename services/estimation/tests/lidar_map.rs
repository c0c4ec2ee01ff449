//! `lidar-map` mode: likelihood-field localisation on a synthetic map with
//! simulated Hokuyo scans and biased, noisy odometry.

mod common;

use common::{ScanCfg, World, cov3, odom, p, rng};
use mfnav_estimation::{
    Estimator, EstimatorError, EstimatorParams, Mode, MotionParams, PoseFilterParams,
};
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
    // The default filter (5000 particles): with 800, the share of
    // particles that doubt the odometry (`motion.lying_share`) is 40 and the
    // error reaches 0.106 m once.
    let params = EstimatorParams {
        mode: Mode::LidarMap,
        ..EstimatorParams::default()
    };
    let wps = WaypointList {
        frame: "map".into(),
        switch_radius: 0.25,
        waypoints: vec![Waypoint {
            position: p(18.0, 1.0),
            constraint: Constraint::Wall { d: 1.0 },
            wall_yaw: None,
            corner_yaws: None,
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

/// Drives `truth` (one pose per 25 ms tick) with odometry whose distances are
/// `scale` times the true ones, scans every `scan_every` ticks, and returns
/// per scan: (tick, true pose, estimate).
fn drive(
    est: &mut Estimator,
    world: &World,
    cfg: &ScanCfg,
    truth: &[Pose2],
    scale: f64,
    scan_every: usize,
    mut teleport: impl FnMut(usize, Pose2) -> Pose2,
) -> Vec<(usize, Pose2, mfnav_estimation::PoseEstimate)> {
    let mut srng = rng(31);
    let mut odo = Pose2::default();
    est.on_odom(&odom(0, odo));
    let mut out = vec![];
    for (k, w) in truth.windows(2).enumerate() {
        let t = (k as u64 + 1) * 25_000_000;
        let d = w[0].between(w[1]);
        odo = odo.compose(Pose2::new(d.x * scale, d.y * scale, d.yaw));
        est.on_odom(&odom(t, odo));
        if k % scan_every == 0 {
            // The world may move the robot behind the odometry's back.
            let at = teleport(k, w[1]);
            let scan = world.scan(at, cfg, &mut srng, t);
            assert!(est.on_scan(&scan).rejected.is_none());
            out.push((k, at, est.pose()));
        }
    }
    out
}

/// A straight path along x at 1 m/s, one pose per 25 ms tick.
fn straight(from: f64, to: f64, y: f64) -> Vec<Pose2> {
    let n = ((to - from) / 0.025).round() as usize;
    (0..=n)
        .map(|k| Pose2::new(from + (to - from) * k as f64 / n as f64, y, 0.0))
        .collect()
}

/// 80 m x 2.4 m, features (door frames, pillars) only in the first and
/// last 8 m; with an 8 m LIDAR the 56 m in between constrain the lateral
/// position and the heading, never the position along the corridor. The
/// odometry reports 5 % less than the robot drives. Returns (the worst
/// along-corridor error in the featureless stretch in units of the
/// reported spread, the worst position error in the last 4 m).
fn corridor_with_short_odometry(motion: MotionParams) -> (f64, f64) {
    let mut world = World::default().boxed(0.0, 0.0, 80.0, 2.4);
    for &(x, low) in &[
        (3.0, true),
        (5.5, false),
        (7.0, true),
        (73.0, true),
        (75.5, false),
        (77.0, true),
    ] {
        let (y0, y1) = if low { (0.0, 0.4) } else { (2.0, 2.4) };
        world = world.boxed(x, y0, x + 0.3, y1);
    }
    let map = world.grid(0.05, p(-1.0, -1.0), p(81.0, 3.4));
    let params = EstimatorParams {
        mode: Mode::LidarMap,
        motion,
        ..EstimatorParams::default()
    };
    let truth = straight(1.5, 78.5, 1.2);
    let mut est = Estimator::new(
        params,
        Some(map),
        no_waypoints(),
        truth[0],
        cov3(0.05, 0.02),
        7,
    )
    .unwrap();
    let cfg = ScanCfg {
        beams: 361,
        range_max: 8.0,
        ..ScanCfg::default()
    };
    let run = drive(&mut est, &world, &cfg, &truth, 0.95, 4, |_, at| at);
    let mut worst_sigmas: f64 = 0.0;
    let mut worst_err: f64 = 0.0;
    for (_, at, e) in &run {
        let along = e.mean.x - at.x;
        // In the featureless stretch the error along the corridor grows
        // (5 % of the distance): the spread must grow with it, or the set
        // has collapsed onto a wrong place.
        if at.x > 16.0 && at.x < 64.0 {
            worst_sigmas = worst_sigmas.max(along.abs() / e.cov[0][0].sqrt().max(1e-3));
        }
        assert!(
            (e.mean.y - at.y).abs() < 0.15,
            "lateral {:?} at {at:?}",
            e.mean
        );
        if at.x > 76.0 {
            worst_err = worst_err.max(e.mean.position().distance(at.position()));
        }
    }
    (worst_sigmas, worst_err)
}

#[test]
fn a_long_corridor_with_five_per_cent_odometry_scale_error_does_not_collapse() {
    let defaults = MotionParams::default();
    // The defaults, and the odometry-scale state alone: with a translation
    // noise a tenth of the default's (alpha3 0.02, what a filter tuned on a
    // log with good odometry ends up with) the estimated scale must still
    // keep the truth inside the set. (Without the scale state that variant
    // collapses: 6.7 sigma.)
    for (name, motion) in [
        ("defaults", defaults.clone()),
        (
            "alpha3 0.02",
            MotionParams {
                alpha3: 0.02,
                ..defaults
            },
        ),
    ] {
        let (worst_sigmas, worst_err) = corridor_with_short_odometry(motion);
        assert!(
            worst_sigmas < 3.0,
            "{name}: the truth left the particle set along the corridor: {worst_sigmas:.1} sigma"
        );
        assert!(
            worst_err < 0.2,
            "{name}: not relocalised at the corridor's end: {worst_err:.2} m"
        );
    }
}

#[test]
fn a_kidnapped_robot_is_flagged_lost_and_found_again() {
    // Measured: LOST 0.8-1.3 s after the kidnap and found 1.8-5.5 s after
    // it on seeds 1-8; with uniform injection alone 4 of 8 seeds took more
    // than 30 s or never found it, with no LOST injection none found it.
    for seed in 1..=5 {
        kidnap_and_recover(seed);
    }
}

fn kidnap_and_recover(seed: u64) {
    // `room()` is point-symmetric about its centre but for the pillars, and
    // no scan tells a pose from its mirror image; a world of long bare walls
    // also matches most beams at many wrong poses. Here the inner block is
    // off-centre (four halls of four widths: 12, 8, 10, 9 m) and furniture
    // (0.3-0.9 m boxes) stands along the walls, as in a building.
    let mut world = World::default()
        .boxed(0.0, 0.0, 36.0, 26.0)
        .boxed(12.0, 8.0, 26.0, 17.0);
    let mut lcg: u64 = 0x2545_f491_4f6c_dd1d;
    let mut uniform = move || {
        lcg = lcg
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (lcg >> 11) as f64 / (1u64 << 53) as f64
    };
    // (x range, y range) of strips along the walls, clear of the path.
    let strips = [
        ((1.0, 35.0), (0.2, 1.2)),    // south wall
        ((1.0, 11.0), (6.8, 7.6)),    // north side of the south hall
        ((13.0, 25.0), (7.0, 7.6)),   // inner block, south face
        ((26.4, 29.0), (9.0, 16.0)),  // inner block, east face
        ((35.0, 35.6), (2.0, 24.0)),  // east wall
        ((1.0, 35.0), (25.0, 25.6)),  // north wall
        ((13.0, 25.0), (17.4, 20.0)), // inner block, north face
        ((0.4, 1.2), (2.0, 24.0)),    // west wall
    ];
    for ((x0, x1), (y0, y1)) in strips {
        for _ in 0..6 {
            let (x, y) = (x0 + (x1 - x0) * uniform(), y0 + (y1 - y0) * uniform());
            let h = 0.15 + 0.3 * uniform();
            world = world.boxed(x - h, y - h, x + h, y + h);
        }
    }
    let map = world.grid(0.05, p(-1.0, -1.0), p(37.0, 27.0));
    let params = EstimatorParams {
        mode: Mode::LidarMap,
        ..EstimatorParams::default()
    };
    // The loop of `path()` up to the end of its second leg (44 m). Five
    // metres in, the robot is carried to the east corridor and turned north
    // (nothing in the odometry says so); it then drives the rest of the loop
    // from there: 21 m north, a left turn, 18 m west.
    let motion: Vec<Pose2> = path().into_iter().take_while(|q| q.yaw < 3.0).collect();
    let kidnap_tick = 200;
    let carried_to = Pose2::new(33.0, 2.0, std::f64::consts::FRAC_PI_2);
    let mut est = Estimator::new(
        params,
        Some(map),
        no_waypoints(),
        motion[0],
        cov3(0.05, 0.02),
        seed,
    )
    .unwrap();
    let cfg = ScanCfg {
        beams: 361,
        ..ScanCfg::default()
    };
    let at_kidnap = motion[kidnap_tick + 1];
    let run = drive(&mut est, &world, &cfg, &motion, 1.0, 4, |k, at| {
        if k >= kidnap_tick {
            carried_to.compose(at_kidnap.between(at))
        } else {
            at
        }
    });
    let before = run.iter().filter(|(k, ..)| *k < kidnap_tick);
    assert!(
        before.clone().all(|(_, _, e)| !e.health.lost),
        "lost before the kidnap"
    );
    let worst_match = before
        .clone()
        .map(|(_, _, e)| e.health.beam_match)
        .fold(1.0, f64::min);
    assert!(
        worst_match > 0.7,
        "beam match {worst_match} while localised"
    );
    let lost_at = run
        .iter()
        .find(|(k, _, e)| *k >= kidnap_tick && e.health.lost)
        .map(|(k, ..)| *k)
        .expect("the kidnap was never flagged LOST");
    let found_at = run
        .iter()
        .find(|(k, at, e)| {
            *k > lost_at && !e.health.lost && e.mean.position().distance(at.position()) < 0.3
        })
        .map(|(k, ..)| *k)
        .expect("never found again");
    eprintln!(
        "seed {seed}: kidnap at tick {kidnap_tick}: LOST {} ticks later, found {:.1} s after the kidnap, {:?}",
        lost_at - kidnap_tick,
        (found_at - kidnap_tick) as f64 * 0.025,
        est.counters()
    );
    assert!(
        lost_at - kidnap_tick <= 80,
        "seed {seed}: flagged {} ticks (25 ms) after the kidnap",
        lost_at - kidnap_tick
    );
    assert!(
        found_at - kidnap_tick <= 400,
        "seed {seed}: found {:.1} s after the kidnap",
        (found_at - kidnap_tick) as f64 * 0.025
    );
    // Once found it stays found, and the flag agrees with the error.
    for (k, at, e) in run.iter().filter(|(k, ..)| *k > found_at + 40) {
        let err = e.mean.position().distance(at.position());
        assert!(
            !e.health.lost && err < 0.3,
            "seed {seed}, tick {k}: error {err:.2} m, {:?}",
            e.health
        );
    }
    let c = est.counters();
    assert!(c.injected > 0 && c.lost_events >= 1, "{c:?}");
}

/// A lidar-map estimator with the defaults but `motion`, on `world`'s map
/// (the extent of `room()`), starting at `start`.
fn room_estimator(world: &World, motion: MotionParams, start: Pose2, seed: u64) -> Estimator {
    let map = world.grid(0.05, p(-1.0, -1.0), p(37.0, 27.0));
    let params = EstimatorParams {
        mode: Mode::LidarMap,
        motion,
        ..EstimatorParams::default()
    };
    Estimator::new(
        params,
        Some(map),
        no_waypoints(),
        start,
        cov3(0.05, 0.02),
        seed,
    )
    .unwrap()
}

/// The robot drives east at 0.5 m/s, backs up 3 m over 6 s while its
/// odometry counts the same distance forward (a drive that reports speed
/// without sign), then drives on. Returns the worst position error from the
/// start of the reversal, the worst from 1.5 s after its end, and the
/// estimator's LOST updates.
fn backing_up_with_odometry_counting_forward(motion: MotionParams) -> (f64, f64, u64) {
    let world = room();
    let start = Pose2::new(5.0, 4.0, 0.0);
    let mut est = room_estimator(&world, motion, start, 5);
    let cfg = ScanCfg {
        beams: 361,
        ..ScanCfg::default()
    };
    let mut srng = rng(17);
    let (dt, v) = (0.025, 0.5);
    let (forward, back, on) = (320, 240, 400); // ticks: 4 m, 3 m back, 5 m
    let settled = forward + back + 60;
    let mut truth = start;
    let mut odo = Pose2::default();
    est.on_odom(&odom(0, odo));
    let (mut worst, mut worst_settled): (f64, f64) = (0.0, 0.0);
    for k in 0..forward + back + on {
        let t = (k as u64 + 1) * 25_000_000;
        let sign = if (forward..forward + back).contains(&k) {
            -1.0
        } else {
            1.0
        };
        truth = truth.compose(Pose2::new(sign * v * dt, 0.0, 0.0));
        odo = odo.compose(Pose2::new(v * dt, 0.0, 0.0));
        est.on_odom(&odom(t, odo));
        if k % 4 == 0 {
            let scan = world.scan(truth, &cfg, &mut srng, t);
            assert!(est.on_scan(&scan).rejected.is_none());
            let err = est.pose().mean.position().distance(truth.position());
            if k >= forward {
                worst = worst.max(err);
            }
            if k >= settled {
                worst_settled = worst_settled.max(err);
            }
        }
    }
    (worst, worst_settled, est.counters().lost_updates)
}

#[test]
fn a_robot_backing_up_while_its_odometry_counts_forward_is_followed_by_the_scan() {
    let (worst, settled, lost) = backing_up_with_odometry_counting_forward(MotionParams::default());
    // Between two LIDAR updates the reported pose carries the odometry's
    // motion since the last one (up to update_min_d = 0.2 m the wrong way):
    // at most 0.4 m, plus the filter's own error.
    assert!(
        worst < 0.6,
        "worst error {worst:.2} m while the odometry lied"
    );
    assert!(
        settled < 0.15,
        "still {settled:.2} m off 1.5 s after the reversal"
    );
    assert_eq!(lost, 0, "LOST while the odometry lied");
    // Without the particles that doubt the odometry's distance the filter
    // follows the odometry: the test can tell the two apart.
    let (worst, settled, _) = backing_up_with_odometry_counting_forward(MotionParams {
        lying_share: 0.0,
        ..MotionParams::default()
    });
    eprintln!("without lying_share: worst {worst:.2} m, after the reversal {settled:.2} m");
    assert!(
        worst > 1.0,
        "followed the scan without lying_share: {worst:.2} m"
    );
}

/// A robot circling at 0.5 m/s and 0.8 rad/s with 10 Hz odometry and 8 Hz
/// scans: a scan is stamped 0 to 75 ms after the last odometry sample, a
/// different gap each time (a constant gap the filter would absorb as a
/// time shift).
/// Returns the mean (position, heading) error at the scans after the first
/// two seconds.
fn circling_with_slow_odometry(motion: MotionParams) -> (f64, f64) {
    let world = room();
    let start = Pose2::new(5.0, 12.0, 0.0);
    let mut est = room_estimator(&world, motion, start, 3);
    let cfg = ScanCfg {
        beams: 361,
        ..ScanCfg::default()
    };
    let mut srng = rng(23);
    let (dt, v, w) = (0.025, 0.5, 0.8);
    let mut truth = start;
    est.on_odom(&odom(0, Pose2::default()));
    let (mut pos, mut yaw, mut n) = (0.0, 0.0, 0);
    for k in 1..=1200u64 {
        let t = k * 25_000_000;
        truth = truth.compose(Pose2::new(v * dt, 0.0, w * dt));
        if k % 4 == 0 {
            est.on_odom(&odom(t, start.between(truth)));
        }
        if k % 5 == 0 {
            let scan = world.scan(truth, &cfg, &mut srng, t);
            assert!(est.on_scan(&scan).rejected.is_none());
            if k > 80 {
                let e = est.pose().mean;
                pos += e.position().distance(truth.position());
                yaw += normalize_angle(e.yaw - truth.yaw).abs();
                n += 1;
            }
        }
    }
    (pos / n as f64, yaw / n as f64)
}

#[test]
fn scans_between_odometry_samples_are_weighed_at_their_own_stamp() {
    let (pos, yaw) = circling_with_slow_odometry(MotionParams::default());
    let (pos0, yaw0) = circling_with_slow_odometry(MotionParams {
        extrapolate_s: 0.0,
        ..MotionParams::default()
    });
    eprintln!(
        "bridged: {pos:.3} m {:.2} deg; at the last sample: {pos0:.3} m {:.2} deg",
        yaw.to_degrees(),
        yaw0.to_degrees()
    );
    // Measured: 0.02 deg bridged, 1.15 deg at the last sample.
    assert!(
        yaw.to_degrees() < 0.3,
        "heading error {:.2} deg",
        yaw.to_degrees()
    );
    assert!(pos < 0.06, "position error {pos:.3} m");
    assert!(
        yaw0 > 3.0 * yaw,
        "bridging made no difference: {yaw0} vs {yaw}"
    );
}
