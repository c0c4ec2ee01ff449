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
//!
//! All geometry here is in the *believed* map frame: the scan is transformed
//! with the current pose estimate.

use crate::params::WaypointParams;
use mfnav_geom::Point2;
use mfnav_world::{Constraint, Waypoint};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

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
    /// A corner's two lines are not roughly perpendicular.
    NotPerpendicular,
}

impl NoMeasurement {
    /// Every reason, in a fixed order (for counters).
    pub const ALL: [NoMeasurement; 9] = [
        NoMeasurement::NoActiveWaypoint,
        NoMeasurement::NoConstraint,
        NoMeasurement::TooFar,
        NoMeasurement::NoScanPoints,
        NoMeasurement::NoWallNear,
        NoMeasurement::TooFewPoints,
        NoMeasurement::NotStraight,
        NoMeasurement::Ambiguous,
        NoMeasurement::NotPerpendicular,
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
/// frame), the robot being at `robot` (believed map frame).
pub fn measure<R: Rng + ?Sized>(
    points: &[Point2],
    waypoint: &Waypoint,
    robot: Point2,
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
    let radius = reach + p.search_margin;
    let cand: Vec<Point2> = points
        .iter()
        .copied()
        .filter(|q| q.is_finite() && q.distance(w) <= radius)
        .collect();
    if cand.is_empty() {
        return Err(NoMeasurement::NoWallNear);
    }
    let first = fit_nearest_segment(&cand, w, robot, p, rng)?;
    let sigma2 = p.measurement_sigma * p.measurement_sigma;
    match waypoint.constraint {
        Constraint::Wall { d } => {
            let s = first.signed_distance(w);
            let foot = w - first.normal.scale(s);
            let measured = foot + first.normal.scale(d);
            let n = first.normal;
            Ok(WallMeasurement {
                measured,
                foot,
                constraints: vec![WallConstraint { line: first, d }],
                information: [
                    [n.x * n.x / sigma2, n.x * n.y / sigma2],
                    [n.x * n.y / sigma2, n.y * n.y / sigma2],
                ],
            })
        }
        Constraint::Corner { d_x, d_y } => {
            let off = 3.0 * p.inlier_dist;
            let rest: Vec<Point2> = cand
                .iter()
                .copied()
                .filter(|q| first.signed_distance(*q).abs() > off)
                .collect();
            if rest.len() < p.min_points {
                return Err(NoMeasurement::TooFewPoints);
            }
            let second = fit_nearest_segment(&rest, w, robot, p, rng)?;
            if first.normal.dot(second.normal).abs() > p.corner_tolerance.sin() {
                return Err(NoMeasurement::NotPerpendicular);
            }
            let (ax, bx) = (first.normal.x.abs(), second.normal.x.abs());
            if (ax - bx).abs() < 0.1 {
                return Err(NoMeasurement::Ambiguous);
            }
            let (lx, ly) = if ax > bx {
                (first, second)
            } else {
                (second, first)
            };
            // n_i . D = n_i . point_i + d_i for both walls.
            let (n1, n2) = (lx.normal, ly.normal);
            let r1 = n1.dot(lx.point) + d_x;
            let r2 = n2.dot(ly.point) + d_y;
            let det = n1.cross(n2);
            if det.abs() < 1e-6 {
                return Err(NoMeasurement::Ambiguous);
            }
            let measured =
                Point2::new((r1 * n2.y - r2 * n1.y) / det, (n1.x * r2 - n2.x * r1) / det);
            let c1 = n1.dot(lx.point);
            let c2 = n2.dot(ly.point);
            let foot = Point2::new((c1 * n2.y - c2 * n1.y) / det, (n1.x * c2 - n2.x * c1) / det);
            let info = |n: Point2| [[n.x * n.x, n.x * n.y], [n.x * n.y, n.y * n.y]];
            let (i1, i2) = (info(n1), info(n2));
            Ok(WallMeasurement {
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
        Constraint::None => Err(NoMeasurement::NoConstraint),
    }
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
