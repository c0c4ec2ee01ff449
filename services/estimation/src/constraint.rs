//! The waypoint measurement by geometric constraint (paper section 3.2.2,
//! Figs. 2 and 3).
//!
//! The paper takes the two scan points nearest the waypoint, draws the line
//! `l_a` through them, drops the perpendicular `l_b` from the waypoint onto
//! it (foot point `q`) and puts the measured waypoint `D` at the correction
//! distance `d` from `q`. Two points are noisy, so here the line is fitted
//! over the nearest wall *segment*: the scan points within
//! `segment_radius` of the nearest point, RANSAC (Fischler & Bolles 1981) for
//! the support set, then a total-least-squares refit (principal axis of the
//! inliers). `D` lies on the free side, the side of the wall the robot is on.
//! A corner waypoint (Fig. 3) fits a second, roughly perpendicular line to
//! the nearest points off the first one and solves for the point `d_x` from
//! the wall whose normal is closer to the map x axis and `d_y` from the other.
//! A measurement whose implied pose correction is implausible for the pose
//! uncertainty is rejected (see [`measure`]).
//!
//! All geometry here is in the *believed* map frame: the scan is transformed
//! with the current pose estimate.

use crate::params::WaypointParams;
use mfnav_geom::Point2;
use mfnav_world::{Constraint, Waypoint};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;

/// Why a cycle produced no waypoint measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum NoMeasurement {
    /// The course is finished or has no waypoints.
    NoActiveWaypoint,
    /// The active waypoint carries no geometric constraint.
    NoConstraint,
    /// The believed robot is farther than `max_robot_distance` from the waypoint.
    TooFar,
    /// The scan was empty or unusable.
    NoScanPoints,
    /// No scan point within `d + search_margin` of the waypoint.
    NoWallNear,
    /// Too few points in the wall segment (or, for a corner, off the first wall).
    TooFewPoints,
    /// The points near the waypoint do not form a straight segment.
    NotStraight,
    /// The geometry does not decide the answer: the robot is on the fitted
    /// line, or a corner's walls are both at about 45 degrees to the axes.
    Ambiguous,
    /// No two of the lines near a corner waypoint meet at the corner's angle
    /// (the one between its `wall_yaw` normals; without them, a right angle).
    NotPerpendicular,
    /// The measured position implies a pose correction beyond
    /// `gate_sigmas` of the pose uncertainty: most likely the wrong wall.
    Implausible,
    /// Every straight segment near a wall waypoint with a `wall_yaw` crosses
    /// the waypoint's wall (the end of the corridor, a side passage): its
    /// distance would move the pose along the corridor by a wrong amount.
    WrongWall,
}

impl NoMeasurement {
    /// Every reason, in a fixed order (for counters).
    pub const ALL: [NoMeasurement; 11] = [
        NoMeasurement::NoActiveWaypoint,
        NoMeasurement::NoConstraint,
        NoMeasurement::TooFar,
        NoMeasurement::NoScanPoints,
        NoMeasurement::NoWallNear,
        NoMeasurement::TooFewPoints,
        NoMeasurement::NotStraight,
        NoMeasurement::Ambiguous,
        NoMeasurement::NotPerpendicular,
        NoMeasurement::Implausible,
        NoMeasurement::WrongWall,
    ];
    /// Position in [`NoMeasurement::ALL`].
    pub fn index(self) -> usize {
        Self::ALL.iter().position(|r| *r == self).unwrap_or(0)
    }
}

/// A line fitted to a wall segment, in the believed map frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LineFit {
    /// Centroid of the inliers (a point on the line).
    pub point: Point2,
    /// Unit direction along the wall.
    pub direction: Point2,
    /// Unit normal pointing to the free side (towards the robot).
    pub normal: Point2,
    /// Points in the segment.
    pub points: usize,
    /// RANSAC inliers among them.
    pub inliers: usize,
    /// RMS distance of the inliers from the refitted line, metres.
    pub rms: f64,
    /// Extent of the inliers along the line, metres.
    pub length: f64,
}

