//! Mutual feedback on a synthetic corridor (dead-reckoning mode, the paper's
//! experiment in miniature).

mod common;

use common::{ScanCfg, World, cov3, odom, p, rng};
use mfnav_estimation::{
    CycleReport, Estimator, EstimatorParams, Mode, NoMeasurement, OdomOutcome, WaypointStatus,
};
use mfnav_geom::{Point2, Pose2};
use mfnav_world::{Constraint, Waypoint, WaypointList};

/// A corridor along the direction `heading`: walls 3 m apart; in corridor
/// coordinates (u along, v across) the walls are v = 0 and v = 3.
struct Corridor {
    heading: f64,
    world: World,
}

impl Corridor {
    fn new(heading: f64) -> Self {
        let c = Self {
            heading,
            world: World::default(),
        };
        let world = World::default()
            .wall(c.at(-10.0, 0.0), c.at(60.0, 0.0))
            .wall(c.at(-10.0, 3.0), c.at(60.0, 3.0));
        Self { world, ..c }
    }
    /// Map point of corridor coordinates (u, v).
    fn at(&self, u: f64, v: f64) -> Point2 {
        let (s, c) = self.heading.sin_cos();
        p(c * u - s * v, s * u + c * v)
    }
    fn pose(&self, u: f64, v: f64) -> Pose2 {
        let q = self.at(u, v);
        Pose2::new(q.x, q.y, self.heading)
    }
    /// Corridor coordinates of a map point.
    fn uv(&self, q: Point2) -> (f64, f64) {
        let (s, c) = self.heading.sin_cos();
        (c * q.x + s * q.y, -s * q.x + c * q.y)
    }
    fn waypoints(&self) -> WaypointList {
        WaypointList {
            frame: "map".into(),
            switch_radius: 0.25,
            waypoints: [10.0, 20.0]
                .iter()
                .map(|&u| Waypoint {
                    position: self.at(u, 1.0),
                    constraint: Constraint::Wall { d: 1.0 },
                    wall_yaw: None,
                    corner_yaws: None,
                })
                .collect(),
        }
    }
}

struct Run {
    est: Estimator,
    reports: Vec<CycleReport>,
    /// (true u, believed lateral error) per scan.
    errors: Vec<(f64, f64)>,
    /// Pose particles (bit patterns) after every scan.
    trace: Vec<Vec<[u64; 4]>>,
}

/// The robot drives the corridor at 1 m/s along v = 1 (through the
/// waypoints, 1 m from the wall); odometry is exact, but the initial belief
/// is 1 m off laterally (towards the corridor middle). Odometry and scans at
/// 40 Hz.
fn run(corridor: &Corridor, feedback: bool, waypoints: bool, length: f64, keep_trace: bool) -> Run {
    let params = EstimatorParams {
        feedback,
        mode: Mode::DeadReckoning,
        // The paper's robot: fibre-optic gyro, near-exact odometry.
        ..EstimatorParams::fog_wheelchair()
    };
    let wps = if waypoints {
        corridor.waypoints()
    } else {
        WaypointList {
            frame: "map".into(),
            switch_radius: 0.25,
            waypoints: vec![],
        }
    };
    let believed0 = corridor.pose(0.0, 2.0);
    let est = Estimator::new(params, None, wps, believed0, cov3(1.0, 0.02), 42).unwrap();
    let cfg = ScanCfg {
        noise: 0.01,
        ..ScanCfg::default()
    };
    let mut scan_rng = rng(9);
    let dt_ns = 25_000_000u64;
    let steps = (length / 0.025) as usize;
    let mut out = Run {
        est,
        reports: vec![],
        errors: vec![],
        trace: vec![],
    };
    for k in 0..=steps {
        let t = k as u64 * dt_ns;
        let u = k as f64 * 0.025;
        let truth = corridor.pose(u, 1.0);
        // Odometry frame = map frame shifted: only relative motion matters.
        let o = out.est.on_odom(&odom(t, Pose2::new(u, 0.0, 0.0)));
        assert!(!matches!(o, OdomOutcome::Kidnapped { .. }), "{o:?}");
        let scan = corridor.world.scan(truth, &cfg, &mut scan_rng, t);
        let r = out.est.on_scan(&scan);
        check_weights(&out.est);
        let pose = out.est.pose().mean;
        let (_, v_believed) = corridor.uv(pose.position());
        out.errors.push((u, v_believed - 1.0));
        if keep_trace {
            out.trace.push(
                out.est
                    .pose_particles()
                    .iter()
                    .map(|q| {
                        [
                            q.pose.x.to_bits(),
                            q.pose.y.to_bits(),
                            q.pose.yaw.to_bits(),
                            q.weight.to_bits(),
                        ]
                    })
                    .collect(),
            );
        }
        out.reports.push(r);
    }
    out
}

