//! Corridor loops whose walls run in every direction and meet at oblique
//! corners: the worlds that show whether the waypoint feedback assumes walls
//! along the map axes or right-angle turns.
//!
//! The loop is a convex polygon of `corners` straight corridors of one
//! width, turning left by an angle drawn from `turn_deg` at every corner
//! (the angles sum to one full turn), each side `side_length` long, the
//! whole loop rotated by a seeded angle. Its free space is the band between
//! the polygon offset outwards and inwards by half the corridor width, so
//! both walls of every corridor are straight and meet the next corridor's
//! walls in a mitred, oblique corner.
//!
//! Waypoints are single-wall waypoints (`Constraint::Wall`), spaced about
//! `waypoint_spacing` along every corridor, each `d` (drawn from
//! `wall_distance`) from the outer or the inner wall (drawn), with the
//! wall's direction as `wall_yaw`. A waypoint's foot on its wall keeps
//! `corner_clearance` from the wall's ends, so the nearest wall segment can
//! be fitted, but the other corridor's wall is near the first and last
//! waypoints of every corridor, as on a real course. Every turn has a
//! corner waypoint (`Constraint::Corner` with both walls' normals in
//! `corner_yaws`): `d_x` from the incoming corridor's outer wall and `d_y`
//! from the outgoing one's, the wall ahead of the robot. The start is on the
//! centre line of the first corridor 1.5 m before its first waypoint,
//! facing along it; the course ends at the last waypoint of the last
//! corridor, near the start.

use crate::course::{Course, CourseError, SplitMix, rasterize_free};
use mfnav_geom::{Point2, Pose2};
use mfnav_world::{Constraint, DEFAULT_SWITCH_RADIUS, Waypoint, WaypointList};
use std::f64::consts::TAU;

/// How an oblique loop is built. Lengths in metres, angles in degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObliqueParams {
    /// Seed of every random choice; the same parameters give the same world.
    pub seed: u64,
    /// Corners (= corridors) of the loop, at least 5.
    pub corners: usize,
    /// Range of the left turn at a corner, degrees.
    pub turn_deg: [f64; 2],
    /// Range of a corridor's length along its centre line.
    pub side_length: [f64; 2],
    /// Corridor width.
    pub corridor_width: f64,
    /// Range of a waypoint's distance from its wall.
    pub wall_distance: [f64; 2],
    /// Spacing of the waypoints along a corridor (about).
    pub waypoint_spacing: f64,
    /// Least distance along the wall from a waypoint's foot to the wall's ends.
    pub corner_clearance: f64,
    /// Least clearance from the walls of the straight path between
    /// consecutive waypoints (the generator retries a loop without it).
    pub path_clearance: f64,
    /// Grid resolution.
    pub resolution: f64,
    /// Thickness of the occupied walls.
    pub wall_thickness: f64,
}

impl Default for ObliqueParams {
    fn default() -> Self {
        Self {
            seed: 1,
            corners: 6,
            turn_deg: [40.0, 75.0],
            side_length: [10.0, 22.0],
            corridor_width: 3.0,
            wall_distance: [0.9, 1.3],
            waypoint_spacing: 4.0,
            corner_clearance: 1.0,
            path_clearance: 0.6,
            resolution: 0.05,
            wall_thickness: 0.3,
        }
    }
}

/// Builds the oblique loop of `p` (see the module documentation).
pub fn oblique_loop_course(p: ObliqueParams) -> Result<Course, CourseError> {
    check(&p)?;
    let mut rng = SplitMix(p.seed ^ 0x6f62_6c69_7175_6521);
    let (loop_, walls, waypoints, start) = (0..10_000)
        .find_map(|_| {
            let (loop_, walls) = try_loop(&p, &mut rng)?;
            let waypoints = place_waypoints(&p, &loop_, &walls, &mut rng);
            // On the centre line, 1.5 m before the first waypoint.
            let u0 = heading_vec(loop_.headings[0]);
            let first = waypoints.first()?.position;
            let start = loop_.centre[0] + u0.scale((first - loop_.centre[0]).dot(u0) - 1.5);
            let path: Vec<Point2> = std::iter::once(start)
                .chain(waypoints.iter().map(|w| w.position))
                .collect();
            let clear = path
                .windows(2)
                .all(|s| path_clearance(&walls, s[0], s[1]) >= p.path_clearance);
            clear.then_some((loop_, walls, waypoints, start))
        })
        .ok_or(CourseError::BadGeometry {
            index: 0,
            why: "no loop with these turn and side ranges closes with room for the corridors \
                  and a clear path between its waypoints",
        })?;
    let grid = rasterize_free(
        &walls.outer,
        (0.0, 0.0),
        p.resolution,
        p.wall_thickness,
        |q| inside_convex(&walls.outer, q) && !inside_convex(&walls.inner, q),
    );
    Ok(Course {
        grid,
        waypoints: WaypointList {
            frame: "map".into(),
            switch_radius: DEFAULT_SWITCH_RADIUS,
            waypoints,
        },
        start: Pose2::new(start.x, start.y, loop_.headings[0]),
    })
}

