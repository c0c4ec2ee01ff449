//! Safety properties: limits, stale inputs, invalid inputs, configuration.

use mfnav_geom::{Point2, Pose2, Twist};
use mfnav_planner::{
    Goal, InputError, NavState, ParamsError, PlanInput, Planner, PlannerParams, StopReason, field,
};

/// SplitMix64, for deterministic pseudo-random test inputs.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    fn chance(&mut self, p: f64) -> bool {
        self.uniform(0.0, 1.0) < p
    }
}

fn input(now_ns: u64, obstacles: &[Point2]) -> PlanInput<'_> {
    PlanInput {
        now_ns,
        pose: Pose2::new(0.0, 0.0, 0.0),
        pose_stamp_ns: now_ns,
        goal: Some(Goal {
            index: 0,
            position: Point2::new(10.0, 0.0),
        }),
        obstacles,
        scan_stamp_ns: now_ns,
        last_cmd: None,
    }
}

#[test]
fn commands_never_exceed_the_limits() {
    let params = PlannerParams::default();
    let mut rng = Rng(42);
    let mut stops = 0;
    let mut moving = 0;
    let mut braked = 0;
    for run in 0..40 {
        let mut planner = Planner::new(params.clone()).unwrap();
        let mut now_ns = 10_000_000_000_u64;
        let mut prev = Twist::ZERO;
        let mut goal_index = 0;
        for _ in 0..300 {
            let dt_ns = rng.uniform(1e6, 2e8) as u64;
            now_ns += dt_ns;
            let n = (rng.uniform(0.0, 60.0)) as usize;
            let mut obstacles: Vec<Point2> = (0..n)
                .map(|_| Point2::new(rng.uniform(-4.0, 4.0), rng.uniform(-4.0, 4.0)))
                .collect();
            let poison = rng.chance(0.03);
            if poison && !obstacles.is_empty() {
                obstacles[0].x = f64::NAN;
            }
            if rng.chance(0.02) {
                goal_index += 1;
            }
            let stale = rng.chance(0.03);
            let out = planner.plan(PlanInput {
                now_ns,
                pose: Pose2::new(
                    rng.uniform(-20.0, 20.0),
                    rng.uniform(-20.0, 20.0),
                    rng.uniform(-4.0, 4.0),
                ),
                pose_stamp_ns: if stale {
                    now_ns - 2_000_000_000
                } else {
                    now_ns
                },
                goal: (!rng.chance(0.02)).then(|| Goal {
                    index: goal_index,
                    position: Point2::new(rng.uniform(-30.0, 30.0), rng.uniform(-30.0, 30.0)),
                }),
                obstacles: &obstacles,
                scan_stamp_ns: now_ns,
                last_cmd: None,
            });
            let c = out.cmd;
            assert!(
                c.linear.is_finite() && c.angular.is_finite(),
                "run {run}: {out:?}"
            );
            assert!(c.linear <= params.max_linear_speed + 1e-12);
            assert!(c.linear >= -params.max_reverse_speed - 1e-12);
            assert!(c.angular.abs() <= params.max_yaw_rate + 1e-12);
            if poison && !obstacles.is_empty() {
                assert_eq!(out.state, NavState::Stopped(StopReason::InvalidInput));
            }
            if stale && !poison {
                assert!(matches!(
                    out.state,
                    NavState::Stopped(_) | NavState::Finished
                ));
            }
            if matches!(
                out.state,
                NavState::Stopped(_) | NavState::Failed | NavState::Finished
            ) {
                // Safety stops are immediate (linear), everything else ramps.
                if c == Twist::ZERO {
                    stops += 1;
                }
                assert_eq!(c.linear, 0.0);
            } else {
                let dt = (dt_ns as f64 * 1e-9).min(params.max_ramp_dt_s);
                if (c.linear - prev.linear).abs() > params.max_linear_accel * dt + 1e-9 {
                    // Only an obstacle reaction may brake harder than the
                    // ramp: a deceleration with an obstacle in the
                    // slow-down zone of the driving direction.
                    let clearance = field::clearance_in_direction(
                        &params.footprint,
                        params.lateral_margin,
                        &obstacles,
                        prev.linear > 0.0,
                    );
                    assert!(
                        c.linear.abs() < prev.linear.abs()
                            && c.linear * prev.linear >= 0.0
                            && clearance < params.slow_down_distance,
                        "run {run}: linear jump {prev:?} -> {c:?} over {dt} s"
                    );
                    braked += 1;
                }
                moving += 1;
            }
            // The yaw rate always ramps unless the robot is stopped.
            if c.angular != 0.0 {
                let dt = (dt_ns as f64 * 1e-9).min(params.max_ramp_dt_s);
                assert!(
                    (c.angular - prev.angular).abs() <= params.max_angular_accel * dt + 1e-9,
                    "run {run}: yaw rate jump {prev:?} -> {out:?} over {dt} s"
                );
            }
            prev = c;
        }
    }
    assert!(
        stops > 100 && moving > 5000 && braked < moving / 10,
        "stops {stops}, moving {moving}, braked {braked}"
    );
}

