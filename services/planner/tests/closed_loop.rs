//! Closed-loop behaviour: the planner drives an ideal differential drive in a
//! world of wall segments seen through a simulated 1081-beam LIDAR.

mod common;

use common::{DT, Step, World, integrate, simulate};
use mfnav_geom::{Point2, Pose2};
use mfnav_planner::{
    EscapeStrategy, Goal, NavState, PlanInput, Planner, PlannerParams, StopReason,
};
use mfnav_world::{DEFAULT_SWITCH_RADIUS, SequenceEvent, Sequencer};

fn reached(goal: Point2) -> impl FnMut(&Step) -> bool {
    move |s: &Step| s.pose.position().distance(goal) <= DEFAULT_SWITCH_RADIUS
}

fn final_distance(trace: &[Step], goal: Point2) -> f64 {
    trace.last().unwrap().pose.position().distance(goal)
}

#[test]
fn reaches_a_goal_in_free_space() {
    let goal = Point2::new(8.0, 3.0);
    let trace = simulate(
        PlannerParams::default(),
        &World::default(),
        Pose2::new(0.0, 0.0, 0.0),
        goal,
        30.0,
        reached(goal),
    );
    assert!(final_distance(&trace, goal) <= DEFAULT_SWITCH_RADIUS);
    let t = trace.last().unwrap().t_s;
    // 8.5 m at up to 1.1 m/s with ramps: about 9-12 s.
    assert!(t < 15.0, "took {t} s");
    assert!(trace.iter().all(|s| s.out.state == NavState::Driving));
    let top = trace.iter().map(|s| s.out.cmd.linear).fold(0.0, f64::max);
    assert!(top > 1.0 && top <= 1.1, "top speed {top}");
}

#[test]
fn turns_in_place_when_the_goal_is_behind() {
    let goal = Point2::new(-5.0, 0.2);
    let trace = simulate(
        PlannerParams::default(),
        &World::default(),
        Pose2::new(0.0, 0.0, 0.0),
        goal,
        30.0,
        reached(goal),
    );
    assert!(final_distance(&trace, goal) <= DEFAULT_SWITCH_RADIUS);
    // While the goal is more than 90 degrees off, the robot only turns.
    let mut turned = 0;
    for s in &trace {
        let g = s.pose.inverse_transform_point(goal);
        if g.y.atan2(g.x).abs() > std::f64::consts::FRAC_PI_2 + 0.05 {
            assert_eq!(s.out.cmd.linear, 0.0, "driving while the goal is behind");
            turned += 1;
        }
    }
    assert!(turned > 10);
}

#[test]
fn passes_through_a_1_2_m_door() {
    // A wall across x = 5 with a 1.2 m wide door centred on y = 0.
    let world = World::default()
        .wall(5.0, -10.0, 5.0, -0.6)
        .wall(5.0, 0.6, 5.0, 10.0);
    for start_y in [0.0, -0.8, 1.0] {
        let goal = Point2::new(9.0, 0.0);
        let trace = simulate(
            PlannerParams::default(),
            &world,
            Pose2::new(0.0, start_y, 0.0),
            goal,
            60.0,
            reached(goal),
        );
        assert!(
            final_distance(&trace, goal) <= DEFAULT_SWITCH_RADIUS,
            "start y {start_y}: stuck at {:?} in {:?}",
            trace.last().unwrap().pose,
            trace.last().unwrap().out.state
        );
        let min = trace
            .iter()
            .map(|s| world.clearance(&PlannerParams::default().footprint, s.pose))
            .fold(f64::INFINITY, f64::min);
        assert!(
            min > 0.05,
            "start y {start_y}: came within {min} m of the door frame"
        );
    }
}

