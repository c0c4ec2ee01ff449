//! The worlds checked in under `deploy/worlds/` satisfy their design: every
//! waypoint is `d = 1.0 m` from its wall(s) on the SAVED map, the robot fits
//! at every waypoint, and the files are what the generator makes today.

use mfnav_geom::{Point2, Pose2};
use mfnav_sim::RobotParams;
use mfnav_sim::course::{CourseParams, paper_course, paper_course_with, test_loop_course};
use mfnav_world::{
    Constraint, OccupancyGrid, WaypointList, infer_constraint, load_map, load_waypoints,
};
use std::f64::consts::{FRAC_PI_2, PI};
use std::path::PathBuf;

fn world(name: &str) -> (OccupancyGrid, WaypointList) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../deploy/worlds")
        .join(name);
    let grid = load_map(dir.join("map.yaml")).unwrap();
    let wps = load_waypoints(dir.join("waypoints.yaml"), None).unwrap();
    (grid, wps)
}

/// Distances along +x, -x, +y, -y to the first occupied cell boundary.
fn axis_ranges(g: &OccupancyGrid, p: Point2) -> [f64; 4] {
    [0.0, PI, FRAC_PI_2, -FRAC_PI_2].map(|a| g.raycast(p, a, 50.0).unwrap_or(f64::INFINITY))
}

fn check_world(name: &str, start: Pose2) {
    let (g, wps) = world(name);
    let half = 0.5 * g.resolution + 1e-9;
    let robot = RobotParams::default();
    let mut prev = start.position();
    for (i, w) in wps.waypoints.iter().enumerate() {
        let p = w.position;
        let [px, nx, py, ny] = axis_ranges(&g, p);
        let (dx, dy) = (px.min(nx), py.min(ny));
        // The nearest occupied cell of any direction (closest point of its square).
        let inferred = infer_constraint(&g, p, 5.0);
        match w.constraint {
            Constraint::Corner { d_x, d_y } => {
                assert!(
                    (dx - d_x).abs() <= half,
                    "{name} WP{}: d_x {dx} vs {d_x}",
                    i + 1
                );
                assert!(
                    (dy - d_y).abs() <= half,
                    "{name} WP{}: d_y {dy} vs {d_y}",
                    i + 1
                );
                let Constraint::Corner { d_x: ix, d_y: iy } = inferred else {
                    panic!("{name} WP{}: map implies {inferred:?}", i + 1)
                };
                assert!(
                    (ix - d_x).abs() <= half && (iy - d_y).abs() <= half,
                    "{inferred:?}"
                );
            }
            Constraint::Wall { d } => {
                assert!(
                    (dx.min(dy) - d).abs() <= half,
                    "{name} WP{}: {dx} {dy}",
                    i + 1
                );
                let Constraint::Wall { d: id } = inferred else {
                    panic!("{name} WP{}: map implies {inferred:?}", i + 1)
                };
                assert!((id - d).abs() <= half, "{name} WP{}: {id}", i + 1);
            }
            Constraint::None => panic!("{name} WP{} has no constraint", i + 1),
        }
        // Reachable: the footprint is free at the waypoint facing the way it
        // came, and along the straight path from the previous waypoint.
        let v = p - prev;
        let yaw = v.y.atan2(v.x);
        let n = (v.norm() / 0.05).ceil() as usize;
        for k in 0..=n {
            let q = prev + v.scale(k as f64 / n.max(1) as f64);
            assert!(
                !robot.collides(&g, Pose2::new(q.x, q.y, yaw)),
                "{name}: footprint hits a wall at {q:?} on the way to WP{}",
                i + 1
            );
        }
        prev = p;
    }
}

#[test]
fn fmt_course_waypoints_are_one_metre_from_their_walls_on_the_saved_map() {
    let (_, wps, start) = paper_course();
    assert_eq!(wps.waypoints.len(), 10);
    check_world("fmt-course", start);
}

#[test]
fn test_loop_waypoints_are_one_metre_from_their_walls_on_the_saved_map() {
    let c = test_loop_course(CourseParams::default()).unwrap();
    check_world("test-loop", c.start);
}

#[test]
fn shipped_worlds_are_what_the_generator_makes() {
    let (grid, wps, _) = paper_course();
    let (g, w) = world("fmt-course");
    assert_eq!(g, grid, "rerun `mfnav course-gen deploy/worlds/fmt-course`");
    assert_eq!(w, wps);
    let c = test_loop_course(CourseParams::default()).unwrap();
    let (g, w) = world("test-loop");
    assert_eq!(
        g, c.grid,
        "rerun `mfnav course-gen --course test-loop deploy/worlds/test-loop`"
    );
    assert_eq!(w, c.waypoints);
}

#[test]
fn the_shipped_fmt_course_has_door_recesses() {
    let (g, _) = world("fmt-course");
    let plain = paper_course_with(CourseParams::default()).unwrap().grid;
    let free = |g: &OccupancyGrid| {
        g.cells
            .iter()
            .filter(|&&c| c == mfnav_world::Cell::Free)
            .count()
    };
    // At 0.05 m a 0.9-1.0 m x 0.2-0.3 m recess is at least 18 x 4 cells.
    assert!(
        free(&g) >= free(&plain) + 10 * 18 * 4,
        "{} free cells, {} without features",
        free(&g),
        free(&plain)
    );
}