impl LineFit {
    /// Signed distance of `p` from the line, positive on the free side.
    pub fn signed_distance(&self, p: Point2) -> f64 {
        self.normal.dot(p - self.point)
    }
}

/// One constrained direction: the measured waypoint must lie `d` from `line`
/// on its free side.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WallConstraint {
    /// The wall.
    pub line: LineFit,
    /// Required distance from the wall, metres.
    pub d: f64,
}

/// A successful waypoint measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WallMeasurement {
    /// The measured waypoint position `D`, believed map frame.
    pub measured: Point2,
    /// The foot point `q` of the perpendicular from the waypoint onto the
    /// (first) wall; for a corner, the intersection of the two walls.
    pub foot: Point2,
    /// One constraint (wall) or two (corner: x-normal wall first).
    pub constraints: Vec<WallConstraint>,
    /// Information matrix of the measured PDF `A` (rank one for a wall,
    /// rank two for a corner), 1/m^2.
    pub information: [[f64; 2]; 2],
}

impl WallMeasurement {
    /// The unconstrained direction (along a single wall), if any.
    pub fn free_direction(&self) -> Option<Point2> {
        (self.constraints.len() == 1).then(|| self.constraints[0].line.direction)
    }
}

/// Measures the position of `waypoint` from scan `points` (believed map
/// frame), the robot being at `robot` (believed map frame) with position
/// covariance `pose_cov`.
///
/// The pose covariance sets how far from the waypoint the walls are looked
/// for (`search_sigmas`) and gates the result: a measured `D` whose shift
/// from the nominal waypoint, along the constrained directions, is beyond
/// `gate_sigmas` standard deviations of `pose_cov + gate_floor^2 I` is
/// rejected as [`NoMeasurement::Implausible`] (a wrong wall, not a pose
/// error). For a corner, up to four line segments nearest the waypoint are
/// fitted and the roughly perpendicular pair with the smallest such shift
/// is taken, so a parallel corridor wall that happens to be nearer than the
/// end wall does not hide the corner.
pub fn measure<R: Rng + ?Sized>(
    points: &[Point2],
    waypoint: &Waypoint,
    robot: Point2,
    pose_cov: [[f64; 2]; 2],
    p: &WaypointParams,
    rng: &mut R,
) -> Result<WallMeasurement, NoMeasurement> {
    measure_with_heading(points, waypoint, robot, pose_cov, 0.0, p, rng)
}

