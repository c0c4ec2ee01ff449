//! The geometric waypoint measurement (paper section 3.2.2) on synthetic scans.

mod common;

use common::{ScanCfg, World, p, rng};
use mfnav_estimation::{NoMeasurement, WaypointParams, constraint::measure};
use mfnav_geom::{Point2, Pose2};
use mfnav_world::{Constraint, Waypoint};

/// A pose covariance large enough that the plausibility gate never fires.
const BIG: [[f64; 2]; 2] = [[4.0, 0.0], [0.0, 4.0]];

fn points(world: &World, robot: Pose2, noise: f64, seed: u64) -> Vec<Point2> {
    let cfg = ScanCfg {
        noise,
        ..ScanCfg::default()
    };
    world
        .scan(robot, &cfg, &mut rng(seed), 0)
        .points_in_frame(robot)
}

fn wall_wp(x: f64, y: f64, d: f64) -> Waypoint {
    Waypoint {
        position: p(x, y),
        constraint: Constraint::Wall { d },
        wall_yaw: None,
        corner_yaws: None,
    }
}

/// The robot believes it is at `believed` but is at `truth`; the scan is
/// taken at the truth and transformed with the belief, as the estimator does.
fn believed_points(world: &World, truth: Pose2, believed: Pose2, noise: f64) -> Vec<Point2> {
    let cfg = ScanCfg {
        noise,
        ..ScanCfg::default()
    };
    world
        .scan(truth, &cfg, &mut rng(3), 0)
        .points_in_frame(believed)
}

#[test]
fn straight_wall_recovers_known_lateral_offset() {
    // Wall along y = 0; waypoint 1 m from it. The robot believes it is 0.6 m
    // further from the wall than it is: the wall appears at y = +0.6 in the
    // believed frame and D must be 1 m from that, at y = 1.6.
    let world = World::default().wall(p(-20.0, 0.0), p(40.0, 0.0));
    let truth = Pose2::new(8.0, 1.5, 0.0);
    let believed = Pose2::new(8.0, 2.1, 0.0);
    let pts = believed_points(&world, truth, believed, 0.0);
    let wp = wall_wp(10.0, 1.0, 1.0);
    let m = measure(
        &pts,
        &wp,
        believed.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(1),
    )
    .unwrap();
    assert!((m.measured.y - 1.6).abs() < 0.01, "{:?}", m.measured);
    assert!((m.measured.x - 10.0).abs() < 0.01);
    assert!((m.foot.y - 0.6).abs() < 0.01);
    assert_eq!(m.constraints.len(), 1);
    let n = m.constraints[0].line.normal;
    assert!(n.y > 0.99, "normal points to the robot side: {n:?}");
    // Rank-one information: nothing along the wall.
    assert!(m.information[0][0].abs() < 1e-6 * m.information[1][1]);
}

#[test]
fn waypoint_inside_the_wall_is_pulled_to_the_free_side() {
    // The robot believes it is 1.5 m closer to the wall than it is: the
    // nominal waypoint (1 m from the wall) appears 0.5 m inside it.
    let world = World::default().wall(p(-20.0, 0.0), p(40.0, 0.0));
    let truth = Pose2::new(9.0, 1.5, 0.1);
    let believed = Pose2::new(9.0, 3.0, 0.1);
    let pts = believed_points(&world, truth, believed, 0.0);
    let m = measure(
        &pts,
        &wall_wp(10.0, 1.0, 1.0),
        believed.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(1),
    )
    .unwrap();
    // The wall appears at y = 1.5, the waypoint at y = 1 is inside it; D is
    // 1 m out on the robot's side.
    assert!((m.measured.y - 2.5).abs() < 0.02, "{:?}", m.measured);
}

#[test]
fn slanted_wall_offset_is_along_its_normal() {
    let a = 30f64.to_radians();
    let dir = p(a.cos(), a.sin());
    let world = World::default().wall(dir.scale(-20.0), dir.scale(20.0));
    let nrm = dir.perp();
    let wp_pos = dir.scale(5.0) + nrm.scale(1.0);
    // Believed frame shifted by 0.4 m along the normal (and 0.3 m along the wall).
    let shift = nrm.scale(0.4) + dir.scale(0.3);
    let truth = Pose2::new(
        wp_pos.x - 2.0 * dir.x + 0.5 * nrm.x,
        wp_pos.y - 2.0 * dir.y + 0.5 * nrm.y,
        a,
    );
    let believed = Pose2::new(truth.x + shift.x, truth.y + shift.y, a);
    let pts = believed_points(&world, truth, believed, 0.0);
    let wp = Waypoint {
        position: wp_pos,
        constraint: Constraint::Wall { d: 1.0 },
        wall_yaw: None,
        corner_yaws: None,
    };
    let m = measure(
        &pts,
        &wp,
        believed.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(1),
    )
    .unwrap();
    let off = m.measured - wp_pos;
    assert!((off.dot(nrm) - 0.4).abs() < 0.01, "{off:?}");
    assert!(off.dot(dir).abs() < 1e-6, "no along-wall shift: {off:?}");
}

