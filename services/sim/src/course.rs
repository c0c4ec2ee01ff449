//! Corridor worlds built around a waypoint course, and the paper's course.
//!
//! The FMT building of the paper is not published; only the waypoints
//! (Table 1) and the rule that each lies `d = 1.0 m` from a wall are. So the
//! world is modelled as corridors along the polyline start -> WP1 -> ... ->
//! WP10 with right-angle turns:
//!
//! - At a turning waypoint the robot is in a corner: the wall ahead (the end
//!   of the incoming corridor) and the wall on the outer side of the turn
//!   are both `d` away (`d: [d, d]`). For a left turn the outer side is the
//!   right-hand side of both adjacent corridors; for a right turn the left.
//! - Each corridor side that is the outer side of a turn at either end lies
//!   `d` from the path; the other side lies `width - d` from it, so straight
//!   waypoints (WP5, WP6, WP9, WP10) see one wall at `d` and the other
//!   farther away (no ambiguity for the wall measurement). A corridor between
//!   a left and a right turn has both sides outer and is `2 d` wide.
//! - The first corridor extends `start_clearance` behind the start, the last
//!   `end_clearance` beyond the final waypoint. A closed course (last
//!   waypoint = start) turns into the first corridor instead.
//!
//! - Optional corridor features ([`CourseParams::features`], on for the
//!   paper's course, see [`CorridorFeatures`]): door recesses, shallow
//!   rectangular pockets in the walls, placed along every straight run at a
//!   seeded random pitch, alternating between the two sides. Featureless
//!   straight walls carry no information along the corridor, so a map-based
//!   localiser drifts with the odometry scale error there; the recess edges
//!   give it something to lock onto. Recesses keep `waypoint_clearance` along
//!   the wall from every waypoint (and from the start), so each waypoint
//!   still sees a straight wall at `d` (and the far wall as above), and they
//!   are dropped where their wall would come closer than `wall_thickness` to
//!   another corridor. They only add free space, so no corridor gets
//!   narrower; the same parameters and seed give the same map.
//!
//! Cells whose centre is inside a corridor rectangle are free, cells within
//! `wall_thickness` of free space are occupied, the rest unknown. The grid
//! origin is shifted (by less than a cell) so that as many walls as possible
//! fall on cell boundaries; any wall is within half a cell of its design.

use mfnav_geom::{Point2, Pose2};
use mfnav_world::{Cell, Constraint, DEFAULT_SWITCH_RADIUS, OccupancyGrid, Waypoint, WaypointList};

/// How a course world is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CourseParams {
    /// Grid resolution, metres.
    pub resolution: f64,
    /// Width of corridors that are not squeezed between two turns, metres.
    pub corridor_width: f64,
    /// Distance of every waypoint from its wall(s), metres (the paper: 1.0).
    pub wall_distance: f64,
    /// Free space behind the start, metres.
    pub start_clearance: f64,
    /// Free space beyond the last waypoint of an open course, metres.
    pub end_clearance: f64,
    /// Thickness of the occupied walls, metres.
    pub wall_thickness: f64,
    /// Door recesses in the walls (`None`: perfectly straight walls). Off in
    /// [`CourseParams::default`], on in [`CourseParams::paper`].
    pub features: Option<CorridorFeatures>,
}

impl Default for CourseParams {
    fn default() -> Self {
        Self {
            resolution: 0.05,
            corridor_width: 2.5,
            wall_distance: 1.0,
            start_clearance: 1.5,
            end_clearance: 3.0,
            wall_thickness: 0.3,
            features: None,
        }
    }
}

impl CourseParams {
    /// The parameters of the shipped paper course (`deploy/worlds/fmt-course`):
    /// the defaults plus the default [`CorridorFeatures`].
    pub fn paper() -> Self {
        Self {
            features: Some(CorridorFeatures::default()),
            ..Self::default()
        }
    }
}

