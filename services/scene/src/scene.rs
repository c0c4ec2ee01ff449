//! Wire messages to Foxglove messages.

use crate::frames;
use crate::walls::WallHints;
use foxglove::messages::{
    Color, CylinderPrimitive, FrameTransform, FrameTransforms, Grid, LinePrimitive,
    PackedElementField, Point3, Pose, PoseInFrame, PosesInFrame, Quaternion, SceneEntity,
    SceneEntityDeletion, SceneUpdate, SpherePrimitive, TextPrimitive, Timestamp, Vector2, Vector3,
    line_primitive, packed_element_field, scene_entity_deletion,
};
use ipc_types::{
    ConstraintKind, LaserScan, ParticleCloud, Pose2D, PoseEstimate, WaypointStates, WaypointStatus,
};
use mfnav_world::{Cell, OccupancyGrid};

/// A stamp in nanoseconds as a Foxglove timestamp (seconds saturate at
/// `u32::MAX`, year 2106).
pub fn timestamp(stamp_ns: u64) -> Timestamp {
    let sec = (stamp_ns / 1_000_000_000).min(u32::MAX as u64) as u32;
    Timestamp::new(sec, (stamp_ns % 1_000_000_000) as u32)
}

fn quaternion(yaw: f64) -> Quaternion {
    let (s, c) = (yaw / 2.0).sin_cos();
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: s,
        w: c,
    }
}

pub(crate) fn pose3(x: f64, y: f64, z: f64, yaw: f64) -> Pose {
    Pose {
        position: Some(Vector3 { x, y, z }),
        orientation: Some(quaternion(yaw)),
    }
}