#[test]
fn stops_at_the_stop_distance_before_a_wall_with_the_goal_behind_it() {
    // Without repulsion only the stop rule keeps the robot off the wall.
    let world = World::default().wall(4.0, -5.0, 4.0, 5.0);
    let params = PlannerParams {
        repulsion_gain: 0.0,
        progress_window_s: 1000.0,
        ..PlannerParams::default()
    };
    let stop = params.stop_distance;
    let fp = params.footprint;
    let goal = Point2::new(6.0, 0.0);
    let trace = simulate(
        params,
        &world,
        Pose2::new(0.0, 0.0, 0.0),
        goal,
        20.0,
        |_| false,
    );
    let last = trace.last().unwrap();
    assert_eq!(last.out.state, NavState::Stopped(StopReason::Obstacle));
    assert_eq!(last.out.cmd.linear, 0.0);
    assert_eq!(last.out.counters.obstacle_stops, 1);
    let gap = world.clearance(&fp, last.pose);
    assert!(
        gap >= stop - 0.01 && gap <= stop + 0.02,
        "stopped {gap} m from the wall (stop distance {stop})"
    );
    // It slows down inside the slow-down zone, so the stop is reachable
    // with the deceleration limit.
    let slow = PlannerParams::default().slow_down_distance;
    let vmax = PlannerParams::default().max_linear_speed;
    let mut slowed = 0;
    for s in &trace {
        let gap = world.clearance(&fp, s.pose);
        assert!(gap >= stop - 0.01);
        if gap < slow {
            let zone_limit = (vmax * (gap - stop) / (slow - stop)).max(0.05);
            assert!(
                s.out.cmd.linear <= zone_limit + 0.02,
                "{gap} m: {:?}",
                s.out.cmd
            );
            slowed += 1;
        }
    }
    assert!(slowed > 20);
}

#[test]
fn keeps_off_a_wall_with_the_goal_behind_it_and_detects_the_minimum() {
    let world = World::default().wall(4.0, -5.0, 4.0, 5.0);
    let params = PlannerParams {
        max_escapes_per_waypoint: 0,
        ..PlannerParams::default()
    };
    let fp = params.footprint;
    let stop = params.stop_distance;
    let trace = simulate(
        params,
        &world,
        Pose2::new(0.0, 0.0, 0.0),
        Point2::new(6.0, 0.0),
        30.0,
        |s| s.out.state == NavState::Failed,
    );
    for s in &trace {
        assert!(world.clearance(&fp, s.pose) >= stop - 0.01, "{s:?}");
    }
    let last = trace.last().unwrap();
    assert_eq!(last.out.state, NavState::Failed);
    assert_eq!(last.out.counters.local_minima, 1);
    assert!(last.t_s < 15.0);
}

fn run_goal_in_wall(params: PlannerParams) -> Vec<Step> {
    // A solid block; the goal is in its middle.
    let world = World::default().block(4.0, -3.0, 4.6, 3.0);
    let goal = Point2::new(4.3, 0.0);
    simulate(
        params,
        &world,
        Pose2::new(0.0, 0.4, 0.0),
        goal,
        200.0,
        |s| s.out.state == NavState::Failed,
    )
}

#[test]
fn a_goal_inside_a_wall_is_detected_escaped_from_and_then_failed() {
    for strategy in [
        EscapeStrategy::WallFollow,
        EscapeStrategy::VirtualObstacle,
        EscapeStrategy::RandomWalk,
    ] {
        let params = PlannerParams {
            escape_strategy: strategy,
            ..PlannerParams::default()
        };
        let budget = params.max_escapes_per_waypoint as u64;
        let trace = run_goal_in_wall(params);
        let last = trace.last().unwrap();
        assert_eq!(last.out.state, NavState::Failed, "{strategy:?}");
        assert!(!last.out.skip_requested);
        let c = last.out.counters;
        assert_eq!(c.escapes, budget, "{strategy:?}");
        assert_eq!(c.local_minima, budget + 1, "{strategy:?}");
        assert_eq!(c.failures, 1);
        // Each escape phase was entered, in order, before the failure.
        let first_escape = trace.iter().position(|s| s.out.state == NavState::Escaping);
        assert!(first_escape.is_some(), "{strategy:?}: never escaped");
        assert!(first_escape.unwrap() > (5.0 / DT) as usize);
        assert_eq!(last.out.cmd, mfnav_geom::Twist::ZERO);
    }
}