/// Door recesses along the corridor walls (see the module documentation).
/// Every dimension is drawn uniformly from its `[min, max]` range with a
/// generator seeded by `seed`, then rounded to the grid resolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorridorFeatures {
    /// Seed of the placement; the same seed gives the same map.
    pub seed: u64,
    /// Width of a recess along the wall, metres (a door: 0.9-1.0).
    pub recess_width: [f64; 2],
    /// Depth of a recess into the wall, metres.
    pub recess_depth: [f64; 2],
    /// Distance from the start of one recess to the start of the next along
    /// a run (the sides alternate, so each side has one every two pitches).
    pub recess_pitch: [f64; 2],
    /// Minimum distance along the wall between a recess and any waypoint
    /// (or the start), metres: the wall measurement needs a straight wall.
    pub waypoint_clearance: f64,
}

impl Default for CorridorFeatures {
    fn default() -> Self {
        Self {
            seed: 2010,
            recess_width: [0.9, 1.0],
            recess_depth: [0.2, 0.3],
            recess_pitch: [3.0, 5.0],
            waypoint_clearance: 2.5,
        }
    }
}

/// SplitMix64: a tiny deterministic generator (no dependency, stable across
/// platforms and crate versions, which the saved worlds need).
pub(crate) struct SplitMix(pub(crate) u64);

impl SplitMix {
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in `[lo, hi]`.
    pub(crate) fn uniform(&mut self, [lo, hi]: [f64; 2]) -> f64 {
        let t = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * t
    }
}

/// Why a course could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CourseError {
    /// A parameter is out of range.
    #[error("bad course parameter {name} = {value}: {why}")]
    BadParam {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is required.
        why: &'static str,
    },
    /// Two consecutive points coincide or a turn is not a right angle.
    #[error("bad course geometry at point {index}: {why}")]
    BadGeometry {
        /// Index in the point list (0 = start).
        index: usize,
        /// What is wrong.
        why: &'static str,
    },
}

/// A generated world: map, waypoints and start pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Course {
    /// The occupancy grid.
    pub grid: OccupancyGrid,
    /// The waypoints with their designed constraints.
    pub waypoints: WaypointList,
    /// The start pose (at the first point, facing the first waypoint).
    pub start: Pose2,
}

/// The ten waypoints of the paper's Table 1 (map frame, metres).
pub const PAPER_WAYPOINTS: [(f64, f64); 10] = [
    (0.00, 7.53),
    (-21.35, 7.53),
    (-21.35, 11.53),
    (-24.09, 11.53),
    (-24.09, 19.53),
    (-24.09, 34.53),
    (-24.09, 59.53),
    (-21.59, 59.53),
    (-21.59, 62.53),
    (-21.59, 67.53),
];

/// The paper's course with [`CourseParams::paper`]: start at the origin
/// facing +y, the ten waypoints of Table 1, 2.5 m corridors (2.0 m between
/// opposite turns), door recesses, 0.05 m cells.
pub fn paper_course() -> (OccupancyGrid, WaypointList, Pose2) {
    let c = paper_course_with(CourseParams::paper())
        .expect("the paper parameters build the paper's course");
    (c.grid, c.waypoints, c.start)
}

/// The paper's course with other parameters.
pub fn paper_course_with(params: CourseParams) -> Result<Course, CourseError> {
    let wps: Vec<Point2> = PAPER_WAYPOINTS
        .iter()
        .map(|&(x, y)| Point2::new(x, y))
        .collect();
    build_course(Point2::new(0.0, 0.0), &wps, false, params)
}

/// A small closed loop for tests: start at the origin facing +y, right
/// turns at (0, 6), (8, 6), (8, 0), and the fourth waypoint back at the
/// origin (all four corners, `d: [1, 1]`).
pub fn test_loop_course(params: CourseParams) -> Result<Course, CourseError> {
    let wps = [
        Point2::new(0.0, 6.0),
        Point2::new(8.0, 6.0),
        Point2::new(8.0, 0.0),
        Point2::new(0.0, 0.0),
    ];
    build_course(Point2::new(0.0, 0.0), &wps, true, params)
}

