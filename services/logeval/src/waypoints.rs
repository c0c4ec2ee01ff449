//! Waypoints on real data: placed along the corrected path where a straight
//! wall is near, and the paper's feedback ON/OFF comparison in
//! `dead-reckoning` mode on a replayed log (Table 3 of the paper: the
//! self-position error at each waypoint, mean and standard deviation over
//! runs; Table 4: the waypoint estimation error).
//!
//! A replayed robot does not steer, so it cannot drive to the corrected
//! waypoint as the paper's robot does. The waypoints lie on the recorded
//! path, and waypoint `i` counts as reached when the recorded robot passes
//! it (its corrected pose is the waypoint's position). If the estimator's
//! own switching rule has not switched away from it by then, the harness
//! advances it with [`Estimator::skip_active`]. The errors are taken at
//! that moment against the corrected pose. The corrected pose only decides
//! *when* a waypoint is passed; the estimator never sees it.

use mfnav_estimation::{Estimator, EstimatorCycle, EstimatorParams, Mode, estimator_seed};
use mfnav_geom::{Point2, Pose2};
use mfnav_logs::relations::{RelationParams, pose_at};
use mfnav_world::{Cell, Constraint, OccupancyGrid, Waypoint, WaypointList, infer_constraint};

use crate::replay::{Replay, replay};
use crate::source::RawLog;
use crate::truth::CorrectedPose;

/// How waypoints are placed along the corrected path.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct WaypointGenParams {
    /// Least path length between two waypoints, metres. Default 4.0 (the
    /// `eval-log` default and the building suite's).
    pub spacing: f64,
    /// Accepted distances to the wall, metres.
    pub min_d: f64,
    /// See `min_d`.
    pub max_d: f64,
    /// Occupied cells within this distance of the nearest wall cell make up
    /// the wall segment that must be straight, metres.
    pub segment_radius: f64,
    /// Largest RMS distance of the segment's cells from their fitted line, metres.
    pub max_rms: f64,
    /// Least extent of the segment along its line, metres.
    pub min_extent: f64,
    /// At most this many waypoints (0: no limit).
    pub max_count: usize,
    /// The wall must run within this angle of the robot's heading there,
    /// radians (a corridor wall beside the path, as in the paper's course);
    /// `None` accepts any direction.
    pub max_wall_angle: Option<f64>,
}

impl Default for WaypointGenParams {
    fn default() -> Self {
        Self {
            spacing: 4.0,
            min_d: 0.4,
            max_d: 2.0,
            segment_radius: 0.75,
            max_rms: 0.035,
            min_extent: 1.0,
            max_count: 0,
            max_wall_angle: None,
        }
    }
}

/// A generated waypoint and where the recorded robot passes it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PlacedWaypoint {
    /// The waypoint (a `Wall` constraint with the measured `d`).
    pub waypoint: Waypoint,
    /// Stamp at which the recorded robot is at the waypoint, nanoseconds.
    pub stamp_ns: u64,
    /// Index of that corrected pose.
    pub corrected_index: usize,
}

