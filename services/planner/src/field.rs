//! The artificial potential field (Khatib 1986), in the `base_link` frame.
//!
//! O. Khatib, "Real-Time Obstacle Avoidance for Manipulators and Mobile
//! Robots", The International Journal of Robotics Research 5(1), 1986,
//! pp. 90-98. Forces are expressed as velocities (m/s): the planner steers
//! along the total force and uses its magnitude as the desired speed.
//!
//! - Attraction: quadratic potential `U = k d^2 / 2` near the goal (force
//!   `k d`, so the robot slows down on arrival) and conic `U = k d* d` beyond
//!   `d*` (force of constant magnitude `k d*`, so it does not grow without
//!   bound far away), continuous at `d = d*`.
//! - Repulsion (Khatib's FIRAS function): `U = eta/2 (1/rho - 1/rho0)^2` for
//!   `rho < rho0`, zero beyond, where `rho` is the distance from an obstacle
//!   point to the robot's footprint rectangle (not to a reference point). The
//!   force `eta (1/rho - 1/rho0) / rho^2` pushes the footprint along the
//!   direction from the obstacle to the footprint's nearest point.

use crate::params::{Footprint, PlannerParams};
use mfnav_geom::Point2;

/// Attractive force towards `goal` (given in `base_link`), m/s.
///
/// Magnitude `k d` for `d <= d*` and `k d*` beyond; points at the goal.
pub fn attraction(params: &PlannerParams, goal: Point2) -> Point2 {
    let d = goal.norm();
    let k = params.attraction_gain;
    let d_star = params.attraction_conic_distance;
    if d <= d_star {
        goal.scale(k)
    } else {
        goal.scale(k * d_star / d)
    }
}

/// Repulsive force of one obstacle point `p` (`base_link`) on the footprint.
///
/// Zero at or beyond the influence distance. A point inside the footprint
/// (a collision) pushes from the point towards the footprint centre with the
/// force of `min_obstacle_distance`.
pub fn point_repulsion(params: &PlannerParams, p: Point2) -> Point2 {
    let fp = &params.footprint;
    let rho0 = params.influence_distance;
    let rho_true = fp.distance_to(p);
    if rho_true >= rho0 {
        return Point2::default();
    }
    let rho = rho_true.max(params.min_obstacle_distance);
    let magnitude = params.repulsion_gain * (1.0 / rho - 1.0 / rho0) / (rho * rho);
    let dir = if rho_true > 0.0 {
        (fp.nearest_point(p) - p).normalized()
    } else {
        (fp.center() - p).normalized()
    };
    match dir {
        Some(u) => u.scale(magnitude),
        None => Point2::default(),
    }
}

/// Index of the angular sector (around the footprint centre) of `p`.
fn sector_of(footprint: &Footprint, sectors: usize, p: Point2) -> usize {
    let q = p - footprint.center();
    let a = q.y.atan2(q.x); // (-pi, pi]
    let t = (a + std::f64::consts::PI) / std::f64::consts::TAU; // [0, 1]
    ((t * sectors as f64) as usize).min(sectors - 1)
}

/// Total repulsive force of a set of obstacle points (`base_link`), m/s.
///
/// The points are binned into `repulsion_sectors` angular sectors around the
/// footprint centre and only the point nearest to the footprint in each
/// sector repels, so a dense scan of a near wall does not outweigh a sparse
/// one. Points that are not finite are ignored here (the planner rejects
/// them before).
pub fn repulsion(params: &PlannerParams, obstacles: &[Point2]) -> Point2 {
    const MAX_STACK_SECTORS: usize = 360;
    let sectors = params.repulsion_sectors.max(1);
    let mut stack = [(f64::INFINITY, Point2::default()); MAX_STACK_SECTORS];
    let mut heap = Vec::new();
    let nearest: &mut [(f64, Point2)] = if sectors <= MAX_STACK_SECTORS {
        &mut stack[..sectors]
    } else {
        heap.resize(sectors, (f64::INFINITY, Point2::default()));
        &mut heap
    };
    let fp = &params.footprint;
    for &p in obstacles {
        if !p.is_finite() {
            continue;
        }
        let d = fp.distance_to(p);
        if d >= params.influence_distance {
            continue;
        }
        let s = sector_of(fp, sectors, p);
        if d < nearest[s].0 {
            nearest[s] = (d, p);
        }
    }
    nearest
        .iter()
        .filter(|(d, _)| d.is_finite())
        .fold(Point2::default(), |acc, &(_, p)| {
            acc + point_repulsion(params, p)
        })
}

/// Smallest distance from any obstacle point to the footprint, m;
/// `None` without (finite) points.
pub fn min_clearance(footprint: &Footprint, obstacles: &[Point2]) -> Option<f64> {
    obstacles
        .iter()
        .filter(|p| p.is_finite())
        .map(|&p| footprint.distance_to(p))
        .min_by(f64::total_cmp)
}