fn check_weights(est: &Estimator) {
    let ps = est.pose_particles();
    let s: f64 = ps.iter().map(|q| q.weight).sum();
    assert!((s - 1.0).abs() < 1e-9, "pose weights sum {s}");
    assert!(
        ps.iter()
            .all(|q| q.weight.is_finite() && q.weight >= 0.0 && q.pose.is_finite())
    );
    let ws = est.waypoint_particles();
    if !ws.is_empty() {
        let s: f64 = ws.iter().map(|q| q.weight).sum();
        assert!((s - 1.0).abs() < 1e-9, "waypoint weights sum {s}");
        assert!(
            ws.iter()
                .all(|q| q.weight.is_finite() && q.position.is_finite())
        );
    }
    let e = est.pose();
    assert!(
        e.mean.is_finite() && e.ess.is_finite() && e.cov.iter().flatten().all(|v| v.is_finite())
    );
}

fn final_error(r: &Run) -> f64 {
    r.errors.last().unwrap().1
}

#[test]
fn feedback_on_removes_a_one_metre_lateral_error() {
    let c = Corridor::new(0.0);
    let r = run(&c, true, true, 30.0, false);
    let fb: Vec<_> = r.reports.iter().filter_map(|x| x.feedback).collect();
    assert!(!fb.is_empty());
    // After the first waypoint the lateral error is small and stays small.
    for &(u, e) in &r.errors {
        if u > 10.0 {
            assert!(e.abs() < 0.2, "lateral error {e} at u = {u}");
        }
    }
    assert!(final_error(&r).abs() < 0.2);
    // Both waypoints were reached, in order.
    assert!(r.est.is_finished());
    assert!(
        r.est
            .waypoints()
            .iter()
            .all(|w| w.status == WaypointStatus::Reached)
    );
    let sw: Vec<_> = r.reports.iter().filter_map(|x| x.switched).collect();
    assert_eq!(sw, vec![(0, 1)]);
}

#[test]
fn feedback_off_keeps_the_error_but_still_corrects_the_waypoint() {
    let c = Corridor::new(0.0);
    let r = run(&c, false, true, 30.0, false);
    assert!(r.reports.iter().all(|x| x.feedback.is_none()));
    let e = final_error(&r);
    assert!(
        (0.8..1.2).contains(&e),
        "lateral error {e} should stay near 1 m"
    );
    // The corrected waypoint moved to where the robot would physically go
    // (seen in the believed frame: 1 m further out, with the pose error).
    let m: Vec<_> = r
        .reports
        .iter()
        .filter_map(|x| x.measurement.ok())
        .collect();
    assert!(m.len() > 50);
    let w0 = r.est.waypoints()[0];
    assert!(
        (w0.corrected.mean.y - 2.0).abs() < 0.1,
        "{:?}",
        w0.corrected
    );
    assert!(r.est.is_finished());
    // Counted reasons: far away at first.
    assert!(
        r.reports
            .last()
            .unwrap()
            .counters
            .no_measurement(NoMeasurement::TooFar)
            > 0
    );
}

#[test]
fn feedback_moves_the_pose_only_normal_to_a_single_wall() {
    for heading in [0.0, 30f64.to_radians(), -2.0] {
        let c = Corridor::new(heading);
        let r = run(&c, true, true, 12.0, false);
        let (s, co) = heading.sin_cos();
        let along = p(co, s);
        let mut total_normal = 0.0;
        for f in r.reports.iter().filter_map(|x| x.feedback) {
            // Zero along the wall as fitted in the believed frame (which is
            // rotated from the true wall by the belief's yaw error).
            let t = f
                .free_direction
                .expect("a single wall leaves one direction free");
            assert!(t.dot(along).abs() > 0.998, "fitted wall {t:?} vs {along:?}");
            assert!(
                f.shift.dot(t).abs() < 1e-9,
                "along-wall shift {:?}",
                f.shift
            );
            total_normal += f.shift.dot(along.perp());
        }
        // The belief was 1 m too far from the wall (v = 2 instead of 1): the
        // feedback moved it about 1 m towards the wall.
        assert!(
            (total_normal + 1.0).abs() < 0.3,
            "normal shift {total_normal}"
        );
    }
}

#[test]
fn feedback_off_is_bit_identical_to_no_waypoints() {
    let c = Corridor::new(0.3);
    let off = run(&c, false, true, 14.0, true);
    let none = run(&c, true, false, 14.0, true);
    assert_eq!(off.trace.len(), none.trace.len());
    for (k, (a, b)) in off.trace.iter().zip(&none.trace).enumerate() {
        assert!(a == b, "pose particles differ at scan {k}");
    }
    // And feedback on is not (the test can fail).
    let on = run(&c, true, true, 14.0, true);
    assert!(on.trace != none.trace);
}

#[test]
fn runs_are_deterministic_for_a_seed() {
    let c = Corridor::new(0.0);
    let a = run(&c, true, true, 8.0, true);
    let b = run(&c, true, true, 8.0, true);
    assert!(a.trace == b.trace);
    assert_eq!(a.reports, b.reports);
}