/// An oriented rectangle: along `u` from `-back` to `len + front` measured
/// from `a`, across from `-right` to `left`.
#[derive(Debug, Clone, Copy)]
struct Rect {
    a: Point2,
    u: Point2,
    len: f64,
    back: f64,
    front: f64,
    left: f64,
    right: f64,
}

impl Rect {
    fn contains(&self, p: Point2) -> bool {
        let v = p - self.a;
        let s = v.dot(self.u);
        let n = v.dot(self.u.perp());
        s >= -self.back && s <= self.len + self.front && n >= -self.right && n <= self.left
    }
    /// Bounds `[min_s, max_s, min_t, max_t]` in the frame of the unit
    /// vector `e` (s along `e`, t along its normal), for rectangles aligned
    /// with `e` or its normal.
    fn bounds_in(&self, e: Point2) -> [f64; 4] {
        let mut b = [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for c in self.corners() {
            let (s, t) = (c.dot(e), c.dot(e.perp()));
            b = [b[0].min(s), b[1].max(s), b[2].min(t), b[3].max(t)];
        }
        b
    }
    fn corners(&self) -> [Point2; 4] {
        let n = self.u.perp();
        [
            (-self.back, -self.right),
            (-self.back, self.left),
            (self.len + self.front, -self.right),
            (self.len + self.front, self.left),
        ]
        .map(|(s, t)| self.a + self.u.scale(s) + n.scale(t))
    }
}

/// Turn at a vertex from direction `u` to `v`: +1 left, -1 right.
fn turn_sign(u: Point2, v: Point2, index: usize) -> Result<i8, CourseError> {
    let c = u.cross(v);
    if u.dot(v).abs() > 1e-6 {
        return Err(CourseError::BadGeometry {
            index,
            why: "turns must be right angles (or straight: drop the point or mark it straight)",
        });
    }
    Ok(if c > 0.0 { 1 } else { -1 })
}

/// Builds corridors along `start -> waypoints[0] -> ...` (see the module
/// documentation). Collinear interior waypoints are straight (wall)
/// waypoints; others must be right-angle turns. With `closed`, the last
/// waypoint must equal `start` and the course turns there into the first
/// corridor.
pub fn build_course(
    start: Point2,
    waypoints: &[Point2],
    closed: bool,
    p: CourseParams,
) -> Result<Course, CourseError> {
    check_params(&p)?;
    let (pts, dirs, turns) = course_geometry(start, waypoints, closed)?;
    let rects = corridor_rects(&pts, &dirs, &turns, &p);
    let d = p.wall_distance;
    let recesses = match p.features {
        Some(f) => place_recesses(&pts, &dirs, &turns, &rects, p, f),
        None => Vec::new(),
    };
    let grid = rasterize(&rects, &recesses, p);
    let wps = waypoints
        .iter()
        .enumerate()
        .map(|(k, &w)| Waypoint {
            position: w,
            constraint: if turns[k + 1].is_some() {
                Constraint::Corner { d_x: d, d_y: d }
            } else {
                Constraint::Wall { d }
            },
            wall_yaw: None,
            corner_yaws: None,
        })
        .collect();
    let start_pose = Pose2::new(start.x, start.y, dirs[0].y.atan2(dirs[0].x));
    Ok(Course {
        grid,
        waypoints: WaypointList {
            frame: "map".into(),
            switch_radius: DEFAULT_SWITCH_RADIUS,
            waypoints: wps,
        },
        start: start_pose,
    })
}

/// Checks the course parameters.
fn check_params(p: &CourseParams) -> Result<(), CourseError> {
    let bad = |name, value, why| Err(CourseError::BadParam { name, value, why });
    if !(p.resolution.is_finite() && p.resolution > 0.0) {
        return bad("resolution", p.resolution, "must be > 0");
    }
    if !(p.wall_distance.is_finite() && p.wall_distance > 0.0) {
        return bad("wall_distance", p.wall_distance, "must be > 0");
    }
    if !(p.corridor_width.is_finite() && p.corridor_width >= 2.0 * p.wall_distance) {
        return bad(
            "corridor_width",
            p.corridor_width,
            "must be at least twice the wall distance",
        );
    }
    if let Some(f) = p.features {
        for (name, [lo, hi]) in [
            ("recess_width", f.recess_width),
            ("recess_depth", f.recess_depth),
            ("recess_pitch", f.recess_pitch),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
                return bad(name, lo, "needs 0 < min <= max");
            }
        }
        if f.recess_pitch[0] < f.recess_width[1] {
            return bad(
                "recess_pitch",
                f.recess_pitch[0],
                "must be at least the largest recess width",
            );
        }
        if !(f.waypoint_clearance.is_finite() && f.waypoint_clearance >= 0.0) {
            return bad("waypoint_clearance", f.waypoint_clearance, "must be >= 0");
        }
    }
    for (name, v) in [
        ("start_clearance", p.start_clearance),
        ("end_clearance", p.end_clearance),
        ("wall_thickness", p.wall_thickness),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return bad(name, v, "must be > 0");
        }
    }
    Ok(())
}