fn check(p: &ObliqueParams) -> Result<(), CourseError> {
    let bad = |name, value, why| Err(CourseError::BadParam { name, value, why });
    if p.corners < 5 {
        return bad("corners", p.corners as f64, "must be at least 5");
    }
    for (name, [lo, hi]) in [
        ("turn_deg", p.turn_deg),
        ("side_length", p.side_length),
        ("wall_distance", p.wall_distance),
    ] {
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
            return bad(name, lo, "needs 0 < min <= max");
        }
    }
    let n = p.corners as f64;
    if n * p.turn_deg[0] > 360.0 || n * p.turn_deg[1] < 360.0 || p.turn_deg[1] >= 180.0 {
        return bad(
            "turn_deg",
            p.turn_deg[0],
            "the corners' turns must be able to sum to 360 degrees, each below 180",
        );
    }
    if !(p.corridor_width.is_finite() && p.corridor_width >= 2.0 * p.wall_distance[1]) {
        return bad(
            "corridor_width",
            p.corridor_width,
            "must be at least twice the largest wall distance",
        );
    }
    for (name, v) in [
        ("waypoint_spacing", p.waypoint_spacing),
        ("resolution", p.resolution),
        ("wall_thickness", p.wall_thickness),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return bad(name, v, "must be > 0");
        }
    }
    for (name, v) in [
        ("corner_clearance", p.corner_clearance),
        ("path_clearance", p.path_clearance),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return bad(name, v, "must be >= 0");
        }
    }
    Ok(())
}

/// The centre polygon: vertex `i` starts corridor `i`, which runs along
/// `headings[i]`; counter-clockwise (every turn is to the left).
struct Loop {
    centre: Vec<Point2>,
    headings: Vec<f64>,
}

fn heading_vec(yaw: f64) -> Point2 {
    Point2::new(yaw.cos(), yaw.sin())
}

/// One random draw of turns and lengths, with its walls; `None` when it
/// does not close within the length range or leaves a corridor too short
/// for its walls.
fn try_loop(p: &ObliqueParams, rng: &mut SplitMix) -> Option<(Loop, Walls)> {
    let n = p.corners;
    let turns = turns_summing_to_full(p, rng)?;
    let rotation = rng.uniform([0.0, TAU]);
    let mut headings = Vec::with_capacity(n);
    let mut yaw = rotation;
    for t in &turns {
        headings.push(yaw);
        yaw += t;
    }
    // Lengths: the first n - 2 drawn, the last two close the loop.
    let mut lengths: Vec<f64> = (0..n - 2).map(|_| rng.uniform(p.side_length)).collect();
    let rest = lengths
        .iter()
        .zip(&headings)
        .fold(Point2::default(), |a, (l, h)| a + heading_vec(*h).scale(*l));
    let (a, b) = (heading_vec(headings[n - 2]), heading_vec(headings[n - 1]));
    let det = a.cross(b);
    if det.abs() < 1e-6 {
        return None;
    }
    // a * la + b * lb = -rest.
    let target = rest.scale(-1.0);
    let la = target.cross(b) / det;
    let lb = a.cross(target) / det;
    let ok = |l: f64| l >= p.side_length[0] && l <= p.side_length[1];
    if !(ok(la) && ok(lb)) {
        return None;
    }
    lengths.extend([la, lb]);
    let mut centre = Vec::with_capacity(n);
    let mut at = Point2::default();
    for (l, h) in lengths.iter().zip(&headings) {
        centre.push(at);
        at = at + heading_vec(*h).scale(*l);
    }
    let half = 0.5 * p.corridor_width;
    let walls = Walls {
        outer: offset_polygon(&centre, &headings, half),
        inner: offset_polygon(&centre, &headings, -half),
    };
    // The inner wall of every corridor must keep room for the waypoints.
    let room = 2.0 * p.corner_clearance + p.waypoint_spacing;
    let fits = (0..n).all(|i| {
        let e = walls.inner[(i + 1) % n] - walls.inner[i];
        e.dot(heading_vec(headings[i])) >= room
    });
    fits.then_some((Loop { centre, headings }, walls))
}