fn pose_of(p: &Pose2D) -> Pose {
    pose3(p.x, p.y, 0.0, p.yaw)
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

/// The map as a `foxglove.Grid` in frame `map`: one int8 field `occupancy`
/// per cell, with `nav_msgs/OccupancyGrid`'s values (-1 unknown, 0 free,
/// 100 occupied), rows bottom first as in the grid.
pub fn grid(map: &OccupancyGrid, stamp_ns: u64) -> Grid {
    let data: Vec<u8> = map
        .cells
        .iter()
        .map(|c| match c {
            Cell::Free => 0u8,
            Cell::Occupied => 100,
            Cell::Unknown => (-1i8) as u8,
        })
        .collect();
    Grid {
        timestamp: Some(timestamp(stamp_ns)),
        frame_id: frames::MAP.into(),
        pose: Some(pose3(map.origin.x, map.origin.y, 0.0, map.origin.yaw)),
        column_count: map.width as u32,
        cell_size: Some(Vector2 {
            x: map.resolution,
            y: map.resolution,
        }),
        row_stride: map.width as u32,
        cell_stride: 1,
        fields: vec![PackedElementField {
            name: "occupancy".into(),
            offset: 0,
            r#type: packed_element_field::NumericType::Int8 as i32,
        }],
        data: data.into(),
    }
}

/// The scan as a `foxglove.LaserScan` in frame `laser` (ranges as sent:
/// non-finite values are the driver's "no return").
pub fn laser_scan(m: &LaserScan) -> foxglove::messages::LaserScan {
    let ranges = m.ranges();
    let n = ranges.len();
    let end = m.angle_min as f64 + n.saturating_sub(1) as f64 * m.angle_increment as f64;
    let intensities = if m.has_intensities == 1 {
        m.intensities[..n].iter().map(|&v| v as f64).collect()
    } else {
        Vec::new()
    };
    foxglove::messages::LaserScan {
        timestamp: Some(timestamp(m.header.stamp_ns)),
        frame_id: frames::LASER.into(),
        pose: Some(pose3(0.0, 0.0, 0.0, 0.0)),
        start_angle: m.angle_min as f64,
        end_angle: end,
        ranges: ranges.iter().map(|&r| r as f64).collect(),
        intensities,
    }
}

/// A transform `parent -> child` placing `child` at `p` in `parent`.
pub fn transform(stamp_ns: u64, parent: &str, child: &str, p: &Pose2D) -> FrameTransform {
    FrameTransform {
        timestamp: Some(timestamp(stamp_ns)),
        parent_frame_id: parent.into(),
        child_frame_id: child.into(),
        translation: Some(Vector3 {
            x: p.x,
            y: p.y,
            z: 0.0,
        }),
        rotation: Some(quaternion(p.yaw)),
    }
}

/// The static transform `base_link -> laser` from a scan's mount.
pub fn laser_mount(m: &LaserScan) -> FrameTransforms {
    FrameTransforms {
        transforms: vec![transform(
            m.header.stamp_ns,
            frames::BASE_LINK,
            frames::LASER,
            &m.mount,
        )],
    }
}

/// `map -> odom`: the correction localisation adds to odometry, from the
/// believed pose in `map` and the odometry pose it was computed from
/// (`T_map_odom = T_map_base * T_odom_base^-1`).
pub fn map_to_odom(pose: &Pose2D, odom: &Pose2D) -> Pose2D {
    let yaw = pose.yaw - odom.yaw;
    let (s, c) = yaw.sin_cos();
    Pose2D {
        x: pose.x - (c * odom.x - s * odom.y),
        y: pose.y - (s * odom.x + c * odom.y),
        yaw: normalize(yaw),
    }
}

fn normalize(a: f64) -> f64 {
    let r = a.rem_euclid(std::f64::consts::TAU);
    if r > std::f64::consts::PI {
        r - std::f64::consts::TAU
    } else {
        r
    }
}

/// A pose in frame `frame` as a `foxglove.PoseInFrame`.
pub fn pose_in_frame(stamp_ns: u64, frame: &str, p: &Pose2D) -> PoseInFrame {
    PoseInFrame {
        timestamp: Some(timestamp(stamp_ns)),
        frame_id: frame.into(),
        pose: Some(pose_of(p)),
    }
}

/// Semi-axes and orientation of the `k`-sigma ellipse of a row-major 2x2
/// covariance (eigen-decomposition of the symmetric matrix; a negative or
/// non-finite variance draws nothing: `None`).
pub fn ellipse(cov: [f64; 4], k: f64) -> Option<(f64, f64, f64)> {
    let (a, b, c) = (cov[0], 0.5 * (cov[1] + cov[2]), cov[3]);
    if !(a.is_finite() && b.is_finite() && c.is_finite()) || a < 0.0 || c < 0.0 {
        return None;
    }
    let mean = 0.5 * (a + c);
    let root = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (l1, l2) = (mean + root, (mean - root).max(0.0));
    let angle = 0.5 * (2.0 * b).atan2(a - c);
    Some((k * l1.sqrt(), k * l2.sqrt(), angle))
}

/// A flat cylinder drawing the `k`-sigma ellipse of `cov` at `(x, y)`.
fn ellipse_cylinder(
    x: f64,
    y: f64,
    cov: [f64; 4],
    k: f64,
    rgba: Option<Color>,
) -> Vec<CylinderPrimitive> {
    match ellipse(cov, k) {
        Some((a, b, angle)) => vec![CylinderPrimitive {
            pose: Some(pose3(x, y, 0.0, angle)),
            // A floor of 1 cm keeps a collapsed ellipse visible.
            size: Some(Vector3 {
                x: (2.0 * a).max(0.01),
                y: (2.0 * b).max(0.01),
                z: 0.01,
            }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: rgba,
        }],
        None => Vec::new(),
    }
}

fn entity(stamp_ns: u64, id: String) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp(stamp_ns)),
        frame_id: frames::MAP.into(),
        id,
        ..Default::default()
    }
}

/// The pose estimate's 2-sigma position ellipse as a `foxglove.SceneUpdate`.
pub fn pose_covariance(m: &PoseEstimate) -> SceneUpdate {
    let c = m.covariance;
    let mut e = entity(m.header.stamp_ns, "pose_covariance".into());
    e.cylinders = ellipse_cylinder(
        m.pose.x,
        m.pose.y,
        [c[0], c[1], c[3], c[4]],
        2.0,
        color(0.2, 0.5, 1.0, 0.35),
    );
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![e],
    }
}

/// Every `stride`-th element so that at most `max` remain (all when
/// `max == 0` or there are fewer).
fn downsampled<T>(items: &[T], max: usize) -> impl Iterator<Item = &T> {
    let stride = if max == 0 {
        1
    } else {
        items.len().div_ceil(max).max(1)
    };
    items.iter().step_by(stride)
}