/// The course's points (start first), segment directions and the turn at
/// every vertex (Some(+1) left, Some(-1) right, None straight or an open end).
#[allow(clippy::type_complexity)]
fn course_geometry(
    start: Point2,
    waypoints: &[Point2],
    closed: bool,
) -> Result<(Vec<Point2>, Vec<Point2>, Vec<Option<i8>>), CourseError> {
    if waypoints.is_empty() {
        return Err(CourseError::BadGeometry {
            index: 0,
            why: "no waypoints",
        });
    }
    let mut pts = vec![start];
    pts.extend_from_slice(waypoints);
    if closed && pts.last().is_some_and(|l| l.distance(start) > 1e-9) {
        return Err(CourseError::BadGeometry {
            index: pts.len() - 1,
            why: "a closed course must end at the start",
        });
    }
    let nseg = pts.len() - 1;
    let mut dirs = Vec::with_capacity(nseg);
    for i in 0..nseg {
        let d = (pts[i + 1] - pts[i])
            .normalized()
            .ok_or(CourseError::BadGeometry {
                index: i + 1,
                why: "coincides with the previous point",
            })?;
        dirs.push(d);
    }
    // Turn at vertex i (1..=nseg-1 interior; 0 and nseg for closed courses):
    // Some(+1) left, Some(-1) right, None straight or an open end.
    let mut turns: Vec<Option<i8>> = vec![None; pts.len()];
    for (i, turn) in turns.iter_mut().enumerate() {
        let (u, v) = if i == 0 || i == nseg {
            if !closed {
                continue;
            }
            (dirs[nseg - 1], dirs[0])
        } else {
            (dirs[i - 1], dirs[i])
        };
        if u.cross(v).abs() < 1e-6 && u.dot(v) > 0.0 {
            continue; // straight
        }
        *turn = Some(turn_sign(u, v, i)?);
    }
    Ok((pts, dirs, turns))
}

/// One corridor rectangle per segment, walls at the wall distance on the
/// outer side of turns.
fn corridor_rects(
    pts: &[Point2],
    dirs: &[Point2],
    turns: &[Option<i8>],
    p: &CourseParams,
) -> Vec<Rect> {
    let nseg = pts.len() - 1;
    let d = p.wall_distance;
    let far = p.corridor_width - d;
    (0..nseg)
        .map(|i| {
            let (ta, tb) = (turns[i], turns[i + 1]);
            // The turns that bound the straight run this segment belongs to
            // (straight waypoints do not change the corridor).
            let mut a = i;
            while a > 0 && turns[a].is_none() {
                a -= 1;
            }
            let mut b = i + 1;
            while b < nseg && turns[b].is_none() {
                b += 1;
            }
            let (ra, rb) = (turns[a], turns[b]);
            // A left turn puts its outer wall on the right of both corridors.
            let right_outer = ra == Some(1) || rb == Some(1);
            let left_outer = ra == Some(-1) || rb == Some(-1);
            Rect {
                a: pts[i],
                u: dirs[i],
                len: pts[i].distance(pts[i + 1]),
                back: if i == 0 && ta.is_none() {
                    p.start_clearance
                } else if ta.is_some() {
                    d
                } else {
                    0.0
                },
                front: if i + 1 == nseg && tb.is_none() {
                    p.end_clearance
                } else if tb.is_some() {
                    d
                } else {
                    0.0
                },
                left: if left_outer { d } else { far },
                right: if right_outer { d } else { far },
            }
        })
        .collect()
}