/// [`measure`] for a robot whose heading has standard deviation
/// `heading_sd` (radians): a wall waypoint with a `wall_yaw` takes only a
/// segment whose normal is within `wall_angle_gate + 3 heading_sd` of that
/// direction or of its opposite (the far side of a corridor), never one
/// that crosses it ([`NoMeasurement::WrongWall`]).
pub fn measure_with_heading<R: Rng + ?Sized>(
    points: &[Point2],
    waypoint: &Waypoint,
    robot: Point2,
    pose_cov: [[f64; 2]; 2],
    heading_sd: f64,
    p: &WaypointParams,
    rng: &mut R,
) -> Result<WallMeasurement, NoMeasurement> {
    let w = waypoint.position;
    let reach = match waypoint.constraint {
        Constraint::None => return Err(NoMeasurement::NoConstraint),
        Constraint::Wall { d } => d,
        Constraint::Corner { d_x, d_y } => d_x.max(d_y),
    };
    if robot.distance(w) > p.max_robot_distance {
        return Err(NoMeasurement::TooFar);
    }
    if points.is_empty() {
        return Err(NoMeasurement::NoScanPoints);
    }
    let pc = sanitize_cov(pose_cov);
    let sigma_max = largest_sigma(pc);
    let radius = reach + p.search_margin + p.search_sigmas * sigma_max;
    let cand: Vec<Point2> = points
        .iter()
        .copied()
        .filter(|q| q.is_finite() && q.distance(w) <= radius)
        .collect();
    if cand.is_empty() {
        return Err(NoMeasurement::NoWallNear);
    }
    let gate_cov = gate_cov(pc, p);
    let sigma2 = p.measurement_sigma * p.measurement_sigma;
    match waypoint.constraint {
        Constraint::Wall { d } => {
            // The nearest straight segment that gives a plausible D. A
            // segment that is not straight (a pedestrian, clutter) is
            // skipped together with its neighbourhood, so the wall beyond it
            // can still be measured.
            let (mut lines, err) = candidate_lines(&cand, w, robot, p, rng, 3);
            if lines.is_empty() {
                return Err(err.unwrap_or(NoMeasurement::TooFewPoints));
            }
            if let Some(yaw) = waypoint.wall_yaw {
                let expected = Point2::new(yaw.cos(), yaw.sin());
                let gate = p.wall_angle_gate + 3.0 * heading_sd.max(0.0);
                // Folded: the far side of a corridor (opposite normal) passes.
                lines.retain(|l| l.normal.cross(expected).abs() <= gate.min(FRAC_PI_2).sin());
                if lines.is_empty() {
                    return Err(NoMeasurement::WrongWall);
                }
            }
            for line in lines {
                let s = line.signed_distance(w);
                let foot = w - line.normal.scale(s);
                let measured = foot + line.normal.scale(d);
                let n = line.normal;
                // One constrained direction: the shift along the normal.
                let r = n.dot(measured - w);
                let var = variance_along(gate_cov, n);
                if r * r > p.gate_sigmas * p.gate_sigmas * var {
                    continue;
                }
                return Ok(WallMeasurement {
                    measured,
                    foot,
                    constraints: vec![WallConstraint { line, d }],
                    information: wall_information(n, sigma2),
                });
            }
            Err(NoMeasurement::Implausible)
        }
        Constraint::Corner { d_x, d_y } => {
            let (lines, err) = candidate_lines(&cand, w, robot, p, rng, 4);
            if lines.len() < 2 {
                return Err(match (lines.len(), err) {
                    (0, Some(e)) => e,
                    _ => NoMeasurement::TooFewPoints,
                });
            }
            let mut best: Option<(f64, WallMeasurement)> = None;
            let mut reason = NoMeasurement::NotPerpendicular;
            for i in 0..lines.len() {
                for j in i + 1..lines.len() {
                    let (a, b) = (lines[i], lines[j]);
                    let (lx, ly) = match pair_corner_walls(a, b, waypoint.corner_yaws, p) {
                        Ok(pair) => pair,
                        Err(why) => {
                            if why == NoMeasurement::Ambiguous {
                                reason = why;
                            }
                            continue;
                        }
                    };
                    let Some(m) = corner(lx, ly, d_x, d_y, sigma2) else {
                        reason = NoMeasurement::Ambiguous;
                        continue;
                    };
                    let c = m.measured - w;
                    let m2 = mahalanobis_sq(c, gate_cov);
                    if m2 > p.gate_sigmas * p.gate_sigmas {
                        reason = NoMeasurement::Implausible;
                        continue;
                    }
                    if best.as_ref().is_none_or(|(b, _)| m2 < *b) {
                        best = Some((m2, m));
                    }
                }
            }
            best.map(|(_, m)| m).ok_or(reason)
        }
        Constraint::None => Err(NoMeasurement::NoConstraint),
    }
}