/// `corners` left turns within `turn_deg` summing to 360 degrees, radians.
fn turns_summing_to_full(p: &ObliqueParams, rng: &mut SplitMix) -> Option<Vec<f64>> {
    let [lo, hi] = p.turn_deg;
    let mut t: Vec<f64> = (0..p.corners).map(|_| rng.uniform(p.turn_deg)).collect();
    // Spread the missing (or extra) angle over the turns that can take it.
    for _ in 0..100 {
        let err = 360.0 - t.iter().sum::<f64>();
        if err.abs() < 1e-9 {
            return Some(t.iter().map(|d| d.to_radians()).collect());
        }
        let movable = t
            .iter()
            .filter(|d| if err > 0.0 { **d < hi } else { **d > lo })
            .count();
        if movable == 0 {
            return None;
        }
        let step = err / movable as f64;
        for d in &mut t {
            if (err > 0.0 && *d < hi) || (err < 0.0 && *d > lo) {
                *d = (*d + step).clamp(lo, hi);
            }
        }
    }
    None
}

/// The polygon's vertices moved `offset` to the right of its edges
/// (negative: to the left, i.e. inwards for a counter-clockwise polygon),
/// mitred: vertex `i` is where the moved edges `i - 1` and `i` meet.
fn offset_polygon(centre: &[Point2], headings: &[f64], offset: f64) -> Vec<Point2> {
    let n = centre.len();
    let right = |i: usize| {
        let u = heading_vec(headings[i]);
        Point2::new(u.y, -u.x)
    };
    (0..n)
        .map(|i| {
            let (a, b) = (right((i + n - 1) % n), right(i));
            centre[i] + (a + b).scale(offset / (1.0 + a.dot(b)))
        })
        .collect()
}

/// Whether `q` is inside the counter-clockwise convex polygon `poly`.
fn inside_convex(poly: &[Point2], q: Point2) -> bool {
    let n = poly.len();
    (0..n).all(|i| (poly[(i + 1) % n] - poly[i]).cross(q - poly[i]) >= 0.0)
}

/// Both walls of every corridor: edge `i` of each polygon bounds corridor `i`.
struct Walls {
    outer: Vec<Point2>,
    inner: Vec<Point2>,
}

impl Walls {
    /// Distance from `q` to the nearest wall.
    fn clearance(&self, q: Point2) -> f64 {
        [&self.outer, &self.inner]
            .iter()
            .flat_map(|poly| {
                let n = poly.len();
                (0..n).map(move |i| segment_distance(poly[i], poly[(i + 1) % n], q))
            })
            .fold(f64::INFINITY, f64::min)
    }
}

fn segment_distance(a: Point2, b: Point2, q: Point2) -> f64 {
    let ab = b - a;
    let t = ((q - a).dot(ab) / ab.dot(ab)).clamp(0.0, 1.0);
    q.distance(a + ab.scale(t))
}