/// Free distance in front of (`forward = true`) or behind the footprint,
/// inside a corridor as wide as the footprint plus `lateral_margin` on each
/// side, m. Points inside the footprint give zero; infinity when nothing is
/// in the corridor.
pub fn clearance_in_direction(
    footprint: &Footprint,
    lateral_margin: f64,
    obstacles: &[Point2],
    forward: bool,
) -> f64 {
    let (hx, hy) = footprint.half_extents();
    let c = footprint.center();
    let mut best = f64::INFINITY;
    for &p in obstacles {
        if !p.is_finite() {
            continue;
        }
        let q = p - c;
        if q.y.abs() > hy + lateral_margin {
            continue;
        }
        let ahead = if forward { q.x } else { -q.x };
        let gap = if ahead > hx {
            ahead - hx
        } else if ahead >= -hx && q.y.abs() <= hy {
            0.0 // inside the footprint: touching
        } else {
            continue;
        };
        best = best.min(gap);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic points on a grid around the footprint.
    fn grid_points() -> Vec<Point2> {
        let mut v = Vec::new();
        for i in -60..=60 {
            for j in -40..=40 {
                v.push(Point2::new(
                    i as f64 * 0.021 + 0.003,
                    j as f64 * 0.019 - 0.002,
                ));
            }
        }
        v
    }

    #[test]
    fn repulsion_points_away_from_each_obstacle_and_vanishes_beyond_influence() {
        let params = PlannerParams::default();
        let fp = params.footprint;
        let (mut inside_influence, mut outside) = (0, 0);
        for p in grid_points() {
            let f = point_repulsion(&params, p);
            let rho = fp.distance_to(p);
            assert!(f.is_finite());
            if rho >= params.influence_distance {
                assert_eq!(f, Point2::default(), "force beyond influence at {p:?}");
                outside += 1;
                continue;
            }
            if rho == 0.0 {
                continue; // collision: covered by its own test
            }
            inside_influence += 1;
            assert!(f.norm() > 0.0, "no force at {p:?} (rho {rho})");
            // The force points from the obstacle to the footprint ...
            let away = fp.nearest_point(p) - p;
            assert!(f.dot(away) > 0.0, "force {f:?} not away from {p:?}");
            // ... and moving the footprint a little along it increases the
            // distance to the obstacle.
            let step = f.normalized().unwrap().scale(1e-4);
            let moved = fp.distance_to(p - step);
            assert!(moved > rho, "moving along {f:?} brings {p:?} closer");
        }
        assert!(inside_influence > 1000 && outside > 1000);
    }

    #[test]
    fn repulsion_grows_as_the_obstacle_comes_closer() {
        let params = PlannerParams::default();
        let front = params.footprint.length / 2.0;
        let mut last = 0.0;
        for k in (1..60).rev() {
            let p = Point2::new(front + k as f64 * 0.01, 0.1);
            let f = point_repulsion(&params, p).norm();
            assert!(f > last, "force not increasing at {k}");
            last = f;
        }
    }

    #[test]
    fn a_point_inside_the_footprint_pushes_it_away_from_the_point() {
        let params = PlannerParams::default();
        let p = Point2::new(0.4, 0.1);
        let f = point_repulsion(&params, p);
        assert!(f.x < 0.0 && f.y < 0.0 && f.is_finite());
    }

    #[test]
    fn total_repulsion_vanishes_beyond_influence_and_points_away_from_a_wall() {
        let params = PlannerParams::default();
        // A dense wall 1 m to the left (0.68 m from the footprint): no force.
        let far: Vec<_> = (0..500)
            .map(|i| Point2::new(-3.0 + i as f64 * 0.012, 1.0))
            .collect();
        assert_eq!(repulsion(&params, &far), Point2::default());
        // A wall 0.3 m to the left of the footprint pushes right.
        let near: Vec<_> = (0..500)
            .map(|i| Point2::new(-3.0 + i as f64 * 0.012, 0.32 + 0.3))
            .collect();
        let f = repulsion(&params, &near);
        assert!(f.y < 0.0 && f.x.abs() < 1e-9 * f.y.abs().max(1.0) + 1e-3);
    }

    #[test]
    fn repulsion_does_not_depend_on_point_density() {
        let params = PlannerParams::default();
        let wall = |n: usize| -> Vec<Point2> {
            (0..n)
                .map(|i| Point2::new(0.9, -2.0 + 4.0 * i as f64 / (n - 1) as f64))
                .collect()
        };
        let sparse = repulsion(&params, &wall(400));
        let dense = repulsion(&params, &wall(4000));
        assert!((sparse - dense).norm() < 0.05 * dense.norm());
    }

    #[test]
    fn attraction_is_quadratic_near_and_conic_far() {
        let params = PlannerParams::default();
        let k = params.attraction_gain;
        let d_star = params.attraction_conic_distance;
        for i in 1..200 {
            let d = i as f64 * 0.1;
            let g = Point2::new(d * 0.6, -d * 0.8);
            let f = attraction(&params, g);
            let expected = if d <= d_star { k * d } else { k * d_star };
            assert!((f.norm() - expected).abs() < 1e-9);
            assert!(f.normalized().unwrap().dot(g.normalized().unwrap()) > 1.0 - 1e-12);
        }
        assert_eq!(attraction(&params, Point2::default()), Point2::default());
    }

    #[test]
    fn clearance_sees_only_the_driving_corridor() {
        let fp = Footprint::default();
        let pts = [
            Point2::new(1.0, 0.0),  // ahead, 0.435 from the front
            Point2::new(0.7, 0.9),  // ahead but outside the corridor
            Point2::new(-0.9, 0.2), // behind, 0.335 from the back
        ];
        assert!((clearance_in_direction(&fp, 0.05, &pts, true) - 0.435).abs() < 1e-12);
        assert!((clearance_in_direction(&fp, 0.05, &pts, false) - 0.335).abs() < 1e-12);
        assert_eq!(clearance_in_direction(&fp, 0.05, &[], true), f64::INFINITY);
        assert_eq!(
            clearance_in_direction(&fp, 0.05, &[Point2::new(0.1, 0.1)], true),
            0.0
        );
    }
}
