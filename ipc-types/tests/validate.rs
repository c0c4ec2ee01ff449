//! `validate()` rejects every malformed case with a typed error and accepts
//! what real sensors send (no-return ranges included).

use ipc_types::*;

/// Builds a zeroed message on the heap, as the plumbing does in shared memory.
fn zeroed<T: Message>() -> Box<T> {
    // SAFETY: `Message` guarantees that all-zero is a valid value.
    unsafe { Box::<T>::new_zeroed().assume_init() }
}

fn good_scan() -> Box<LaserScan> {
    let mut s = zeroed::<LaserScan>();
    s.beam_count = 1081;
    s.angle_min = -2.356;
    s.angle_increment = 0.004363;
    s.range_min = 0.1;
    s.range_max = 30.0;
    s.scan_time = 0.025;
    s
}

#[test]
fn a_good_scan_with_no_return_beams_is_valid() {
    let mut s = good_scan();
    s.ranges[0] = f32::NAN;
    s.ranges[1] = f32::INFINITY;
    s.ranges[2] = 31.0;
    s.ranges[3] = 0.0;
    assert_eq!(s.validate(), Ok(()));
    assert_eq!(s.ranges().len(), 1081);
}

#[test]
fn scan_count_above_capacity_is_rejected() {
    let mut s = good_scan();
    s.beam_count = MAX_BEAMS as u32 + 1;
    assert!(matches!(
        s.validate(),
        Err(ValidationError::CountOverCapacity {
            field: "beam_count",
            ..
        })
    ));
}

#[test]
fn negative_or_nan_range_max_is_rejected() {
    for bad in [-1.0, 0.0, f32::NAN, f32::INFINITY] {
        let mut s = good_scan();
        s.range_max = bad;
        assert!(
            matches!(
                s.validate(),
                Err(ValidationError::OutOfRange {
                    field: "range_max",
                    ..
                })
            ),
            "range_max {bad} accepted"
        );
    }
}

#[test]
fn non_finite_scan_geometry_is_rejected() {
    let mut s = good_scan();
    s.angle_increment = f32::NAN;
    assert!(matches!(
        s.validate(),
        Err(ValidationError::NotFinite { .. })
    ));
    let mut s = good_scan();
    s.mount.yaw = f64::INFINITY;
    assert!(matches!(
        s.validate(),
        Err(ValidationError::NotFinite { field: "mount", .. })
    ));
    let mut s = good_scan();
    s.range_min = 40.0;
    assert!(matches!(
        s.validate(),
        Err(ValidationError::OutOfRange {
            field: "range_min",
            ..
        })
    ));
}

#[test]
fn nan_or_infinite_poses_are_rejected() {
    let mut o = zeroed::<Odometry>();
    assert_eq!(o.validate(), Ok(()));
    o.pose.x = f64::NAN;
    assert!(matches!(
        o.validate(),
        Err(ValidationError::NotFinite { field: "pose", .. })
    ));

    let mut p = zeroed::<PoseEstimate>();
    assert_eq!(p.validate(), Ok(()));
    p.pose.yaw = f64::NEG_INFINITY;
    assert!(matches!(
        p.validate(),
        Err(ValidationError::NotFinite { field: "pose", .. })
    ));

    let mut g = zeroed::<GroundTruth>();
    g.pose.y = f64::NAN;
    assert!(g.validate().is_err());

    let mut c = zeroed::<VelocityCommand>();
    c.angular = f64::NAN;
    assert!(c.validate().is_err());
}

#[test]
fn non_finite_covariances_are_rejected() {
    let mut o = zeroed::<Odometry>();
    o.pose_covariance[4] = f64::NAN;
    assert!(matches!(
        o.validate(),
        Err(ValidationError::NotFinite {
            field: "pose_covariance",
            ..
        })
    ));
    let mut p = zeroed::<PoseEstimate>();
    p.covariance[8] = f64::INFINITY;
    assert!(matches!(
        p.validate(),
        Err(ValidationError::NotFinite {
            field: "covariance",
            ..
        })
    ));
    let mut g = zeroed::<GnssFix>();
    g.covariance[1] = f64::NAN;
    assert!(g.validate().is_err());
    let mut w = zeroed::<WaypointStates>();
    w.count = 3;
    w.waypoints[2].covariance[3] = f64::NAN;
    assert!(matches!(
        w.validate(),
        Err(ValidationError::NotFinite {
            field: "waypoints.covariance",
            ..
        })
    ));
}

#[test]
fn counts_above_capacity_are_rejected_everywhere() {
    let mut w = zeroed::<WaypointStates>();
    w.count = MAX_WAYPOINTS as u32 + 1;
    assert!(matches!(
        w.validate(),
        Err(ValidationError::CountOverCapacity { .. })
    ));
    let mut w = zeroed::<WaypointStates>();
    w.count = 2;
    w.active_index = 3;
    assert!(matches!(
        w.validate(),
        Err(ValidationError::CountOverCapacity {
            field: "active_index",
            ..
        })
    ));
    let mut c = zeroed::<ParticleCloud>();
    c.pose_count = MAX_POSE_PARTICLES as u32 + 1;
    assert!(matches!(
        c.validate(),
        Err(ValidationError::CountOverCapacity { .. })
    ));
    let mut c = zeroed::<ParticleCloud>();
    c.waypoint_count = u32::MAX;
    assert!(matches!(
        c.validate(),
        Err(ValidationError::CountOverCapacity { .. })
    ));
}

#[test]
fn unknown_enum_codes_are_rejected() {
    let mut n = zeroed::<NavStatus>();
    n.state = 99;
    assert!(matches!(
        n.validate(),
        Err(ValidationError::BadCode {
            field: "state",
            code: 99
        })
    ));
    let mut g = zeroed::<GnssFix>();
    g.fix_quality = 3;
    assert!(matches!(g.validate(), Err(ValidationError::BadCode { .. })));
    let mut w = zeroed::<WaypointStates>();
    w.count = 1;
    w.waypoints[0].status = 7;
    assert!(matches!(w.validate(), Err(ValidationError::BadCode { .. })));
    let mut p = zeroed::<PoseEstimate>();
    p.flags = 1 << 10;
    assert!(matches!(
        p.validate(),
        Err(ValidationError::BadCode { field: "flags", .. })
    ));
    let mut t = zeroed::<GroundTruth>();
    t.world_state = 42;
    assert!(t.validate().is_err());
}