/// Door recesses along every straight run (see [`CorridorFeatures`]).
/// A run goes from one turn (or open end) to the next; its segments share
/// the corridor sides. Recess positions are multiples of the resolution from
/// the run's first point and depths multiples of it, so recess walls fall on
/// the same cell boundaries as the corridor walls they are cut into.
fn place_recesses(
    pts: &[Point2],
    dirs: &[Point2],
    turns: &[Option<i8>],
    rects: &[Rect],
    p: CourseParams,
    f: CorridorFeatures,
) -> Vec<Rect> {
    let nseg = dirs.len();
    let res = p.resolution;
    let q = |v: f64| (v / res).round() * res;
    let mut rng = SplitMix(f.seed);
    // Run boundaries: the ends of the point list and every turn.
    let mut bounds: Vec<usize> = (1..nseg).filter(|&i| turns[i].is_some()).collect();
    bounds.insert(0, 0);
    bounds.push(nseg);
    // Frame for the overlap test: every rectangle is aligned with it.
    let e = dirs[0];
    let grow = |b: [f64; 4], m: f64| [b[0] - m, b[1] + m, b[2] - m, b[3] + m];
    let overlaps =
        |a: [f64; 4], b: [f64; 4]| a[0] < b[1] && b[0] < a[1] && a[2] < b[3] && b[2] < a[3];
    let mut out: Vec<(usize, Rect)> = Vec::new();
    let mut left_side = true;
    for (run, w) in bounds.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let (o, u) = (pts[a], dirs[a]);
        let len = o.distance(pts[b]);
        // Every point of the run (waypoints and the start) along the run.
        let stops: Vec<f64> = (a..=b).map(|k| (pts[k] - o).dot(u)).collect();
        let (side_l, side_r) = (rects[a].left, rects[a].right);
        let c = f.waypoint_clearance;
        for gap in stops.windows(2) {
            let (lo, hi) = (gap[0] + c, gap[1] - c);
            let mut s0 = lo + rng.uniform([0.0, f.recess_pitch[1] - f.recess_pitch[0]]);
            loop {
                let width = q(rng.uniform(f.recess_width)).max(res);
                let depth = q(rng.uniform(f.recess_depth)).max(res);
                let start = (s0 / res).ceil() * res;
                if start + width > hi.min(len) + 1e-9 {
                    break;
                }
                // Overlaps the corridor by a cell so no sliver of wall stays.
                let r = if left_side {
                    Rect {
                        a: o + u.scale(start),
                        u,
                        len: width,
                        back: 0.0,
                        front: 0.0,
                        left: side_l + depth,
                        right: -(side_l - res),
                    }
                } else {
                    Rect {
                        a: o + u.scale(start),
                        u,
                        len: width,
                        back: 0.0,
                        front: 0.0,
                        left: -(side_r - res),
                        right: side_r + depth,
                    }
                };
                // Its wall must stay clear of every other corridor and
                // every recess of another run.
                let rb = grow(r.bounds_in(e), p.wall_thickness + res);
                let clash = rects
                    .iter()
                    .enumerate()
                    .filter(|&(i, _)| i < a || i >= b)
                    .map(|(_, x)| x)
                    .chain(out.iter().filter(|(k, _)| *k != run).map(|(_, x)| x))
                    .any(|x| overlaps(rb, x.bounds_in(e)));
                if !clash {
                    out.push((run, r));
                    left_side = !left_side;
                }
                s0 = start + rng.uniform(f.recess_pitch);
            }
        }
    }
    out.into_iter().map(|(_, r)| r).collect()
}

