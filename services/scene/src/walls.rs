//! Which way the wall of each waypoint lies, for drawing it.

use mfnav_geom::Point2;
use mfnav_world::{Constraint, MapError, OccupancyGrid, WaypointError, WaypointList};
use std::path::Path;

/// What a scene is drawn from, loaded from the stack's files: the map (when
/// given) and the wall normals of the course (when a waypoint file is
/// given; from the file, else from the map).
#[derive(Debug, Clone, Default)]
pub struct SceneFiles {
    /// The map, drawn as a grid.
    pub map: Option<OccupancyGrid>,
    /// The walls of the waypoints.
    pub hints: WallHints,
}

/// A map or waypoint file of a scene could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum SceneFilesError {
    /// The map (the message names the file).
    #[error("map: {0}")]
    Map(#[from] MapError),
    /// The waypoint file (the message names the file).
    #[error("waypoints: {0}")]
    Waypoints(#[from] WaypointError),
}

impl SceneFiles {
    /// Loads the map and the waypoint file given (waypoints without a
    /// distance take their constraint from the map, as the estimator reads
    /// them).
    pub fn load(map: Option<&Path>, waypoints: Option<&Path>) -> Result<Self, SceneFilesError> {
        let map = map.map(mfnav_world::load_map).transpose()?;
        let hints = match waypoints {
            Some(p) => wall_hints(&mfnav_world::load_waypoints(p, map.as_ref())?, map.as_ref()),
            None => WallHints::default(),
        };
        Ok(Self { map, hints })
    }
}

/// Per waypoint, the map-frame normals (from the wall to the waypoint,
/// radians) of the walls its constraint measures, in the order of its
/// distances (`d_x`, then `d_y`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WallHints {
    normals: Vec<Vec<f64>>,
}

impl WallHints {
    /// The normals of waypoint `i` (empty when unknown).
    pub fn normals(&self, i: usize) -> &[f64] {
        self.normals.get(i).map(Vec::as_slice).unwrap_or(&[])
    }
}

/// Directions searched in the map, per full turn.
const SEARCH_STEPS: usize = 180;
/// How far a wall found in the map may be from the file's distance, metres.
const SEARCH_TOLERANCE: f64 = 0.3;

/// The wall normals of a course: from the waypoint file's `wall_yaw` where
/// it has one, else from the map (the direction from the waypoint in which
/// the first wall is closest to the constraint's distance; a corner's
/// `d_x` wall is looked for within 45 degrees of the x axis, its `d_y` wall
/// of the y axis, as the constraint defines them), else none.
pub fn wall_hints(list: &WaypointList, map: Option<&OccupancyGrid>) -> WallHints {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    let normals = list
        .waypoints
        .iter()
        .map(|w| match (w.constraint, w.wall_yaw, w.corner_yaws) {
            (Constraint::Wall { .. }, Some(yaw), _) => vec![yaw],
            (Constraint::Corner { .. }, _, Some([a, b])) => vec![a, b],
            (Constraint::Wall { d }, None, _) => map
                .and_then(|m| find_normal(m, w.position, d, |_| true))
                .into_iter()
                .collect(),
            (Constraint::Corner { d_x, d_y }, _, None) => {
                let near = |axis: f64| {
                    move |a: f64| {
                        let off = (a - axis).rem_euclid(PI);
                        off <= FRAC_PI_4 || off >= PI - FRAC_PI_4
                    }
                };
                let found = map.and_then(|m| {
                    Some(vec![
                        find_normal(m, w.position, d_x, near(0.0))?,
                        find_normal(m, w.position, d_y, near(FRAC_PI_2))?,
                    ])
                });
                found.unwrap_or_default()
            }
            _ => Vec::new(),
        })
        .collect();
    WallHints { normals }
}

/// The normal of the wall `d` metres from `p` in a direction `allowed`, by
/// ray casting: the direction whose hit is nearest to `d` (within the
/// tolerance), turned around.
fn find_normal(
    map: &OccupancyGrid,
    p: Point2,
    d: f64,
    allowed: impl Fn(f64) -> bool,
) -> Option<f64> {
    let mut best: Option<(f64, f64)> = None;
    for k in 0..SEARCH_STEPS {
        let a = k as f64 * std::f64::consts::TAU / SEARCH_STEPS as f64;
        if !allowed(a) {
            continue;
        }
        let Some(r) = map.raycast(p, a, d + 2.0 * SEARCH_TOLERANCE) else {
            continue;
        };
        let err = (r - d).abs();
        if err <= SEARCH_TOLERANCE && best.is_none_or(|(e, _)| err < e) {
            best = Some((err, a));
        }
    }
    best.map(|(_, a)| a + std::f64::consts::PI)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mfnav_geom::Pose2;
    use mfnav_world::{Cell, Waypoint};

    /// A 10 x 10 m room with walls on its four sides.
    fn room() -> OccupancyGrid {
        let mut m = OccupancyGrid::new(100, 100, 0.1, Pose2::default(), Cell::Free);
        for i in 0..100 {
            m.set(i, 0, Cell::Occupied);
            m.set(i, 99, Cell::Occupied);
            m.set(0, i, Cell::Occupied);
            m.set(99, i, Cell::Occupied);
        }
        m
    }

    fn list(waypoints: Vec<Waypoint>) -> WaypointList {
        WaypointList {
            frame: "map".into(),
            switch_radius: 0.5,
            waypoints,
        }
    }

    #[test]
    fn normals_come_from_the_file_then_the_map() {
        let map = room();
        let mut from_file = Waypoint::new(Point2::new(5.0, 1.0), Constraint::Wall { d: 0.9 });
        from_file.wall_yaw = Some(1.0);
        let wall = Waypoint::new(Point2::new(5.0, 1.0), Constraint::Wall { d: 0.9 });
        let corner = Waypoint::new(
            Point2::new(8.9, 1.0),
            Constraint::Corner { d_x: 0.9, d_y: 0.9 },
        );
        let free = Waypoint::new(Point2::new(5.0, 5.0), Constraint::None);
        let hints = wall_hints(&list(vec![from_file, wall, corner, free]), Some(&map));
        assert_eq!(hints.normals(0), &[1.0]);
        // The wall below: the normal points up (+y).
        let up = hints.normals(1)[0];
        assert!((up.sin() - 1.0).abs() < 0.01, "{up}");
        // The corner's x wall is to its right (normal -x), its y wall below (+y).
        let c = hints.normals(2);
        assert!((c[0].cos() + 1.0).abs() < 0.01, "{c:?}");
        assert!((c[1].sin() - 1.0).abs() < 0.01, "{c:?}");
        assert!(hints.normals(3).is_empty());
        assert!(hints.normals(99).is_empty());
        // Without a map, only the file's normals.
        let without = wall_hints(&list(vec![wall]), None);
        assert!(without.normals(0).is_empty());
    }
}