/// The wall ahead: the end wall of a corner waypoint seen from down the
/// corridor that leads to it (up to `wall_ahead_range`; the estimator asks
/// for it while the corner is not yet measured as a corner). It fixes the position *along* the corridor, which
/// the side walls of the waypoints before it do not: a single constraint,
/// `d` from the wall whose normal faces the robot (of the corner's two: by
/// `corner_yaws`, else the map axis the robot is farther along). Points are
/// taken in a band around where that wall should be (its distance
/// uncertain by `search_margin` + `search_sigmas` pose sigmas, across
/// `segment_radius` + the corner's larger `d` of the waypoint), fitted as
/// in [`fit_line`] with half the inlier share (the band also catches the
/// side wall near the corner), and gated: the fitted normal within
/// `wall_angle_gate` + 3 heading sigmas of the expected one, the implied
/// shift within `gate_sigmas` of the pose spread along it.
#[allow(clippy::too_many_arguments)]
pub fn measure_wall_ahead<R: Rng + ?Sized>(
    points: &[Point2],
    corner: &Waypoint,
    robot: Point2,
    pose_cov: [[f64; 2]; 2],
    heading_sd: f64,
    p: &WaypointParams,
    rng: &mut R,
) -> Result<WallMeasurement, NoMeasurement> {
    let Constraint::Corner { d_x, d_y } = corner.constraint else {
        return Err(NoMeasurement::NoConstraint);
    };
    let w = corner.position;
    let to_robot = robot - w;
    let range = to_robot.norm();
    if range > p.wall_ahead_range {
        return Err(NoMeasurement::TooFar);
    }
    let (n, d) = end_wall(corner, d_x, d_y, to_robot).ok_or(NoMeasurement::Ambiguous)?;
    let t = n.perp();
    let pc = sanitize_cov(pose_cov);
    let band = p.search_margin + p.search_sigmas * variance_along(pc, n).max(0.0).sqrt();
    let across = p.segment_radius + d_x.max(d_y);
    let foot = w - n.scale(d);
    let cand: Vec<Point2> = points
        .iter()
        .copied()
        .filter(|q| {
            q.is_finite() && n.dot(*q - foot).abs() <= band && t.dot(*q - foot).abs() <= across
        })
        .collect();
    if cand.len() < p.min_points.max(2) {
        return Err(NoMeasurement::NoWallNear);
    }
    let loose = WaypointParams {
        min_inlier_ratio: 0.5 * p.min_inlier_ratio,
        ..p.clone()
    };
    let mut line = fit_line(&cand, &loose, rng)?;
    if line.signed_distance(robot) < 0.0 {
        line.normal = line.normal.scale(-1.0);
    }
    let gate = (p.wall_angle_gate + 3.0 * heading_sd.max(0.0)).min(FRAC_PI_2);
    if line.normal.dot(n) < gate.cos() {
        return Err(NoMeasurement::WrongWall);
    }
    let nf = line.normal;
    // The waypoint is `d` from the fitted wall: its shift along the normal.
    let shift = nf.dot(line.point - w) + d;
    if shift * shift > p.gate_sigmas * p.gate_sigmas * variance_along(gate_cov(pc, p), nf) {
        return Err(NoMeasurement::Implausible);
    }
    let sigma2 = p.measurement_sigma * p.measurement_sigma;
    Ok(WallMeasurement {
        measured: w + nf.scale(shift),
        foot: w - nf.scale(nf.dot(w - line.point)),
        constraints: vec![WallConstraint { line, d }],
        information: wall_information(nf, sigma2),
    })
}

/// The variance of a 2-D covariance `c` along the unit direction `n`.
pub fn variance_along(c: [[f64; 2]; 2], n: Point2) -> f64 {
    n.x * n.x * c[0][0] + 2.0 * n.x * n.y * c[0][1] + n.y * n.y * c[1][1]
}

/// The information matrix of one wall constraint: rank one along its
/// normal `n`, variance `sigma2`.
fn wall_information(n: Point2, sigma2: f64) -> [[f64; 2]; 2] {
    [
        [n.x * n.x / sigma2, n.x * n.y / sigma2],
        [n.x * n.y / sigma2, n.y * n.y / sigma2],
    ]
}