/// Fits a line to points: `(point on line, unit direction, rms, extent)`.
pub fn fit_line(pts: &[Point2]) -> Option<(Point2, Point2, f64, f64)> {
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let c = pts
        .iter()
        .fold(Point2::default(), |a, &p| a + p)
        .scale(1.0 / n);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let d = *p - c;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let dir = Point2::new(angle.cos(), angle.sin());
    let normal = dir.perp();
    let rms = (pts
        .iter()
        .map(|&p| (p - c).dot(normal).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    let along: Vec<f64> = pts.iter().map(|&p| (p - c).dot(dir)).collect();
    let lo = along.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = along.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some((c, dir, rms, hi - lo))
}

/// The straight wall nearest `p` in `map`, if there is one: the distance from
/// `p` to the line fitted through the centres of the occupied cells around
/// the nearest occupied cell. `None` when the nearest obstacle is not a
/// straight wall per `params` or is out of the `[min_d, max_d]` range.
pub fn measure_wall(map: &OccupancyGrid, p: Point2, params: &WaypointGenParams) -> Option<f64> {
    measure_wall_line(map, p, params).map(|w| w.d)
}

/// [`measure_wall`] with the wall's direction and the direction of its normal.
pub fn measure_wall_line(
    map: &OccupancyGrid,
    p: Point2,
    params: &WaypointGenParams,
) -> Option<WallLine> {
    let search = params.max_d + 0.1;
    match infer_constraint(map, p, search) {
        Constraint::Wall { .. } | Constraint::Corner { .. } => {}
        Constraint::None => return None,
    }
    // Occupied cell centres in range, nearest first.
    let res = map.resolution;
    let r = (search + params.segment_radius) / res;
    let (col, row) = map.cell_of(p)?;
    let r = r.ceil() as i64;
    let mut cells = Vec::new();
    for dr in -r..=r {
        for dc in -r..=r {
            let (c, rr) = (col as i64 + dc, row as i64 + dr);
            if c < 0 || rr < 0 || c >= map.width as i64 || rr >= map.height as i64 {
                continue;
            }
            if map.get(c as usize, rr as usize) == Cell::Occupied {
                cells.push(map.cell_center(c as usize, rr as usize));
            }
        }
    }
    let nearest = cells
        .iter()
        .copied()
        .min_by(|a, b| a.distance(p).total_cmp(&b.distance(p)))?;
    let seg: Vec<Point2> = cells
        .into_iter()
        .filter(|c| c.distance(nearest) <= params.segment_radius)
        .collect();
    let (c, dir, rms, extent) = fit_line(&seg)?;
    if rms > params.max_rms || extent < params.min_extent {
        return None;
    }
    let side = (p - c).dot(dir.perp());
    let d = side.abs();
    let normal = if side >= 0.0 {
        dir.perp()
    } else {
        dir.perp().scale(-1.0)
    };
    (params.min_d..=params.max_d)
        .contains(&d)
        .then_some(WallLine {
            d,
            direction: dir,
            normal_yaw: normal.y.atan2(normal.x),
        })
}

/// A straight wall near a point of the map ([`measure_wall_line`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallLine {
    /// Distance from the point to the wall, metres.
    pub d: f64,
    /// Unit direction along the wall.
    pub direction: Point2,
    /// Map-frame direction of the wall's normal from the wall to the point,
    /// radians (the waypoint's `wall_yaw`).
    pub normal_yaw: f64,
}

/// Waypoints along the corrected path (see the module documentation): one
/// at the first corrected pose at least `spacing` metres of path after the
/// previous waypoint whose nearest obstacle is a straight wall.
pub fn generate_waypoints(
    map: &OccupancyGrid,
    corrected: &[CorrectedPose],
    params: &WaypointGenParams,
) -> Vec<PlacedWaypoint> {
    let mut out: Vec<PlacedWaypoint> = Vec::new();
    let mut since = 0.0;
    for (i, c) in corrected.iter().enumerate() {
        if i > 0 {
            since += c.pose.position().distance(corrected[i - 1].pose.position());
        }
        if i == 0 || since < params.spacing {
            continue;
        }
        if params.max_count > 0 && out.len() >= params.max_count {
            break;
        }
        let p = c.pose.position();
        let along = |dir: Point2| {
            let h = Point2::new(c.pose.yaw.cos(), c.pose.yaw.sin());
            params
                .max_wall_angle
                .is_none_or(|max| h.cross(dir).abs() <= max.sin())
        };
        if let Some(wall) = measure_wall_line(map, p, params).filter(|w| along(w.direction)) {
            out.push(PlacedWaypoint {
                waypoint: Waypoint {
                    position: p,
                    constraint: Constraint::Wall { d: wall.d },
                    wall_yaw: Some(wall.normal_yaw),
                    corner_yaws: None,
                },
                stamp_ns: c.stamp_ns,
                corrected_index: i,
            });
            since = 0.0;
        }
    }
    out
}

/// The waypoint list for the estimator.
pub fn waypoint_list(placed: &[PlacedWaypoint]) -> WaypointList {
    WaypointList {
        frame: "map".into(),
        switch_radius: mfnav_world::DEFAULT_SWITCH_RADIUS,
        waypoints: placed.iter().map(|p| p.waypoint).collect(),
    }
}

/// Errors at one waypoint of one run.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct WaypointError {
    /// Self-position error when the robot passes the waypoint, metres.
    pub pose: f64,
    /// Waypoint estimation error: the corrected waypoint carried from the
    /// believed frame into the true frame, against the nominal one, metres.
    pub waypoint: f64,
    /// The estimator had already switched away by itself.
    pub switched_by_estimator: bool,
}