#[test]
fn stale_pose_gives_zero_velocity_within_one_deadline() {
    for stale_pose in [true, false] {
        let params = PlannerParams::default();
        let deadline_ns = (params.input_deadline_s * 1e9) as u64;
        let mut planner = Planner::new(params).unwrap();
        let period_ns = 10_000_000; // 100 Hz planning
        let mut now_ns = 1_000_000_000_u64;
        let mut last_fresh = now_ns;
        let mut last_cmd = Twist::ZERO;
        // Two seconds of fresh input: the robot accelerates.
        for _ in 0..200 {
            now_ns += period_ns;
            last_fresh = now_ns;
            last_cmd = planner.plan(input(now_ns, &[])).cmd;
        }
        assert!(last_cmd.linear > 1.0);
        // Then one input freezes.
        let mut stopped_at = None;
        for _ in 0..200 {
            now_ns += period_ns;
            let mut i = input(now_ns, &[]);
            if stale_pose {
                i.pose_stamp_ns = last_fresh;
            } else {
                i.scan_stamp_ns = last_fresh;
            }
            let out = planner.plan(i);
            if now_ns - last_fresh <= deadline_ns {
                assert_eq!(out.state, NavState::Driving);
                assert!(out.cmd.linear > 0.0);
            } else {
                let reason = if stale_pose {
                    StopReason::StalePose
                } else {
                    StopReason::StaleScan
                };
                assert_eq!(out.state, NavState::Stopped(reason));
                assert_eq!(out.cmd, Twist::ZERO);
                assert_eq!(out.counters.stale_stops, 1);
                stopped_at.get_or_insert(now_ns);
            }
        }
        let stopped_at = stopped_at.expect("never stopped");
        assert!(stopped_at - last_fresh <= deadline_ns + period_ns);
        // Fresh input again: it drives off, ramping up from zero.
        now_ns += period_ns;
        let out = planner.plan(input(now_ns, &[]));
        assert_eq!(out.state, NavState::Driving);
        assert!(out.cmd.linear > 0.0 && out.cmd.linear <= 0.8 * 0.01 + 1e-12);
    }
}

#[test]
fn non_finite_inputs_stop_the_robot_and_never_produce_nan() {
    let mut planner = Planner::new(PlannerParams::default()).unwrap();
    let mut now_ns = 1_000_000_000_u64;
    for _ in 0..50 {
        now_ns += 50_000_000;
        assert_eq!(planner.plan(input(now_ns, &[])).state, NavState::Driving);
    }
    let good = [Point2::new(3.0, 3.0)];
    let bad = [Point2::new(3.0, 3.0), Point2::new(f64::INFINITY, 0.0)];
    type Poison = Box<dyn Fn(&mut PlanInput)>;
    let cases: Vec<Poison> = vec![
        Box::new(|i| i.pose.x = f64::NAN),
        Box::new(|i| i.pose.yaw = f64::INFINITY),
        Box::new(|i| {
            i.goal = Some(Goal {
                index: 0,
                position: Point2::new(f64::NAN, 1.0),
            })
        }),
        Box::new(|i| i.last_cmd = Some(Twist::new(f64::NAN, 0.0))),
    ];
    for (k, case) in cases.iter().enumerate() {
        now_ns += 50_000_000;
        let mut i = input(now_ns, &good);
        case(&mut i);
        assert!(i.validate().is_err());
        let out = planner.plan(i);
        assert_eq!(
            out.state,
            NavState::Stopped(StopReason::InvalidInput),
            "case {k}"
        );
        assert_eq!(out.cmd, Twist::ZERO);
    }
    now_ns += 50_000_000;
    let i = input(now_ns, &bad);
    assert_eq!(
        i.validate(),
        Err(InputError::NonFiniteObstacle { index: 1 })
    );
    let out = planner.plan(i);
    assert_eq!(out.state, NavState::Stopped(StopReason::InvalidInput));
    assert_eq!(out.cmd, Twist::ZERO);
    // One run of invalid cycles counts once.
    assert_eq!(out.counters.invalid_inputs, 1);
    // Time going backwards is invalid too.
    let out = planner.plan(input(now_ns - 1, &good));
    assert_eq!(out.state, NavState::Stopped(StopReason::InvalidInput));
    // A valid input recovers.
    let out = planner.plan(input(now_ns + 50_000_000, &good));
    assert_eq!(out.state, NavState::Driving);
}