/// The heading error after driving the corridor with a believed heading 6
/// degrees off (exact odometry otherwise), with heading feedback, the
/// waypoints carrying their wall's map direction (rotated by `bias`).
fn heading_error_after_the_corridor(corridor: &Corridor, bias: f64) -> (f64, u64) {
    let (yaw_err, applied, _) = drive_the_corridor(corridor, bias, 6.0);
    (yaw_err, applied)
}

/// The corridor driven with exact odometry from a believed heading
/// `err0_deg` off: the heading error at the end, the heading measurements
/// applied, and the factor the estimator learnt for its heading noise.
fn drive_the_corridor(corridor: &Corridor, bias: f64, err0_deg: f64) -> (f64, u64, f64) {
    let mut params = EstimatorParams {
        mode: Mode::DeadReckoning,
        ..EstimatorParams::fog_wheelchair()
    };
    params.waypoint.heading_feedback = true;
    let mut wps = corridor.waypoints();
    // The wall v = 0; its normal points to +v (towards the waypoints).
    let normal_yaw = corridor.heading + std::f64::consts::FRAC_PI_2 + bias;
    for w in &mut wps.waypoints {
        w.wall_yaw = Some(normal_yaw);
    }
    let err0 = err0_deg.to_radians();
    let truth0 = corridor.pose(0.0, 1.0);
    let believed0 = Pose2::new(truth0.x, truth0.y, truth0.yaw + err0);
    let cov = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]];
    let mut est = Estimator::new(params, None, wps, believed0, cov, 5).unwrap();
    let cfg = ScanCfg {
        noise: 0.01,
        ..ScanCfg::default()
    };
    let mut scan_rng = rng(4);
    for k in 0..=(22.0 / 0.025) as usize {
        let t = k as u64 * 25_000_000;
        let u = k as f64 * 0.025;
        est.on_odom(&odom(t, Pose2::new(u, 0.0, 0.0)));
        let scan = corridor
            .world
            .scan(corridor.pose(u, 1.0), &cfg, &mut scan_rng, t);
        est.on_scan(&scan);
    }
    let yaw_err = mfnav_geom::normalize_angle(est.pose().mean.yaw - corridor.heading);
    (
        yaw_err,
        est.counters().heading_applied,
        est.heading_noise_scale(),
    )
}

#[test]
fn dead_reckoning_narrows_its_heading_noise_only_as_far_as_the_walls_show() {
    let corridor = Corridor::new(0.6);
    // Exact odometry from the right heading: every wall agrees with the
    // prediction, far inside the configured spread.
    let (_, applied, exact) = drive_the_corridor(&corridor, 0.0, 0.0);
    // The first wall finds the heading 6 deg off, as far as the initial
    // spread (5.7 deg) predicts: the configured model was right.
    let (_, _, off) = drive_the_corridor(&corridor, 0.0, 6.0);
    eprintln!(
        "learnt heading noise: x{exact:.2} exact, x{off:.2} starting 6 deg off ({applied} applied)"
    );
    assert!(applied > 0);
    // One waypoint that agrees already narrows it to sqrt(3 / 4) = 0.87.
    assert!(
        exact < 0.87,
        "exact odometry kept x{exact:.2} of the heading noise"
    );
    assert!(exact >= mfnav_estimation::heading_noise::MIN_SCALE);
    assert!(
        off > 0.9,
        "a 6 deg error as predicted narrowed it to x{off:.2}"
    );
}

#[test]
fn a_wall_with_a_known_direction_measures_the_heading() {
    // An oblique corridor, so nothing rests on walls along the map axes.
    let corridor = Corridor::new(0.6);
    let (on, applied) = heading_error_after_the_corridor(&corridor, 0.0);
    eprintln!(
        "heading error after 22 m: {:.2} deg ({applied} heading measurements)",
        on.to_degrees()
    );
    assert!(applied > 0, "no heading measurement applied");
    assert!(
        on.abs().to_degrees() < 1.5,
        "heading still {:.2} deg off",
        on.to_degrees()
    );
    // The heading follows the wall direction the waypoints give: told the
    // wall is turned by 3 deg, the estimate turns with it.
    let (biased, _) = heading_error_after_the_corridor(&corridor, 3f64.to_radians());
    eprintln!(
        "with the wall direction 3 deg off: {:.2} deg",
        biased.to_degrees()
    );
    assert!(
        (biased.to_degrees() - 3.0).abs() < 1.5,
        "heading {:.2} deg with a 3 deg wall bias",
        biased.to_degrees()
    );
    // A wall parallel to the waypoint's but facing the other way (the far
    // side of a corridor, seen as the waypoint's wall) gives the heading
    // just as well: half a turn away, folded back.
    let (far, applied) = heading_error_after_the_corridor(&corridor, std::f64::consts::PI);
    eprintln!(
        "told the wall faces the other way: {:.2} deg",
        far.to_degrees()
    );
    assert!(applied > 0, "the opposite-facing wall gave no heading");
    assert!(
        far.abs().to_degrees() < 1.5,
        "heading {:.2} deg from the opposite-facing wall",
        far.to_degrees()
    );
}