/// One replay with waypoints.
#[derive(Debug, Clone)]
pub struct WaypointRun {
    /// Per waypoint errors (in order; `None` if the log ended before it).
    pub errors: Vec<Option<WaypointError>>,
    /// The replay's trajectory and counters.
    pub replay: Replay,
    /// The factor on the heading noise the estimator had learnt by the end
    /// (`Estimator::heading_noise_scale`).
    pub heading_noise_scale: f64,
}

/// Replays `log` from corrected pose `corrected[start]` (its raw scan, its
/// pose) to the raw scan of the last waypoint, with the waypoints `placed`
/// (whose `corrected_index` index `corrected`), and records the errors at
/// each waypoint. `params.mode` is used as given (the comparison uses
/// `dead-reckoning`).
#[allow(clippy::too_many_arguments)]
pub fn run_with_waypoints(
    log: &RawLog,
    corrected: &[CorrectedPose],
    start: usize,
    placed: &[PlacedWaypoint],
    params: &EstimatorParams,
    map: Option<OccupancyGrid>,
    initial_cov: [[f64; 3]; 3],
    seed: u64,
) -> anyhow::Result<WaypointRun> {
    let first = corrected
        .get(start)
        .ok_or_else(|| anyhow::anyhow!("no corrected pose {start}"))?;
    let end = placed.last().map_or(first.raw_index + 1, |p| {
        corrected[p.corrected_index].raw_index + 1
    });
    let map = if params.mode == Mode::LidarMap {
        map
    } else {
        None
    };
    let est = Estimator::new(
        params.clone(),
        map,
        waypoint_list(placed),
        first.pose,
        initial_cov,
        estimator_seed(seed),
    )?;
    let mut cycle = EstimatorCycle::new(est, 0);
    let mut errors: Vec<Option<WaypointError>> = vec![None; placed.len()];
    let mut next = 0usize;
    let rp = replay(log, first.raw_index..end, &mut cycle, |cycle, answer| {
        while next < placed.len() && placed[next].stamp_ns <= answer.stamp_ns {
            let est = cycle.estimator();
            let truth = corrected[placed[next].corrected_index].pose;
            let believed = answer.pose.mean;
            let state = est.waypoints()[next];
            let in_true = truth
                .compose(believed.inverse())
                .transform_point(state.corrected.mean);
            let switched = est.active_index() > next;
            errors[next] = Some(WaypointError {
                pose: believed.position().distance(truth.position()),
                waypoint: in_true.distance(placed[next].waypoint.position),
                switched_by_estimator: switched,
            });
            // The robot passed the waypoint without reaching it: move on.
            cycle.on_skip_request(next);
            next += 1;
        }
    })?;
    Ok(WaypointRun {
        errors,
        replay: rp,
        heading_noise_scale: cycle.estimator().heading_noise_scale(),
    })
}

/// Splits the waypoints into courses of `per_course` consecutive waypoints
/// (the last, shorter one is dropped): `(start, waypoints)`, where `start`
/// indexes the corrected pose a course starts from: `lead` metres of path
/// before its first waypoint, or the previous course's last waypoint (the
/// first corrected pose for the first course) when that is nearer.
///
/// A course starts from a known pose a waypoint spacing before its first
/// waypoint, as the paper's course does. Started at the log's first pose
/// instead, a course whose first wall-near waypoint comes minutes into the
/// log would dead-reckon through all of it before the first waypoint (33 m
/// of drift after 182 s in one building of the suite): a figure of the
/// odometry, not of the feedback. The stretches without a waypoint inside a
/// course stay as they are.
pub fn courses(
    placed: &[PlacedWaypoint],
    corrected: &[CorrectedPose],
    per_course: usize,
    lead: f64,
) -> Vec<(usize, Vec<PlacedWaypoint>)> {
    let per_course = per_course.max(1);
    placed
        .chunks_exact(per_course)
        .enumerate()
        .map(|(k, chunk)| {
            let earliest = if k == 0 {
                0
            } else {
                placed[k * per_course - 1].corrected_index
            };
            let mut start = chunk[0]
                .corrected_index
                .min(corrected.len().saturating_sub(1));
            let mut path = 0.0;
            while start > earliest && path < lead {
                path += corrected[start]
                    .pose
                    .position()
                    .distance(corrected[start - 1].pose.position());
                start -= 1;
            }
            (start, chunk.to_vec())
        })
        .collect()
}