/// The normal (from the wall to the waypoint) and distance of the corner's
/// wall that faces a robot at `to_robot` from it.
fn end_wall(corner: &Waypoint, d_x: f64, d_y: f64, to_robot: Point2) -> Option<(Point2, f64)> {
    let dir = to_robot.normalized()?;
    let candidates: [(Point2, f64); 2] = match corner.corner_yaws {
        Some([yx, yy]) => [
            (Point2::new(yx.cos(), yx.sin()), d_x),
            (Point2::new(yy.cos(), yy.sin()), d_y),
        ],
        None => [
            (Point2::new(dir.x.signum(), 0.0), d_x),
            (Point2::new(0.0, dir.y.signum()), d_y),
        ],
    };
    let best = if candidates[0].0.dot(dir) >= candidates[1].0.dot(dir) {
        candidates[0]
    } else {
        candidates[1]
    };
    // The robot must be in front of that wall, looking at it.
    (best.0.dot(dir) > 0.5).then_some(best)
}

/// Which of two fitted walls is a corner's `d_x` wall and which its `d_y`
/// wall. With the waypoint's wall normals (`corner_yaws`) the walls may meet
/// at any angle: the pair must meet at the angle between those normals
/// (within `corner_tolerance`; the angle between two walls does not depend
/// on the robot's heading error), in the order that matches it, the nearer
/// rotation from the file's normals breaking a tie. Without them the walls
/// must be roughly perpendicular and `d_x`'s is the one whose normal is
/// closer to the map x axis ([`NoMeasurement::Ambiguous`] near 45 degrees).
fn pair_corner_walls(
    a: LineFit,
    b: LineFit,
    yaws: Option<[f64; 2]>,
    p: &WaypointParams,
) -> Result<(LineFit, LineFit), NoMeasurement> {
    let Some([yx, yy]) = yaws else {
        if a.normal.dot(b.normal).abs() > p.corner_tolerance.sin() {
            return Err(NoMeasurement::NotPerpendicular);
        }
        let (ax, bx) = (a.normal.x.abs(), b.normal.x.abs());
        if (ax - bx).abs() < 0.1 {
            return Err(NoMeasurement::Ambiguous);
        }
        return Ok(if ax > bx { (a, b) } else { (b, a) });
    };
    let angle = |u: Point2, v: Point2| u.cross(v).atan2(u.dot(v));
    let (ex, ey) = (
        Point2::new(yx.cos(), yx.sin()),
        Point2::new(yy.cos(), yy.sin()),
    );
    let designed = angle(ex, ey);
    // (relative angle error, rotation from the file's normals, pair). Both
    // walls must also face the way the file says (the inside corner's pair,
    // normals reversed, meets at the same angle): a pair that does not is
    // never taken.
    let score = |lx: LineFit, ly: LineFit| {
        let facing = lx.normal.dot(ex) > 0.0 && ly.normal.dot(ey) > 0.0;
        let rel = if facing {
            mfnav_geom::normalize_angle(angle(lx.normal, ly.normal) - designed).abs()
        } else {
            f64::INFINITY
        };
        (rel, angle(ex, lx.normal).abs(), (lx, ly))
    };
    let (s1, s2) = (score(a, b), score(b, a));
    let best = if (s1.0, s1.1) <= (s2.0, s2.1) { s1 } else { s2 };
    if best.0 > p.corner_tolerance {
        return Err(NoMeasurement::NotPerpendicular);
    }
    Ok(best.2)
}