#[test]
fn noisy_wall_is_still_measured_to_centimetres() {
    let world = World::default().wall(p(-20.0, 0.0), p(40.0, 0.0));
    let truth = Pose2::new(8.0, 1.2, 0.0);
    let believed = Pose2::new(8.0, 1.5, 0.0);
    let pts = believed_points(&world, truth, believed, 0.015);
    let m = measure(
        &pts,
        &wall_wp(10.0, 1.0, 1.0),
        believed.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(2),
    )
    .unwrap();
    // The wall appears at y = 0.3 in the believed frame.
    assert!((m.measured.y - 1.3).abs() < 0.02, "{:?}", m.measured);
}

#[test]
fn wall_with_a_gap_is_measured_from_the_remaining_points() {
    // A 1.2 m doorway right at the foot point.
    let world = World::default()
        .wall(p(-20.0, 0.0), p(9.4, 0.0))
        .wall(p(10.6, 0.0), p(40.0, 0.0));
    let truth = Pose2::new(7.0, 1.0, 0.0);
    let believed = Pose2::new(7.0, 1.25, 0.0);
    let pts = believed_points(&world, truth, believed, 0.005);
    let m = measure(
        &pts,
        &wall_wp(10.0, 1.0, 1.0),
        believed.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(4),
    )
    .unwrap();
    assert!((m.measured.y - 1.25).abs() < 0.02, "{:?}", m.measured);
    assert!((m.measured.x - 10.0).abs() < 0.01);
}

#[test]
fn corner_recovers_both_offsets() {
    // Corridor end: wall along y = 0 (normal +y -> d_y) and an end wall at
    // x = 20 (normal -x -> d_x). The waypoint is 1 m from both.
    let world = World::default()
        .wall(p(-20.0, 0.0), p(20.0, 0.0))
        .wall(p(20.0, 0.0), p(20.0, 10.0));
    let wp = Waypoint {
        position: p(19.0, 1.0),
        constraint: Constraint::Corner { d_x: 1.0, d_y: 1.0 },
        wall_yaw: None,
        corner_yaws: None,
    };
    let truth = Pose2::new(16.0, 2.0, 0.0);
    let believed = Pose2::new(16.3, 2.4, 0.0);
    let pts = believed_points(&world, truth, believed, 0.005);
    let m = measure(
        &pts,
        &wp,
        believed.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(5),
    )
    .unwrap();
    assert_eq!(m.constraints.len(), 2);
    // Walls appear shifted by (+0.3, +0.4): D = (19.3, 1.4).
    assert!(
        (m.measured.x - 19.3).abs() < 0.02 && (m.measured.y - 1.4).abs() < 0.02,
        "{:?}",
        m.measured
    );
    assert!(
        (m.foot.x - 20.3).abs() < 0.02 && (m.foot.y - 0.4).abs() < 0.02,
        "{:?}",
        m.foot
    );
    // The x wall (normal along x) carries d_x.
    assert!(m.constraints[0].line.normal.x.abs() > 0.9);
}

#[test]
fn corner_distances_are_assigned_by_normal_direction() {
    let world = World::default()
        .wall(p(-20.0, 0.0), p(20.0, 0.0))
        .wall(p(20.0, 0.0), p(20.0, 10.0));
    // d_x = 0.5 from the x = 20 wall, d_y = 1.5 from the y = 0 wall.
    let wp = Waypoint {
        position: p(19.5, 1.5),
        constraint: Constraint::Corner { d_x: 0.5, d_y: 1.5 },
        wall_yaw: None,
        corner_yaws: None,
    };
    let truth = Pose2::new(16.0, 2.0, 0.2);
    let pts = believed_points(&world, truth, truth, 0.0);
    let m = measure(
        &pts,
        &wp,
        truth.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(5),
    )
    .unwrap();
    assert!(m.measured.distance(p(19.5, 1.5)) < 0.01, "{:?}", m.measured);
}