#[test]
fn no_goal_means_finished_and_zero_velocity() {
    let mut planner = Planner::new(PlannerParams::default()).unwrap();
    let mut now_ns = 1_000_000_000_u64;
    for _ in 0..40 {
        now_ns += 50_000_000;
        planner.plan(input(now_ns, &[]));
    }
    let mut i = input(now_ns + 50_000_000, &[]);
    i.goal = None;
    let out = planner.plan(i);
    assert_eq!(out.state, NavState::Finished);
    assert_eq!(out.cmd, Twist::ZERO);
    assert_eq!(out.distance_to_goal, None);
}

#[test]
fn holds_still_inside_the_arrival_tolerance() {
    let mut planner = Planner::new(PlannerParams::default()).unwrap();
    let mut i = input(1_000_000_000, &[]);
    i.goal = Some(Goal {
        index: 0,
        position: Point2::new(0.03, 0.0),
    });
    let out = planner.plan(i);
    assert_eq!(out.state, NavState::Idle);
    assert_eq!(out.cmd, Twist::ZERO);
    assert!((out.distance_to_goal.unwrap() - 0.03).abs() < 1e-12);
}

#[test]
fn params_default_from_an_empty_config_and_reject_unknown_keys() {
    let p: PlannerParams = serde_json::from_str("{}").unwrap();
    assert_eq!(p, PlannerParams::default());
    let p: PlannerParams = serde_json::from_str(
        r#"{"max_linear_speed": 0.5, "footprint": {"length": 0.8},
            "escape_strategy": "random_walk"}"#,
    )
    .unwrap();
    assert_eq!(p.max_linear_speed, 0.5);
    assert_eq!(p.footprint.length, 0.8);
    assert_eq!(p.footprint.width, 0.64);
    assert_eq!(p.escape_strategy, mfnav_planner::EscapeStrategy::RandomWalk);
    let err = serde_json::from_str::<PlannerParams>(r#"{"max_speed": 1.0}"#).unwrap_err();
    assert!(err.to_string().contains("max_speed"), "{err}");
    let err = serde_json::from_str::<PlannerParams>(r#"{"footprint": {"len": 1.0}}"#).unwrap_err();
    assert!(err.to_string().contains("len"), "{err}");
}

#[test]
fn params_defaults_match_the_paper_and_bad_values_are_rejected() {
    let p = PlannerParams::default();
    assert_eq!(p.max_linear_speed, 1.1);
    assert_eq!((p.footprint.length, p.footprint.width), (1.13, 0.64));
    assert!(!p.skip_unreachable);
    assert!(p.validate().is_ok());
    let bad = PlannerParams {
        max_linear_speed: -1.0,
        ..PlannerParams::default()
    };
    assert!(matches!(
        Planner::new(bad),
        Err(ParamsError::NotPositive {
            name: "max_linear_speed",
            ..
        })
    ));
    let bad = PlannerParams {
        influence_distance: f64::NAN,
        ..PlannerParams::default()
    };
    assert!(bad.validate().is_err());
    let bad = PlannerParams {
        stop_distance: 2.0,
        slow_down_distance: 1.0,
        ..PlannerParams::default()
    };
    assert!(matches!(bad.validate(), Err(ParamsError::Inconsistent(_))));
}