/// The corner point `d_x` from wall `lx` and `d_y` from wall `ly` on their
/// free sides: `n_i . D = n_i . point_i + d_i` for both walls.
fn corner(lx: LineFit, ly: LineFit, d_x: f64, d_y: f64, sigma2: f64) -> Option<WallMeasurement> {
    let (n1, n2) = (lx.normal, ly.normal);
    let det = n1.cross(n2);
    if det.abs() < 1e-6 {
        return None;
    }
    let solve = |r1: f64, r2: f64| {
        Point2::new((r1 * n2.y - r2 * n1.y) / det, (n1.x * r2 - n2.x * r1) / det)
    };
    let (c1, c2) = (n1.dot(lx.point), n2.dot(ly.point));
    let measured = solve(c1 + d_x, c2 + d_y);
    let foot = solve(c1, c2);
    let info = |n: Point2| [[n.x * n.x, n.x * n.y], [n.x * n.y, n.y * n.y]];
    let (i1, i2) = (info(n1), info(n2));
    Some(WallMeasurement {
        measured,
        foot,
        constraints: vec![
            WallConstraint { line: lx, d: d_x },
            WallConstraint { line: ly, d: d_y },
        ],
        information: [
            [
                (i1[0][0] + i2[0][0]) / sigma2,
                (i1[0][1] + i2[0][1]) / sigma2,
            ],
            [
                (i1[1][0] + i2[1][0]) / sigma2,
                (i1[1][1] + i2[1][1]) / sigma2,
            ],
        ],
    })
}

/// Up to `max` straight segments nearest `w`, nearest first: grow and fit the
/// segment at the nearest remaining point, then drop the points on that line
/// (or, if it did not fit, the segment's points) and repeat. Also returns
/// the first fitting failure.
fn candidate_lines<R: Rng + ?Sized>(
    cand: &[Point2],
    w: Point2,
    robot: Point2,
    p: &WaypointParams,
    rng: &mut R,
    max: usize,
) -> (Vec<LineFit>, Option<NoMeasurement>) {
    let mut rest = cand.to_vec();
    let mut lines = Vec::new();
    let mut first_err = None;
    for _ in 0..2 * max {
        if lines.len() >= max || rest.len() < p.min_points.max(2) {
            break;
        }
        match fit_nearest_segment(&rest, w, robot, p, rng) {
            Ok(l) => {
                let off = 3.0 * p.inlier_dist;
                rest.retain(|q| l.signed_distance(*q).abs() > off);
                lines.push(l);
            }
            Err(e) => {
                first_err.get_or_insert(e);
                let Some(near) = rest
                    .iter()
                    .copied()
                    .min_by(|a, b| a.distance(w).total_cmp(&b.distance(w)))
                else {
                    break;
                };
                rest.retain(|q| q.distance(near) > p.segment_radius);
            }
        }
    }
    (lines, first_err)
}

/// The covariance the plausibility gates test a shift against: the pose's
/// plus `gate_floor^2 + measurement_sigma^2` on the diagonal.
fn gate_cov(pc: [[f64; 2]; 2], p: &WaypointParams) -> [[f64; 2]; 2] {
    let floor2 = p.gate_floor * p.gate_floor + p.measurement_sigma * p.measurement_sigma;
    [[pc[0][0] + floor2, pc[0][1]], [pc[1][0], pc[1][1] + floor2]]
}

fn sanitize_cov(c: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let ok = c.iter().flatten().all(|v| v.is_finite()) && c[0][0] >= 0.0 && c[1][1] >= 0.0;
    if ok {
        let o = 0.5 * (c[0][1] + c[1][0]);
        [[c[0][0], o], [o, c[1][1]]]
    } else {
        [[0.0; 2]; 2]
    }
}

/// The largest standard deviation of a 2-D covariance (square root of its
/// larger eigenvalue); 0 for a covariance that is not finite.
pub fn largest_sigma(c: [[f64; 2]; 2]) -> f64 {
    let c = sanitize_cov(c);
    let (a, b, d) = (c[0][0], c[0][1], c[1][1]);
    let tr = 0.5 * (a + d);
    let disc = (0.25 * (a - d) * (a - d) + b * b).sqrt();
    (tr + disc).max(0.0).sqrt()
}