/// Offset in `[0, res)` of the cell boundaries that puts as many of the
/// coordinates `vals` as possible on a boundary (the smallest largest miss).
fn best_offset(vals: &[f64], res: f64) -> f64 {
    let mut best = (f64::INFINITY, 0.0);
    for k in 0..100 {
        let off = res * k as f64 / 100.0;
        let worst = vals
            .iter()
            .map(|v| {
                let r = (v - off).rem_euclid(res);
                r.min(res - r)
            })
            .fold(0.0, f64::max);
        if worst < best.0 - 1e-12 {
            best = (worst, off);
        }
    }
    best.1
}

/// Free: inside a corridor or a recess. The cell boundaries are placed for
/// the corridor walls only (recess walls are on the same boundaries by
/// construction, see [`place_recesses`]).
fn rasterize(rects: &[Rect], recesses: &[Rect], p: CourseParams) -> OccupancyGrid {
    let res = p.resolution;
    let corners: Vec<Point2> = rects.iter().flat_map(|r| r.corners()).collect();
    let offset = (
        best_offset(&corners.iter().map(|c| c.x).collect::<Vec<_>>(), res),
        best_offset(&corners.iter().map(|c| c.y).collect::<Vec<_>>(), res),
    );
    let all: Vec<Rect> = rects.iter().chain(recesses).copied().collect();
    let corners: Vec<Point2> = all.iter().flat_map(|r| r.corners()).collect();
    rasterize_free(&corners, offset, res, p.wall_thickness, |q| {
        all.iter().any(|rect| rect.contains(q))
    })
}