#[test]
fn a_failed_waypoint_stays_failed_and_is_skipped_only_when_configured() {
    let world = World::default().block(4.0, -3.0, 4.6, 3.0);
    for skip in [false, true] {
        let params = PlannerParams {
            skip_unreachable: skip,
            ..PlannerParams::default()
        };
        let fp = params.footprint;
        let trace = run_goal_in_wall(params.clone());
        let failed_at = trace.last().unwrap();
        assert_eq!(failed_at.out.skip_requested, skip);
        // Replaying the run into a fresh planner and continuing: it holds.
        let mut planner = Planner::new(params).unwrap();
        let mut pose = Pose2::new(0.0, 0.4, 0.0);
        let mut k = 0u64;
        let mut failed_cycles = 0;
        while k < 5000 {
            let now_ns = 1_000_000_000 + k * 50_000_000;
            let obstacles = world.scan(pose, now_ns).points_in_base();
            let out = planner.plan(PlanInput {
                now_ns,
                pose,
                pose_stamp_ns: now_ns,
                goal: Some(Goal {
                    index: 3,
                    position: Point2::new(4.3, 0.0),
                }),
                obstacles: &obstacles,
                scan_stamp_ns: now_ns,
                last_cmd: None,
            });
            pose = integrate(pose, out.cmd, DT);
            assert!(!world.collides(&fp, pose));
            if out.state == NavState::Failed {
                assert_eq!(out.cmd, mfnav_geom::Twist::ZERO);
                assert_eq!(out.skip_requested, skip);
                failed_cycles += 1;
                if failed_cycles > 100 {
                    break;
                }
            }
            k += 1;
        }
        assert!(failed_cycles > 100);
        // A new waypoint index gets a fresh budget.
        let now_ns = 1_000_000_000 + (k + 1) * 50_000_000;
        let obstacles = world.scan(pose, now_ns).points_in_base();
        let out = planner.plan(PlanInput {
            now_ns,
            pose,
            pose_stamp_ns: now_ns,
            goal: Some(Goal {
                index: 4,
                position: Point2::new(0.0, 0.0),
            }),
            obstacles: &obstacles,
            scan_stamp_ns: now_ns,
            last_cmd: None,
        });
        assert_ne!(out.state, NavState::Failed);
        assert!(!out.skip_requested);
    }
}

#[test]
fn random_walk_escape_is_deterministic_for_a_seed() {
    let params = |seed| PlannerParams {
        escape_strategy: EscapeStrategy::RandomWalk,
        seed,
        ..PlannerParams::default()
    };
    let a = run_goal_in_wall(params(7));
    let b = run_goal_in_wall(params(7));
    let c = run_goal_in_wall(params(8));
    assert_eq!(a.len(), b.len());
    assert!(
        a.iter()
            .zip(&b)
            .all(|(x, y)| x.pose == y.pose && x.out == y.out)
    );
    assert!(a.len() != c.len() || a.iter().zip(&c).any(|(x, y)| x.pose != y.pose));
}

#[test]
fn follows_a_course_with_the_sequencer_and_finishes() {
    // The estimator owns the switching rule; here the test plays its part.
    let waypoints = [
        Point2::new(4.0, 0.0),
        Point2::new(4.0, 4.0),
        Point2::new(0.0, 4.0),
    ];
    let world = World::default().block(1.5, 1.5, 2.5, 2.5);
    let params = PlannerParams::default();
    let fp = params.footprint;
    let mut planner = Planner::new(params).unwrap();
    let mut seq = Sequencer::new(waypoints.len(), DEFAULT_SWITCH_RADIUS);
    let mut pose = Pose2::new(0.0, 0.0, 0.0);
    let mut switches = 0;
    let mut finished = false;
    for k in 0..2000u64 {
        let now_ns = 1_000_000_000 + k * 50_000_000;
        let goal = (!seq.is_finished()).then(|| Goal {
            index: seq.active(),
            position: waypoints[seq.active()],
        });
        let obstacles = world.scan(pose, now_ns).points_in_base();
        let out = planner.plan(PlanInput {
            now_ns,
            pose,
            pose_stamp_ns: now_ns,
            goal,
            obstacles: &obstacles,
            scan_stamp_ns: now_ns,
            last_cmd: None,
        });
        if out.state == NavState::Finished {
            assert_eq!(out.cmd, mfnav_geom::Twist::ZERO);
            finished = true;
            break;
        }
        pose = integrate(pose, out.cmd, DT);
        assert!(!world.collides(&fp, pose));
        if let Some(g) = goal
            && let SequenceEvent::Switched { .. } = seq.update(pose.position(), g.position)
        {
            switches += 1;
        }
    }
    assert!(finished, "course not finished");
    assert_eq!(switches, 2);
}