/// The self-position particles as a `foxglove.PosesInFrame`, at most `max`
/// of them (every k-th; 0: all).
pub fn pose_particles(m: &ParticleCloud, max: usize) -> PosesInFrame {
    let n = (m.pose_count as usize).min(m.pose_particles.len());
    PosesInFrame {
        timestamp: Some(timestamp(m.header.stamp_ns)),
        frame_id: frames::MAP.into(),
        poses: downsampled(&m.pose_particles[..n], max)
            .map(|p| pose3(p.x, p.y, 0.0, p.yaw))
            .collect(),
    }
}

/// The active waypoint's particles as a `foxglove.PosesInFrame`, at most
/// `max` (0: all); they have no heading, drawn pointing along +x.
pub fn waypoint_particles(m: &ParticleCloud, max: usize) -> PosesInFrame {
    let n = (m.waypoint_count as usize).min(m.waypoint_particles.len());
    PosesInFrame {
        timestamp: Some(timestamp(m.header.stamp_ns)),
        frame_id: frames::MAP.into(),
        poses: downsampled(&m.waypoint_particles[..n], max)
            .map(|p| pose3(p.x, p.y, 0.0, 0.0))
            .collect(),
    }
}

/// Length of a drawn wall segment, metres.
const WALL_LENGTH: f64 = 1.6;