/// A grid covering `extent` (points of the free space's outline) plus the
/// walls: cells whose centre `is_free` are free, cells within
/// `wall_thickness` (Chebyshev) of a free cell occupied, the rest unknown.
/// Cell boundaries fall on `offset` (x, y) modulo the resolution.
pub(crate) fn rasterize_free(
    extent: &[Point2],
    offset: (f64, f64),
    res: f64,
    wall_thickness: f64,
    is_free: impl Fn(Point2) -> bool,
) -> OccupancyGrid {
    let (ox, oy) = offset;
    let xs: Vec<f64> = extent.iter().map(|c| c.x).collect();
    let ys: Vec<f64> = extent.iter().map(|c| c.y).collect();
    let margin = wall_thickness + 2.0 * res;
    let min_x = xs.iter().copied().fold(f64::INFINITY, f64::min) - margin;
    let min_y = ys.iter().copied().fold(f64::INFINITY, f64::min) - margin;
    let max_x = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max) + margin;
    let max_y = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max) + margin;
    // Rounded to a micrometre so the saved YAML stays readable.
    let round = |v: f64| (v * 1e6).round() / 1e6;
    let origin_x = round(((min_x - ox) / res).floor() * res + ox);
    let origin_y = round(((min_y - oy) / res).floor() * res + oy);
    let width = ((max_x - origin_x) / res).ceil() as usize;
    let height = ((max_y - origin_y) / res).ceil() as usize;
    let mut grid = OccupancyGrid::new(
        width,
        height,
        res,
        Pose2::new(origin_x, origin_y, 0.0),
        Cell::Unknown,
    );
    let mut free = vec![false; width * height];
    for r in 0..height {
        for c in 0..width {
            free[r * width + c] = is_free(grid.cell_center(c, r));
        }
    }
    // Occupied: not free, within `k` cells (Chebyshev) of a free cell;
    // separable dilation (rows, then columns).
    let k = (wall_thickness / res).round().max(1.0) as usize;
    let mut near_row = vec![false; width * height];
    for r in 0..height {
        let row = &free[r * width..(r + 1) * width];
        for c in 0..width {
            let lo = c.saturating_sub(k);
            let hi = (c + k + 1).min(width);
            near_row[r * width + c] = row[lo..hi].iter().any(|&f| f);
        }
    }
    for c in 0..width {
        for r in 0..height {
            let i = r * width + c;
            if free[i] {
                grid.cells[i] = Cell::Free;
                continue;
            }
            let lo = r.saturating_sub(k);
            let hi = (r + k + 1).min(height);
            if (lo..hi).any(|rr| near_row[rr * width + c]) {
                grid.cells[i] = Cell::Occupied;
            }
        }
    }
    grid
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_course_has_designed_constraints() {
        let c = paper_course_with(CourseParams::default()).unwrap();
        let kinds: Vec<bool> = c
            .waypoints
            .waypoints
            .iter()
            .map(|w| matches!(w.constraint, Constraint::Corner { .. }))
            .collect();
        assert_eq!(
            kinds,
            [
                true, true, true, true, false, false, true, true, false, false
            ]
        );
        assert!((c.start.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(c.grid.is_free(Point2::new(0.0, 0.0)));
    }

    /// The recesses of a course: free cells of the featured map that are not
    /// free without features.
    fn recess_cells(p: CourseParams) -> (Course, Vec<Point2>) {
        let plain = paper_course_with(CourseParams {
            features: None,
            ..p
        })
        .unwrap();
        let c = paper_course_with(p).unwrap();
        let mut extra = Vec::new();
        for r in 0..c.grid.height {
            for col in 0..c.grid.width {
                let q = c.grid.cell_center(col, r);
                if c.grid.is_free(q) && !plain.grid.is_free(q) {
                    extra.push(q);
                }
            }
        }
        (c, extra)
    }

    #[test]
    fn recesses_are_seeded_and_keep_clear_of_the_waypoints() {
        let p = CourseParams::paper();
        let (c, extra) = recess_cells(p);
        assert!(extra.len() > 1000, "only {} recess cells", extra.len());
        // Deterministic: the same seed, the same map; another seed, another.
        assert_eq!(paper_course_with(p).unwrap(), c);
        let mut other = p;
        other.features.as_mut().unwrap().seed += 1;
        assert_ne!(paper_course_with(other).unwrap().grid, c.grid);
        // The waypoints and the start pose do not change.
        let plain = paper_course_with(CourseParams::default()).unwrap();
        assert_eq!(plain.waypoints, c.waypoints);
        assert_eq!(plain.start, c.start);
        // Every recess cell is at least the clearance along the corridor
        // (and so in Euclidean distance) from every waypoint and the start.
        let clear = p.features.unwrap().waypoint_clearance;
        for w in c.waypoints.waypoints.iter().map(|w| w.position) {
            let min = extra
                .iter()
                .map(|q| q.distance(w))
                .fold(f64::INFINITY, f64::min);
            assert!(min >= clear - p.resolution, "{w:?}: {min}");
        }
        // Recesses are 0.2-0.3 m deep: no free cell farther than that
        // (plus half a cell) from the featureless corridors.
        for q in &extra {
            let near = (-7..=7).any(|i| {
                (-7..=7).any(|j| {
                    let v = Point2::new(i as f64, j as f64).scale(p.resolution);
                    v.norm() <= 0.3 + 0.5 * p.resolution && plain.grid.is_free(*q + v)
                })
            });
            assert!(near, "recess cell {q:?} too deep");
        }
    }

    #[test]
    fn features_are_off_by_default_and_validated() {
        assert_eq!(CourseParams::default().features, None);
        // The test loop builds with features too (its runs are short: at
        // most one recess fits between two corners).
        assert!(test_loop_course(CourseParams::paper()).is_ok());
        let mut bad = CourseParams::paper();
        bad.features.as_mut().unwrap().recess_width = [1.0, 0.9];
        assert!(paper_course_with(bad).is_err());
        let mut bad = CourseParams::paper();
        bad.features.as_mut().unwrap().recess_pitch = [0.5, 5.0];
        assert!(paper_course_with(bad).is_err());
    }

    #[test]
    fn rejects_bad_geometry_and_params() {
        let p = CourseParams::default();
        let diag = [Point2::new(0.0, 5.0), Point2::new(3.0, 9.0)];
        assert!(matches!(
            build_course(Point2::new(0.0, 0.0), &diag, false, p),
            Err(CourseError::BadGeometry { index: 1, .. })
        ));
        let narrow = CourseParams {
            corridor_width: 1.5,
            ..p
        };
        assert!(paper_course_with(narrow).is_err());
        assert!(build_course(Point2::new(0.0, 0.0), &[], false, p).is_err());
    }
}