/// Single-wall waypoints along every corridor, and a corner waypoint at
/// every turn after the first corridor.
fn place_waypoints(
    p: &ObliqueParams,
    loop_: &Loop,
    walls: &Walls,
    rng: &mut SplitMix,
) -> Vec<Waypoint> {
    let n = p.corners;
    let mut out: Vec<Waypoint> = Vec::new();
    for i in 0..n {
        let u = heading_vec(loop_.headings[i]);
        let left = u.perp();
        let mut along = Vec::new();
        // Both walls of corridor i, as (start, end, normal into the corridor).
        let outer = (walls.outer[i], walls.outer[(i + 1) % n], left);
        let inner = (walls.inner[i], walls.inner[(i + 1) % n], left.scale(-1.0));
        // Foot positions shared by both walls: the overlap of their extents.
        let s0 = outer.0.dot(u).max(inner.0.dot(u)) + p.corner_clearance;
        let s1 = outer.1.dot(u).min(inner.1.dot(u)) - p.corner_clearance;
        let count = ((s1 - s0) / p.waypoint_spacing).floor() as usize + 1;
        let step = if count > 1 {
            (s1 - s0) / (count - 1) as f64
        } else {
            0.0
        };
        for k in 0..count {
            let s = s0 + step * k as f64;
            let (a, _, normal) = if rng.uniform([0.0, 1.0]) < 0.5 {
                outer
            } else {
                inner
            };
            let d = rng.uniform(p.wall_distance);
            // The foot on the wall at `s` along the corridor, then d inwards.
            let foot = a + u.scale(s - a.dot(u));
            let position = foot + normal.scale(d);
            along.push(Waypoint {
                position,
                constraint: Constraint::Wall { d },
                wall_yaw: Some(normal.y.atan2(normal.x)),
                corner_yaws: None,
            });
        }
        if i > 0 {
            out.push(corner_waypoint(p, loop_, walls, i, rng));
        }
        out.extend(along);
    }
    out
}

/// The corner waypoint of the turn into corridor `i`: `d_x` from the outer
/// wall of corridor `i - 1` and `d_y` from the outer wall of corridor `i`
/// (the wall ahead of the incoming robot), with both walls' normals.
fn corner_waypoint(
    p: &ObliqueParams,
    loop_: &Loop,
    walls: &Walls,
    i: usize,
    rng: &mut SplitMix,
) -> Waypoint {
    let n1 = heading_vec(loop_.headings[i - 1]).perp();
    let n2 = heading_vec(loop_.headings[i]).perp();
    let (d_x, d_y) = (rng.uniform(p.wall_distance), rng.uniform(p.wall_distance));
    // n1 . D = n1 . outer[i-1] + d_x and n2 . D = n2 . outer[i] + d_y.
    let (r1, r2) = (
        n1.dot(walls.outer[i - 1]) + d_x,
        n2.dot(walls.outer[i]) + d_y,
    );
    let det = n1.cross(n2);
    let position = Point2::new((r1 * n2.y - r2 * n1.y) / det, (n1.x * r2 - n2.x * r1) / det);
    Waypoint {
        position,
        constraint: Constraint::Corner { d_x, d_y },
        wall_yaw: None,
        corner_yaws: Some([n1.y.atan2(n1.x), n2.y.atan2(n2.x)]),
    }
}