#[test]
fn no_wall_gives_no_measurement_with_reason() {
    let world = World::default().wall(p(-20.0, 10.0), p(40.0, 10.0));
    let robot = Pose2::new(8.0, 1.0, 0.0);
    let pts = points(&world, robot, 0.0, 1);
    let r = measure(
        &pts,
        &wall_wp(10.0, 1.0, 1.0),
        robot.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(1),
    );
    assert_eq!(r.unwrap_err(), NoMeasurement::NoWallNear);
    let r = measure(
        &[],
        &wall_wp(10.0, 1.0, 1.0),
        robot.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(1),
    );
    assert_eq!(r.unwrap_err(), NoMeasurement::NoScanPoints);
    let far = Pose2::new(-20.0, 1.0, 0.0);
    let r = measure(
        &pts,
        &wall_wp(10.0, 1.0, 1.0),
        far.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(1),
    );
    assert_eq!(r.unwrap_err(), NoMeasurement::TooFar);
    let none = Waypoint {
        position: p(10.0, 1.0),
        constraint: Constraint::None,
        wall_yaw: None,
        corner_yaws: None,
    };
    let r = measure(
        &pts,
        &none,
        robot.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(1),
    );
    assert_eq!(r.unwrap_err(), NoMeasurement::NoConstraint);
}

#[test]
fn clutter_is_not_straight() {
    // A bush: short twigs in random directions around the waypoint, no wall.
    use rand::RngExt;
    let mut r = rng(12);
    let mut world = World::default();
    for _ in 0..300 {
        let c = p(
            10.0 + r.random_range(-0.8..0.8),
            1.0 + r.random_range(-0.8..0.8),
        );
        let a: f64 = r.random_range(0.0..std::f64::consts::PI);
        world = world.wall(c, c + p(a.cos(), a.sin()).scale(0.05));
    }
    let robot = Pose2::new(7.5, 1.0, 0.0);
    let pts = points(&world, robot, 0.0, 1);
    let r = measure(
        &pts,
        &wall_wp(10.0, 1.0, 1.0),
        robot.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(1),
    );
    assert!(
        matches!(
            r,
            Err(NoMeasurement::NotStraight) | Err(NoMeasurement::TooFewPoints)
        ),
        "{r:?}"
    );
}

#[test]
fn corner_without_second_wall_is_rejected() {
    let world = World::default().wall(p(-20.0, 0.0), p(40.0, 0.0));
    let wp = Waypoint {
        position: p(19.0, 1.0),
        constraint: Constraint::Corner { d_x: 1.0, d_y: 1.0 },
        wall_yaw: None,
        corner_yaws: None,
    };
    let robot = Pose2::new(16.0, 1.5, 0.0);
    let pts = points(&world, robot, 0.0, 1);
    let r = measure(
        &pts,
        &wp,
        robot.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(1),
    );
    assert_eq!(r.unwrap_err(), NoMeasurement::TooFewPoints);
}

#[test]
fn corner_with_parallel_walls_is_not_perpendicular() {
    // Two parallel walls 1.6 m apart around a corner waypoint: no corner.
    let world = World::default()
        .wall(p(-20.0, 0.0), p(40.0, 0.0))
        .wall(p(-20.0, 1.6), p(40.0, 1.6));
    let wp = Waypoint {
        position: p(19.0, 0.8),
        constraint: Constraint::Corner { d_x: 0.8, d_y: 0.8 },
        wall_yaw: None,
        corner_yaws: None,
    };
    let robot = Pose2::new(16.0, 0.9, 0.0);
    let pts = points(&world, robot, 0.0, 1);
    let r = measure(
        &pts,
        &wp,
        robot.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(1),
    );
    assert_eq!(r.unwrap_err(), NoMeasurement::NotPerpendicular);
}

/// A pedestrian as a 24-gon of radius `r` around `c`.
fn pedestrian(mut world: World, c: Point2, r: f64) -> World {
    for k in 0..24 {
        let a0 = k as f64 * std::f64::consts::TAU / 24.0;
        let a1 = (k + 1) as f64 * std::f64::consts::TAU / 24.0;
        world = world.wall(
            c + p(a0.cos(), a0.sin()).scale(r),
            c + p(a1.cos(), a1.sin()).scale(r),
        );
    }
    world
}