/// The waypoints as a `foxglove.SceneUpdate` in frame `map`: per waypoint
/// an entity `waypoint/<i>` with the nominal position (grey), the corrected
/// one (coloured by status: pending white, active orange, reached green,
/// skipped red), a line between them, the corrected position's 2-sigma
/// ellipse, its index, and for a constrained waypoint the wall(s) it is
/// measured from (`walls`: the normals from the waypoint file or the map,
/// see [`crate::wall_hints`]; a waypoint without known normals gets no
/// wall). Entities of a previous, longer course are deleted first.
pub fn waypoints(m: &WaypointStates, walls: &WallHints) -> SceneUpdate {
    let stamp = m.header.stamp_ns;
    let mut entities = Vec::new();
    for (i, w) in m.valid().iter().enumerate() {
        let mut e = entity(stamp, format!("waypoint/{i}"));
        let status_color = match WaypointStatus::from_code(w.status) {
            Some(WaypointStatus::Active) => color(1.0, 0.55, 0.0, 1.0),
            Some(WaypointStatus::Reached) => color(0.1, 0.8, 0.2, 1.0),
            Some(WaypointStatus::Skipped) => color(0.9, 0.1, 0.1, 1.0),
            _ => color(1.0, 1.0, 1.0, 1.0),
        };
        let dot = |x: f64, y: f64, size: f64, c: Option<Color>| SpherePrimitive {
            pose: Some(pose3(x, y, 0.05, 0.0)),
            size: Some(Vector3 {
                x: size,
                y: size,
                z: size,
            }),
            color: c,
        };
        e.spheres = vec![
            dot(w.nominal_x, w.nominal_y, 0.12, color(0.6, 0.6, 0.6, 0.8)),
            dot(w.corrected_x, w.corrected_y, 0.18, status_color),
        ];
        e.cylinders = ellipse_cylinder(
            w.corrected_x,
            w.corrected_y,
            w.covariance,
            2.0,
            color(1.0, 0.55, 0.0, 0.3),
        );
        let point = |x: f64, y: f64| Point3 { x, y, z: 0.05 };
        let line = |points: Vec<Point3>, thickness: f64, c: Option<Color>| LinePrimitive {
            r#type: line_primitive::Type::LineList as i32,
            pose: Some(pose3(0.0, 0.0, 0.0, 0.0)),
            thickness,
            scale_invariant: false,
            points,
            color: c,
            ..Default::default()
        };
        e.lines.push(line(
            vec![
                point(w.nominal_x, w.nominal_y),
                point(w.corrected_x, w.corrected_y),
            ],
            0.02,
            color(0.6, 0.6, 0.6, 0.8),
        ));
        let distances: &[f64] = match ConstraintKind::from_code(w.constraint) {
            Some(ConstraintKind::OneWall) => &[w.d_x][..],
            Some(ConstraintKind::Corner) => &[w.d_x, w.d_y][..],
            _ => &[][..],
        };
        let mut wall_points = Vec::new();
        for (&d, &normal) in distances.iter().zip(walls.normals(i)) {
            // The wall is `d` behind the corrected waypoint along its normal
            // (which points from the wall to the waypoint).
            let (s, c) = normal.sin_cos();
            let (wx, wy) = (w.corrected_x - d * c, w.corrected_y - d * s);
            let h = WALL_LENGTH / 2.0;
            wall_points.push(point(wx - h * s, wy + h * c));
            wall_points.push(point(wx + h * s, wy - h * c));
        }
        if !wall_points.is_empty() {
            e.lines
                .push(line(wall_points, 0.06, color(0.9, 0.2, 0.9, 0.9)));
        }
        e.texts = vec![TextPrimitive {
            pose: Some(pose3(w.corrected_x, w.corrected_y, 0.4, 0.0)),
            billboard: true,
            font_size: 14.0,
            scale_invariant: true,
            color: color(1.0, 1.0, 1.0, 1.0),
            text: i.to_string(),
        }];
        entities.push(e);
    }
    SceneUpdate {
        // A course replaced by a shorter one leaves no stale waypoints.
        deletions: vec![SceneEntityDeletion {
            timestamp: Some(timestamp(stamp)),
            r#type: scene_entity_deletion::Type::All as i32,
            id: String::new(),
        }],
        entities,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mfnav_geom::Pose2;

    #[test]
    fn map_to_odom_composes_back_to_the_pose() {
        let pose = Pose2D {
            x: 3.0,
            y: -1.0,
            yaw: 0.7,
        };
        let odom = Pose2D {
            x: 1.0,
            y: 2.0,
            yaw: -0.4,
        };
        let t = map_to_odom(&pose, &odom);
        // T_map_odom * T_odom_base == T_map_base.
        let (s, c) = t.yaw.sin_cos();
        let x = t.x + c * odom.x - s * odom.y;
        let y = t.y + s * odom.x + c * odom.y;
        assert!((x - pose.x).abs() < 1e-12 && (y - pose.y).abs() < 1e-12);
        assert!((normalize(t.yaw + odom.yaw) - pose.yaw).abs() < 1e-12);
    }

    #[test]
    fn ellipse_axes_follow_the_covariance() {
        // Variances 4 and 1, rotated by 30 degrees.
        let th = 30f64.to_radians();
        let (s, c) = th.sin_cos();
        let (l1, l2) = (4.0, 1.0);
        let cov = [
            c * c * l1 + s * s * l2,
            c * s * (l1 - l2),
            c * s * (l1 - l2),
            s * s * l1 + c * c * l2,
        ];
        let (a, b, angle) = ellipse(cov, 2.0).unwrap();
        assert!((a - 4.0).abs() < 1e-12 && (b - 2.0).abs() < 1e-12);
        assert!((angle - th).abs() < 1e-12);
        assert!(ellipse([f64::NAN, 0.0, 0.0, 1.0], 2.0).is_none());
        assert!(ellipse([-1.0, 0.0, 0.0, 1.0], 2.0).is_none());
    }

    #[test]
    fn the_grid_keeps_the_map_layout_and_occupancy_values() {
        let mut map = OccupancyGrid::new(
            3,
            2,
            0.05,
            Pose2 {
                x: -1.0,
                y: 2.0,
                yaw: 0.0,
            },
            Cell::Free,
        );
        map.set(2, 0, Cell::Occupied);
        map.set(0, 1, Cell::Unknown);
        let g = grid(&map, 5);
        assert_eq!(g.column_count, 3);
        assert_eq!(g.row_stride, 3);
        assert_eq!(&g.data[..], &[0, 0, 100, 255, 0, 0]);
        assert_eq!(g.pose.unwrap().position.unwrap().x, -1.0);
        assert_eq!(g.fields[0].name, "occupancy");
    }

    #[test]
    fn particles_are_downsampled_to_at_most_max() {
        let mut m: Box<ParticleCloud> = bytemuck_zeroed();
        m.pose_count = 2000;
        for (i, p) in m.pose_particles[..2000].iter_mut().enumerate() {
            p.x = i as f64;
        }
        let all = pose_particles(&m, 0);
        assert_eq!(all.poses.len(), 2000);
        let some = pose_particles(&m, 300);
        assert!(
            some.poses.len() <= 300 && some.poses.len() >= 250,
            "{}",
            some.poses.len()
        );
        assert_eq!(some.poses[1].position.unwrap().x, 7.0);
    }

    fn bytemuck_zeroed<M: ipc_types::Message>() -> Box<M> {
        bytemuck::allocation::zeroed_box()
    }
}