/// The pose of a trajectory at `t` (interpolated), for error lookups.
pub fn lookup(traj: &[(u64, Pose2)], t: u64) -> Option<Pose2> {
    pose_at(traj, t, &RelationParams::default())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_fit_recovers_the_line() {
        let pts: Vec<Point2> = (0..20)
            .map(|i| Point2::new(i as f64 * 0.1, 0.5 * i as f64 * 0.1 + 1.0))
            .collect();
        let (c, dir, rms, extent) = fit_line(&pts).unwrap();
        assert!(rms < 1e-9);
        assert!((dir.y / dir.x - 0.5).abs() < 1e-9);
        assert!((extent - 1.9 * 1.25f64.sqrt()).abs() < 1e-9);
        assert!((c.y - (0.5 * c.x + 1.0)).abs() < 1e-9);
        assert!(fit_line(&pts[..2]).is_none());
    }

    /// A 10 x 6 m free grid with one straight wall along y = 4 m.
    fn corridor() -> OccupancyGrid {
        let mut g = OccupancyGrid::new(200, 120, 0.05, Pose2::default(), Cell::Free);
        for c in 0..200 {
            g.set(c, 80, Cell::Occupied); // centres at y = 4.025
        }
        g
    }

    #[test]
    fn the_wall_distance_is_measured_from_the_map() {
        let g = corridor();
        let p = WaypointGenParams::default();
        let d = measure_wall(&g, Point2::new(5.0, 3.0), &p).unwrap();
        assert!((d - 1.025).abs() < 1e-6, "{d}");
        // Too far from the wall, or with a clutter cell nearer than the wall.
        assert_eq!(measure_wall(&g, Point2::new(5.0, 1.0), &p), None);
        let mut cluttered = corridor();
        cluttered.set(100, 55, Cell::Occupied);
        assert_eq!(measure_wall(&cluttered, Point2::new(5.0, 3.0), &p), None);
    }

    #[test]
    fn waypoints_follow_the_path_and_split_into_courses() {
        let g = corridor();
        let path: Vec<CorrectedPose> = (0..90)
            .map(|i| CorrectedPose {
                raw_index: 3 * i,
                stamp_ns: i as u64 * 100_000_000,
                pose: Pose2::new(0.5 + i as f64 * 0.1, 3.0, 0.0),
                mean_diff: 0.0,
            })
            .collect();
        let params = WaypointGenParams {
            spacing: 2.0,
            ..WaypointGenParams::default()
        };
        let placed = generate_waypoints(&g, &path, &params);
        assert_eq!(placed.len(), 4);
        for (k, w) in placed.iter().enumerate() {
            assert_eq!(w.corrected_index, 20 * (k + 1));
            assert_eq!(w.stamp_ns, path[w.corrected_index].stamp_ns);
            assert!(
                matches!(w.waypoint.constraint, Constraint::Wall { d } if (d - 1.025).abs() < 1e-6)
            );
        }
        // Walls across the path are refused when asked for walls beside it.
        let across = WaypointGenParams {
            max_wall_angle: Some(0.3),
            ..params.clone()
        };
        let turned: Vec<CorrectedPose> = path
            .iter()
            .map(|c| CorrectedPose {
                pose: Pose2::new(c.pose.x, c.pose.y, std::f64::consts::FRAC_PI_2),
                ..*c
            })
            .collect();
        assert!(generate_waypoints(&g, &turned, &across).is_empty());
        assert_eq!(generate_waypoints(&g, &path, &across).len(), 4);
        let c = courses(&placed, &path, 2, 100.0);
        assert_eq!(c.len(), 2);
        assert_eq!((c[0].0, c[1].0), (0, placed[1].corrected_index));
        assert_eq!(courses(&placed, &path, 3, 100.0).len(), 1);
        // 1.05 m of path before each course's first waypoint (0.1 m a pose:
        // the walk back stops at the first pose at least that far).
        let c = courses(&placed, &path, 2, 1.05);
        assert_eq!((c[0].0, c[1].0), (20 - 11, 60 - 11));
        let c = courses(&placed, &path, 2, 0.0);
        assert_eq!((c[0].0, c[1].0), (20, 60));
    }
}