#[test]
fn a_pedestrian_near_the_waypoint_does_not_act_as_a_wall() {
    // Wall y = 0, waypoint (10, 1) at d = 1; the belief is 0.3 m off.
    // Pedestrians between the waypoint and the wall and on the waypoint:
    // either the wall is still measured correctly or there is no
    // measurement, never a wrong one.
    for ped in [p(10.0, 0.5), p(10.0, 1.0), p(9.6, 0.4), p(10.5, 1.5)] {
        let world = pedestrian(
            World::default().wall(p(-20.0, 0.0), p(40.0, 0.0)),
            ped,
            0.25,
        );
        let truth = Pose2::new(7.5, 1.8, 0.0);
        let believed = Pose2::new(7.5, 2.1, 0.0);
        let pts = believed_points(&world, truth, believed, 0.01);
        let r = measure(
            &pts,
            &wall_wp(10.0, 1.0, 1.0),
            believed.position(),
            BIG,
            &WaypointParams::default(),
            &mut rng(8),
        );
        match r {
            Ok(m) => assert!(
                (m.measured.y - 1.3).abs() < 0.03,
                "pedestrian at {ped:?}: {:?}",
                m.measured
            ),
            Err(e) => assert!(
                matches!(e, NoMeasurement::NotStraight | NoMeasurement::TooFewPoints),
                "pedestrian at {ped:?}: {e:?}"
            ),
        }
    }
}

/// A corner whose walls meet at 60 degrees, neither along a map axis: a
/// corridor along direction `u` (yaw 20 deg) ending at a wall turned 60 deg
/// from it. The waypoint is 1.0 m from the side wall and 1.2 m from the end
/// wall; the robot believes it is 0.5 m behind and 0.3 m to the side.
fn oblique_corner() -> (World, Waypoint, Pose2, Pose2) {
    let yaw = 20f64.to_radians();
    let u = p(yaw.cos(), yaw.sin());
    let side_n = u.perp(); // side wall normal, into the corridor
    let end_dir = p(
        (yaw + 120f64.to_radians()).cos(),
        (yaw + 120f64.to_radians()).sin(),
    );
    let corner = u.scale(20.0); // where the side wall meets the end wall
    let world = World::default()
        .wall(u.scale(-20.0), corner)
        .wall(corner, corner + end_dir.scale(12.0));
    // Normal of the end wall pointing back into the corridor.
    let mut end_n = end_dir.perp();
    if end_n.dot(u) > 0.0 {
        end_n = end_n.scale(-1.0);
    }
    // D with side_n . D = 1.0 and end_n . (D - corner) = 1.2.
    let (r1, r2) = (1.0, end_n.dot(corner) + 1.2);
    let det = side_n.cross(end_n);
    let d = p(
        (r1 * end_n.y - r2 * side_n.y) / det,
        (side_n.x * r2 - end_n.x * r1) / det,
    );
    let wp = Waypoint {
        position: d,
        constraint: Constraint::Corner { d_x: 1.0, d_y: 1.2 },
        wall_yaw: None,
        corner_yaws: Some([side_n.y.atan2(side_n.x), end_n.y.atan2(end_n.x)]),
    };
    let truth_pos = d - u.scale(3.0);
    let truth = Pose2::new(truth_pos.x, truth_pos.y, yaw);
    let b = truth_pos - u.scale(0.5) + side_n.scale(0.3);
    (world, wp, truth, Pose2::new(b.x, b.y, yaw))
}

#[test]
fn an_oblique_corner_with_its_wall_normals_recovers_both_offsets() {
    let (world, wp, truth, believed) = oblique_corner();
    let pts = believed_points(&world, truth, believed, 0.005);
    let m = measure(
        &pts,
        &wp,
        believed.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(5),
    )
    .unwrap();
    // The walls appear shifted by the belief's offset: D moves with them.
    let expected = wp.position + (believed.position() - truth.position());
    assert!(
        m.measured.distance(expected) < 0.03,
        "{:?} vs {expected:?}",
        m.measured
    );
    assert_eq!(m.constraints.len(), 2);
    // d_x (1.0) belongs to the side wall, d_y (1.2) to the end wall.
    let [yx, _] = wp.corner_yaws.unwrap();
    assert!(m.constraints[0].line.normal.dot(p(yx.cos(), yx.sin())) > 0.99);
    assert_eq!((m.constraints[0].d, m.constraints[1].d), (1.0, 1.2));
}

#[test]
fn an_oblique_corner_without_wall_normals_is_not_taken_for_a_right_angle() {
    let (world, mut wp, truth, believed) = oblique_corner();
    wp.corner_yaws = None;
    let pts = believed_points(&world, truth, believed, 0.005);
    let r = measure(
        &pts,
        &wp,
        believed.position(),
        BIG,
        &WaypointParams::default(),
        &mut rng(5),
    );
    assert_eq!(r.unwrap_err(), NoMeasurement::NotPerpendicular);
}