/// Least clearance from the walls along the straight path `a -> b`.
fn path_clearance(walls: &Walls, a: Point2, b: Point2) -> f64 {
    let steps = (a.distance(b) / 0.05).ceil().max(1.0) as usize;
    (0..=steps)
        .map(|k| walls.clearance(a + (b - a).scale(k as f64 / steps as f64)))
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Smallest difference between two directions, radians in `[0, pi]`.
    fn direction_gap(a: f64, b: f64) -> f64 {
        let d = (a - b).rem_euclid(TAU);
        d.min(TAU - d).min(PI)
    }
    use mfnav_world::Cell;

    fn nearest_occupied(
        grid: &mfnav_world::OccupancyGrid,
        q: Point2,
        reach: f64,
    ) -> Option<Point2> {
        let r = (reach / grid.resolution).ceil() as isize;
        let (c0, r0) = grid.cell_of(q)?;
        let mut best: Option<(f64, Point2)> = None;
        for dr in -r..=r {
            for dc in -r..=r {
                let (c, rr) = (c0 as isize + dc, r0 as isize + dr);
                if c < 0 || rr < 0 || c >= grid.width as isize || rr >= grid.height as isize {
                    continue;
                }
                if grid.get(c as usize, rr as usize) != Cell::Occupied {
                    continue;
                }
                let at = grid.cell_center(c as usize, rr as usize);
                let dist = at.distance(q);
                if best.is_none_or(|(b, _)| dist < b) {
                    best = Some((dist, at));
                }
            }
        }
        best.map(|(_, at)| at)
    }

    #[test]
    fn every_waypoint_sits_at_its_distance_from_its_wall_in_the_map() {
        for seed in 1..=5 {
            let p = ObliqueParams {
                seed,
                ..ObliqueParams::default()
            };
            let c = oblique_loop_course(p).unwrap();
            assert!(
                c.grid.is_free(c.start.position()),
                "seed {seed}: start in a wall"
            );
            let first = c.waypoints.waypoints[0].position - c.start.position();
            let ahead = Point2::new(c.start.yaw.cos(), c.start.yaw.sin()).dot(first);
            assert!(
                ahead > 1.0,
                "seed {seed}: first waypoint {ahead:.2} m ahead"
            );
            let (mut wall_count, mut corners) = (0, 0);
            for (k, w) in c.waypoints.waypoints.iter().enumerate() {
                assert!(c.grid.is_free(w.position), "seed {seed} wp {k} not free");
                if let Constraint::Corner { d_x, d_y } = w.constraint {
                    for (yaw, d) in w.corner_yaws.unwrap().into_iter().zip([d_x, d_y]) {
                        let hit = c.grid.raycast(w.position, yaw + PI, 5.0).unwrap();
                        assert!(
                            (hit - d).abs() <= 1.5 * p.resolution,
                            "seed {seed} corner wp {k}: wall at {hit:.3} m behind, d = {d:.3}"
                        );
                    }
                    corners += 1;
                }
                let Constraint::Wall { d } = w.constraint else {
                    continue;
                };
                wall_count += 1;
                assert!((p.wall_distance[0]..=p.wall_distance[1]).contains(&d));
                // The wall is the first occupied cell against the normal, at d
                // (within a cell: free cells are those whose centre is inside).
                let yaw = w.wall_yaw.unwrap();
                let back = yaw + PI;
                let hit = c.grid.raycast(w.position, back, 5.0).unwrap();
                assert!(
                    (hit - d).abs() <= 1.5 * p.resolution,
                    "seed {seed} wp {k}: wall at {hit:.3} m behind, d = {d:.3}"
                );
                // And nothing is nearer than the wall (the corner keeps clear).
                let near = nearest_occupied(&c.grid, w.position, d + 0.2).unwrap();
                assert!(near.distance(w.position) >= d - 2.0 * p.resolution);
            }
            assert!(
                wall_count >= 2 * p.corners,
                "seed {seed}: {wall_count} wall waypoints"
            );
            assert_eq!(
                corners,
                p.corners - 1,
                "seed {seed}: a corner waypoint at every turn"
            );
        }
    }

    #[test]
    fn walls_run_in_many_directions_and_turns_are_oblique() {
        let p = ObliqueParams::default();
        let c = oblique_loop_course(p).unwrap();
        let yaws: Vec<f64> = c
            .waypoints
            .waypoints
            .iter()
            .filter_map(|w| w.wall_yaw)
            .collect();
        // Wall directions modulo the map axes: some far from any axis.
        let off_axis = yaws
            .iter()
            .filter(|y| {
                let m = y.rem_euclid(PI / 2.0);
                m.min(PI / 2.0 - m) > 10f64.to_radians()
            })
            .count();
        assert!(
            off_axis >= yaws.len() / 3,
            "{off_axis} of {} off the axes",
            yaws.len()
        );
        // Consecutive corridors meet at oblique angles: no right angles.
        let mut distinct: Vec<f64> = Vec::new();
        for y in &yaws {
            if distinct.iter().all(|d| direction_gap(*d, *y) > 1e-6) {
                distinct.push(*y);
            }
        }
        assert!(
            distinct.len() >= p.corners,
            "{} wall directions",
            distinct.len()
        );
    }

    #[test]
    fn the_same_seed_gives_the_same_world_and_another_seed_another() {
        let a = oblique_loop_course(ObliqueParams::default()).unwrap();
        let b = oblique_loop_course(ObliqueParams::default()).unwrap();
        assert_eq!(a, b);
        let c = oblique_loop_course(ObliqueParams {
            seed: 2,
            ..ObliqueParams::default()
        })
        .unwrap();
        assert_ne!(a.waypoints, c.waypoints);
    }

    #[test]
    fn impossible_parameters_are_refused_by_name() {
        let e = oblique_loop_course(ObliqueParams {
            turn_deg: [40.0, 50.0],
            ..ObliqueParams::default()
        })
        .unwrap_err();
        assert!(e.to_string().contains("turn_deg"), "{e}");
    }
}