fn mahalanobis_sq(v: Point2, c: [[f64; 2]; 2]) -> f64 {
    let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
    if det <= 0.0 {
        return f64::INFINITY;
    }
    (c[1][1] * v.x * v.x - 2.0 * c[0][1] * v.x * v.y + c[0][0] * v.y * v.y) / det
}

/// Grows the wall segment around the point of `cand` nearest `w` and fits
/// a line to it, oriented towards `robot`.
fn fit_nearest_segment<R: Rng + ?Sized>(
    cand: &[Point2],
    w: Point2,
    robot: Point2,
    p: &WaypointParams,
    rng: &mut R,
) -> Result<LineFit, NoMeasurement> {
    let nearest = cand
        .iter()
        .copied()
        .min_by(|a, b| a.distance(w).total_cmp(&b.distance(w)))
        .ok_or(NoMeasurement::NoWallNear)?;
    let seg: Vec<Point2> = cand
        .iter()
        .copied()
        .filter(|q| q.distance(nearest) <= p.segment_radius)
        .collect();
    if seg.len() < p.min_points.max(2) {
        return Err(NoMeasurement::TooFewPoints);
    }
    let mut line = fit_line(&seg, p, rng)?;
    let side = line.signed_distance(robot);
    if side.abs() < 0.05 {
        return Err(NoMeasurement::Ambiguous);
    }
    if side < 0.0 {
        line.normal = line.normal.scale(-1.0);
    }
    Ok(line)
}

/// RANSAC over point pairs, then a total-least-squares refit of the inliers.
/// Fails with [`NoMeasurement::NotStraight`] when the inlier fraction, the
/// RMS residual or the extent is out of bounds.
pub fn fit_line<R: Rng + ?Sized>(
    pts: &[Point2],
    p: &WaypointParams,
    rng: &mut R,
) -> Result<LineFit, NoMeasurement> {
    let n = pts.len();
    if n < 2 {
        return Err(NoMeasurement::TooFewPoints);
    }
    let mut best: Option<(usize, Point2, Point2)> = None;
    for _ in 0..p.ransac_iterations.max(1) {
        let i = rng.random_range(0..n);
        let mut j = rng.random_range(0..n - 1);
        if j >= i {
            j += 1;
        }
        let Some(dir) = (pts[j] - pts[i]).normalized() else {
            continue;
        };
        let nrm = dir.perp();
        let count = pts
            .iter()
            .filter(|q| nrm.dot(**q - pts[i]).abs() <= p.inlier_dist)
            .count();
        if best.is_none_or(|b| count > b.0) {
            best = Some((count, pts[i], nrm));
        }
    }
    let Some((_, origin, nrm)) = best else {
        return Err(NoMeasurement::NotStraight);
    };
    let inl: Vec<Point2> = pts
        .iter()
        .copied()
        .filter(|q| nrm.dot(*q - origin).abs() <= p.inlier_dist)
        .collect();
    if inl.len() < 2 {
        return Err(NoMeasurement::NotStraight);
    }
    // Total least squares: the principal axis of the inlier scatter.
    let k = inl.len() as f64;
    let c = inl
        .iter()
        .fold(Point2::default(), |a, q| a + *q)
        .scale(1.0 / k);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for q in &inl {
        let d = *q - c;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let dir = Point2::new(theta.cos(), theta.sin());
    let normal = dir.perp();
    let rms = (inl.iter().map(|q| normal.dot(*q - c).powi(2)).sum::<f64>() / k).sqrt();
    let (lo, hi) = inl
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
            let t = dir.dot(*q - c);
            (lo.min(t), hi.max(t))
        });
    let fit = LineFit {
        point: c,
        direction: dir,
        normal,
        points: n,
        inliers: inl.len(),
        rms,
        length: hi - lo,
    };
    if (fit.inliers as f64) < p.min_inlier_ratio * n as f64
        || fit.rms > p.max_rms
        || fit.length < p.min_length
    {
        return Err(NoMeasurement::NotStraight);
    }
    Ok(fit)
}