#[test]
fn a_wall_waypoint_with_its_wall_direction_never_measures_the_crossing_wall() {
    // The waypoint 1 m from the side wall of the oblique corridor and about
    // 0.7 m from the end wall: the end wall's points are the nearest to it.
    let (world, corner_wp, truth, believed) = oblique_corner();
    let [side_yaw, _] = corner_wp.corner_yaws.unwrap();
    let u = p(20f64.to_radians().cos(), 20f64.to_radians().sin());
    let mut wp = wall_wp(0.0, 0.0, 1.0);
    wp.position = corner_wp.position + u.scale(0.6);
    let pts = believed_points(&world, truth, believed, 0.005);
    let params = WaypointParams::default();
    // Without the direction the nearest segment decides: the end wall.
    let blind = measure(&pts, &wp, believed.position(), BIG, &params, &mut rng(5)).unwrap();
    assert!(
        blind.constraints[0].line.normal.dot(u).abs() > 0.5,
        "end wall expected"
    );
    // With it the side wall is measured.
    wp.wall_yaw = Some(side_yaw);
    let m = measure(&pts, &wp, believed.position(), BIG, &params, &mut rng(5)).unwrap();
    let n = m.constraints[0].line.normal;
    assert!(n.dot(p(side_yaw.cos(), side_yaw.sin())) > 0.99, "{n:?}");
    // And a waypoint whose only wall in reach crosses its direction is refused.
    wp.wall_yaw = Some(side_yaw + 60f64.to_radians());
    let r = measure(&pts, &wp, believed.position(), BIG, &params, &mut rng(5));
    assert_eq!(r.unwrap_err(), NoMeasurement::WrongWall);
}

#[test]
fn the_wall_ahead_of_a_corner_fixes_the_position_along_the_corridor() {
    // A corridor along +x between y = 0 and y = 2.5, ending at x = 30. The
    // corner waypoint (20 m ahead of the robot) is 1 m from the end wall
    // and 1 m from the side wall y = 0. The robot believes it is 0.8 m
    // further along than it is: in the believed frame the end wall (and so
    // the measured waypoint) lies 0.8 m further along too.
    let world = World::default()
        .wall(p(-10.0, 0.0), p(30.0, 0.0))
        .wall(p(-10.0, 2.5), p(30.0, 2.5))
        .wall(p(30.0, 0.0), p(30.0, 2.5));
    let corner = Waypoint {
        position: p(29.0, 1.0),
        constraint: Constraint::Corner { d_x: 1.0, d_y: 1.0 },
        wall_yaw: None,
        corner_yaws: None,
    };
    let truth = Pose2::new(9.0, 1.25, 0.0);
    let believed = Pose2::new(9.8, 1.25, 0.0);
    let pts = believed_points(&world, truth, believed, 0.01);
    let params = WaypointParams::default();
    let m = mfnav_estimation::constraint::measure_wall_ahead(
        &pts,
        &corner,
        believed.position(),
        [[1.0, 0.0], [0.0, 0.1]],
        0.01,
        &params,
        &mut rng(5),
    )
    .unwrap();
    assert_eq!(m.constraints.len(), 1);
    let n = m.constraints[0].line.normal;
    assert!(n.x < -0.99, "the end wall faces the robot: {n:?}");
    // D moves with the wall: 0.8 m along the corridor, nothing across.
    assert!((m.measured.x - 29.8).abs() < 0.05, "{:?}", m.measured);
    assert!((m.measured.y - 1.0).abs() < 0.01, "{:?}", m.measured);
    // Out of range, or with a pose that rules the shift out: nothing.
    let short = WaypointParams {
        wall_ahead_range: 15.0,
        ..params.clone()
    };
    let far = mfnav_estimation::constraint::measure_wall_ahead(
        &pts,
        &corner,
        believed.position(),
        [[1.0, 0.0], [0.0, 0.1]],
        0.01,
        &short,
        &mut rng(5),
    );
    assert_eq!(far.unwrap_err(), NoMeasurement::TooFar);
    let tight = mfnav_estimation::constraint::measure_wall_ahead(
        &pts,
        &corner,
        believed.position(),
        [[0.001, 0.0], [0.0, 0.001]],
        0.0,
        &WaypointParams {
            gate_floor: 0.05,
            ..params
        },
        &mut rng(5),
    );
    assert_eq!(tight.unwrap_err(), NoMeasurement::Implausible);
}
