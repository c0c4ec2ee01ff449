//! Waypoint files (YAML and CSV) and the constraint a map implies for a waypoint.
//!
//! YAML:
//! ```yaml
//! frame: map                 # optional, must be `map`
//! switch_radius: 0.25        # metres, optional, default 0.25
//! waypoints:
//!   - {x: 0.00, y: 7.53, d: 1.0}          # one wall at 1.0 m
//!   - {x: -21.35, y: 7.53, d: [1.0, 1.0]} # corner: d_x, d_y
//!   - {x: 5.0, y: 2.0}                    # no d: from the map, else none
//!   - {x: 9.0, y: 1.0, d: 1.0, wall_yaw: 1.5708} # the wall's normal points +y
//! ```
//! `wall_yaw` (radians, optional): the map-frame direction of the wall's
//! normal from the wall to the waypoint; with it the fitted wall also
//! measures the robot's heading. A corner takes two, `wall_yaw: [yaw_x,
//! yaw_y]`, the normals of the walls `d_x` and `d_y` are measured from:
//! then its walls may meet at any angle and run in any direction (without
//! them they are taken as roughly perpendicular, `d_x` from the wall whose
//! normal is closer to the map x axis).
//! CSV: one waypoint per line, `x,y[,d[,d2]]`; `#` starts a comment; blank
//! lines and an optional `x,y,...` header line are skipped. `d` alone is a
//! wall, `d,d2` a corner (`d_x`, `d_y`). The format is chosen by the file
//! extension (`.csv` is CSV, anything else YAML).

use crate::{Cell, Constraint, DEFAULT_SWITCH_RADIUS, OccupancyGrid, Waypoint, WaypointList};
use mfnav_geom::Point2;
use serde::Deserialize;
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// How far [`infer_constraint`] looks for walls, metres.
pub const INFER_SEARCH_RADIUS: f64 = 5.0;

/// Why a waypoint file could not be loaded or saved. Every variant names the
/// file; parse errors name the line and the field.
#[derive(Debug, thiserror::Error)]
pub enum WaypointError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The YAML is malformed or a field has a bad value (the message carries
    /// the field path, e.g. `waypoints[2].d`, and the location).
    #[error("{path}:{line}:{column}: {message}")]
    Yaml {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 when unknown).
        line: usize,
        /// 1-based column (0 when unknown).
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A CSV line is malformed.
    #[error("{path}:{line}: field `{field}`: {message}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The field (`x`, `y`, `d`, `d2`, or `line` for the field count).
        field: &'static str,
        /// What is wrong.
        message: String,
    },
    /// `frame` is not `map`.
    #[error("{path}: field `frame`: unsupported frame `{frame}` (only `map`)")]
    BadFrame {
        /// The file.
        path: PathBuf,
        /// The frame found.
        frame: String,
    },
    /// The file holds no waypoint.
    #[error("{path}: no waypoints")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A waypoint cannot be driven to on the map.
    #[error("{path}: waypoint {number} at ({x}, {y}) lies {why}")]
    NotOnMap {
        /// The file.
        path: PathBuf,
        /// 1-based number of the waypoint in the file.
        number: usize,
        /// Its x, metres.
        x: f64,
        /// Its y, metres.
        y: f64,
        /// `inside a wall` or `outside the map`.
        why: &'static str,
    },
}

/// Finite coordinate newtypes whose errors name their field.
macro_rules! finite_field {
    ($name:ident, $field:literal) => {
        #[doc = concat!("The `", $field, "` coordinate: a finite number.")]
        struct $name(f64);
        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let v = f64::deserialize(d)?;
                if v.is_finite() {
                    Ok($name(v))
                } else {
                    Err(de::Error::custom(format!(
                        concat!("field `", $field, "`: {} is not a finite number"),
                        v
                    )))
                }
            }
        }
    };
}
finite_field!(FiniteX, "x");
finite_field!(FiniteY, "y");

/// The switch radius: a finite number > 0.
struct Radius(f64);

impl<'de> Deserialize<'de> for Radius {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = f64::deserialize(d)?;
        if v.is_finite() && v > 0.0 {
            Ok(Radius(v))
        } else {
            Err(de::Error::custom(format!(
                "switch_radius: {v} must be finite and > 0"
            )))
        }
    }
}

/// `d: 1.0` or `d: [dx, dy]`.
struct DSpec(Constraint);

impl<'de> Deserialize<'de> for DSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        fn check<E: de::Error>(v: f64) -> Result<f64, E> {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(E::custom(format!("{v} is not a finite positive distance")))
            }
        }
        impl<'de> Visitor<'de> for V {
            type Value = DSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a distance `d: 1.0` or a corner `d: [d_x, d_y]`")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<DSpec, E> {
                Ok(DSpec(Constraint::Wall { d: check(v)? }))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<DSpec, E> {
                self.visit_f64(v as f64)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<DSpec, E> {
                self.visit_f64(v as f64)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<DSpec, A::Error> {
                let mut vals = Vec::new();
                while let Some(v) = seq.next_element::<f64>()? {
                    vals.push(check::<A::Error>(v)?);
                }
                match vals[..] {
                    [d] => Ok(DSpec(Constraint::Wall { d })),
                    [d_x, d_y] => Ok(DSpec(Constraint::Corner { d_x, d_y })),
                    _ => Err(de::Error::invalid_length(
                        vals.len(),
                        &"one or two distances",
                    )),
                }
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileYaml {
    frame: Option<String>,
    switch_radius: Option<Radius>,
    waypoints: Vec<EntryYaml>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EntryFields {
    x: FiniteX,
    y: FiniteY,
    #[serde(default)]
    d: Option<DSpec>,
    #[serde(default)]
    wall_yaw: Option<YawSpec>,
}

/// One waypoint entry, its `wall_yaw` checked against its `d`.
#[derive(Deserialize)]
#[serde(try_from = "EntryFields")]
struct EntryYaml {
    x: f64,
    y: f64,
    d: Option<Constraint>,
    wall_yaw: Option<f64>,
    corner_yaws: Option<[f64; 2]>,
}

impl TryFrom<EntryFields> for EntryYaml {
    type Error = String;
    fn try_from(e: EntryFields) -> Result<Self, String> {
        let d = e.d.map(|d| d.0);
        let (wall_yaw, corner_yaws) = match (e.wall_yaw.map(|y| y.0), d) {
            (None, _) => (None, None),
            (Some(YawSpecValue::One(y)), Some(Constraint::Corner { .. })) => {
                return Err(format!(
                    "field `wall_yaw`: a corner (`d: [d_x, d_y]`) takes one normal per wall, \
                     `wall_yaw: [yaw_x, yaw_y]`, got the single {y}"
                ));
            }
            (Some(YawSpecValue::One(y)), _) => (Some(y), None),
            (Some(YawSpecValue::Two([a, b])), Some(Constraint::Corner { .. })) => {
                // Parallel (or opposite) normals make no corner: its point
                // could not be solved for.
                if (a - b).sin().abs() < 0.2 {
                    return Err(format!(
                        "field `wall_yaw`: a corner's two walls must meet at an angle, \
                         the normals {a} and {b} are (nearly) parallel"
                    ));
                }
                (None, Some([a, b]))
            }
            (Some(YawSpecValue::Two(_)), _) => {
                return Err("field `wall_yaw`: two normals belong to a corner \
                            (`d: [d_x, d_y]`), this waypoint has one wall or none"
                    .to_owned());
            }
        };
        Ok(EntryYaml {
            x: e.x.0,
            y: e.y.0,
            d,
            wall_yaw,
            corner_yaws,
        })
    }
}

/// A `wall_yaw` value: one angle (a wall) or two (a corner's walls).
enum YawSpecValue {
    One(f64),
    Two([f64; 2]),
}

/// A finite `wall_yaw`, radians, or a list of two.
struct YawSpec(YawSpecValue);

impl<'de> Deserialize<'de> for YawSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            One(f64),
            Many(Vec<f64>),
        }
        let vals = match Raw::deserialize(d).map_err(|_| {
            de::Error::custom("wall_yaw must be an angle in radians or a list of two")
        })? {
            Raw::One(v) => vec![v],
            Raw::Many(v) => v,
        };
        if let Some(v) = vals.iter().find(|v| !v.is_finite()) {
            return Err(de::Error::custom(format!(
                "wall_yaw must be a finite angle in radians, got {v}"
            )));
        }
        let n = mfnav_geom::normalize_angle;
        match vals[..] {
            [a] => Ok(YawSpec(YawSpecValue::One(n(a)))),
            [a, b] => Ok(YawSpec(YawSpecValue::Two([n(a), n(b)]))),
            _ => Err(de::Error::custom(format!(
                "wall_yaw takes one angle (a wall) or two (a corner), got {}",
                vals.len()
            ))),
        }
    }
}

/// A waypoint as read from a file: the constraint is `None` when the file
/// gave no `d`; the wall's normal direction when it gave `wall_yaw` (a
/// corner's two, the last field).
type RawWaypoint = (Point2, Option<Constraint>, Option<f64>, Option<[f64; 2]>);

/// Loads a waypoint file (YAML, or CSV when the extension is `.csv`).
///
/// A waypoint without `d` gets its constraint from `map` when one is given
/// ([`infer_constraint`]), else [`Constraint::None`].
pub fn load_waypoints(
    path: impl AsRef<Path>,
    map: Option<&OccupancyGrid>,
) -> Result<WaypointList, WaypointError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| WaypointError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_waypoints(&text, path, map)
}

/// [`load_waypoints`] on the text of a file (`path` names it in errors and
/// says the format: `.csv`, else YAML).
pub fn parse_waypoints(
    text: &str,
    path: &Path,
    map: Option<&OccupancyGrid>,
) -> Result<WaypointList, WaypointError> {
    let is_csv = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let (frame, switch_radius, raw) = if is_csv {
        (
            "map".to_owned(),
            DEFAULT_SWITCH_RADIUS,
            parse_csv(path, text)?,
        )
    } else {
        parse_yaml(path, text)?
    };
    if raw.is_empty() {
        return Err(WaypointError::Empty {
            path: path.to_owned(),
        });
    }
    let waypoints: Vec<Waypoint> = raw
        .into_iter()
        .map(|(position, c, wall_yaw, corner_yaws)| Waypoint {
            position,
            constraint: c.unwrap_or_else(|| {
                map.map_or(Constraint::None, |m| {
                    infer_constraint(m, position, INFER_SEARCH_RADIUS)
                })
            }),
            wall_yaw,
            corner_yaws,
        })
        .collect();
    if let Some(m) = map {
        check_on_map(path, &waypoints, m)?;
    }
    Ok(WaypointList {
        frame,
        switch_radius,
        waypoints,
    })
}

fn parse_yaml(path: &Path, text: &str) -> Result<(String, f64, Vec<RawWaypoint>), WaypointError> {
    let file: FileYaml = serde_yaml_ng::from_str(text).map_err(|e| {
        let (line, column) = e.location().map_or((0, 0), |l| (l.line(), l.column()));
        WaypointError::Yaml {
            path: path.to_owned(),
            line,
            column,
            message: e.to_string(),
        }
    })?;
    let frame = file.frame.unwrap_or_else(|| "map".to_owned());
    if frame != "map" {
        return Err(WaypointError::BadFrame {
            path: path.to_owned(),
            frame,
        });
    }
    let raw = file
        .waypoints
        .into_iter()
        .map(|e| (Point2::new(e.x, e.y), e.d, e.wall_yaw, e.corner_yaws))
        .collect();
    Ok((
        frame,
        file.switch_radius.map_or(DEFAULT_SWITCH_RADIUS, |r| r.0),
        raw,
    ))
}

fn parse_csv(path: &Path, text: &str) -> Result<Vec<RawWaypoint>, WaypointError> {
    const FIELDS: [&str; 4] = ["x", "y", "d", "d2"];
    let mut out = Vec::new();
    let mut seen_data = false;
    for (i, raw_line) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw_line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if !seen_data && fields.first().is_some_and(|f| f.eq_ignore_ascii_case("x")) {
            // Header line.
            seen_data = true;
            continue;
        }
        seen_data = true;
        let err = |field: &'static str, message: String| WaypointError::Csv {
            path: path.to_owned(),
            line: line_no,
            field,
            message,
        };
        if !(2..=4).contains(&fields.len()) {
            return Err(err(
                "line",
                format!("expected x,y[,d[,d2]], found {} fields", fields.len()),
            ));
        }
        let mut vals = [0.0; 4];
        for (k, f) in fields.iter().enumerate() {
            let name = FIELDS[k];
            let v: f64 = f
                .parse()
                .map_err(|_| err(name, format!("`{f}` is not a number")))?;
            if !v.is_finite() {
                return Err(err(name, format!("`{f}` is not finite")));
            }
            if k >= 2 && v <= 0.0 {
                return Err(err(name, format!("{v} is not a positive distance")));
            }
            vals[k] = v;
        }
        let c = match fields.len() {
            2 => None,
            3 => Some(Constraint::Wall { d: vals[2] }),
            _ => Some(Constraint::Corner {
                d_x: vals[2],
                d_y: vals[3],
            }),
        };
        out.push((Point2::new(vals[0], vals[1]), c, None, None));
    }
    Ok(out)
}

/// Writes `list` as a YAML waypoint file that [`load_waypoints`] reads back
/// exactly (floats are written in their shortest round-trip form).
pub fn save_waypoints_yaml(
    list: &WaypointList,
    path: impl AsRef<Path>,
) -> Result<(), WaypointError> {
    let path = path.as_ref();
    std::fs::write(path, waypoints_yaml_string(list)).map_err(|source| WaypointError::Io {
        path: path.to_owned(),
        source,
    })
}

/// Every waypoint must lie on the map and in a cell that is not a wall (a
/// waypoint in a wall would pull the robot into it, and the feedback would
/// shift the pose by the wall's thickness).
fn check_on_map(
    path: &Path,
    waypoints: &[Waypoint],
    map: &OccupancyGrid,
) -> Result<(), WaypointError> {
    for (i, w) in waypoints.iter().enumerate() {
        let why = match map.cell_of(w.position) {
            None => "outside the map",
            Some((c, r)) if map.get(c, r) == Cell::Occupied => "inside a wall",
            Some(_) => continue,
        };
        return Err(WaypointError::NotOnMap {
            path: path.to_owned(),
            number: i + 1,
            x: w.position.x,
            y: w.position.y,
            why,
        });
    }
    Ok(())
}

/// Consecutive waypoints (1-based number of the second) closer to each
/// other than the switching radius: the second is reached with the first,
/// which is almost always a mistake in the file (a line pasted twice). A
/// course may come back to a place later; only neighbours are reported.
pub fn duplicate_waypoints(list: &WaypointList) -> Vec<usize> {
    list.waypoints
        .windows(2)
        .enumerate()
        .filter(|(_, w)| w[0].position.distance(w[1].position) < list.switch_radius.max(1e-9))
        .map(|(i, _)| i + 2)
        .collect()
}

/// The YAML text [`save_waypoints_yaml`] writes.
pub fn waypoints_yaml_string(list: &WaypointList) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "frame: {}", list.frame);
    let _ = writeln!(s, "switch_radius: {:?}", list.switch_radius);
    let _ = writeln!(s, "waypoints:");
    for w in &list.waypoints {
        let _ = write!(s, "  - {{x: {:?}, y: {:?}", w.position.x, w.position.y);
        match w.constraint {
            Constraint::None => {}
            Constraint::Wall { d } => {
                let _ = write!(s, ", d: {d:?}");
                if let Some(y) = w.wall_yaw {
                    let _ = write!(s, ", wall_yaw: {y:?}");
                }
            }
            Constraint::Corner { d_x, d_y } => {
                let _ = write!(s, ", d: [{d_x:?}, {d_y:?}]");
                if let Some([a, b]) = w.corner_yaws {
                    let _ = write!(s, ", wall_yaw: [{a:?}, {b:?}]");
                }
            }
        }
        s.push_str("}\n");
    }
    s
}

/// The constraint the map implies for a waypoint at `p`.
///
/// The nearest occupied cell within `search_radius` (distance to the closest
/// point of the cell square) gives the first wall at `d1` with direction
/// `n1`. The nearest occupied cell whose direction is within 30 degrees of
/// perpendicular to `n1` gives a second wall at `d2`; if `d2 <= 1.5 d1` the
/// waypoint is a corner (`d_x` for the wall whose direction is closer to the
/// map x axis), otherwise a wall at `d1`. No occupied cell in range (or `p`
/// inside an obstacle or outside the map) gives [`Constraint::None`].
pub fn infer_constraint(map: &OccupancyGrid, p: Point2, search_radius: f64) -> Constraint {
    if !p.is_finite() || !search_radius.is_finite() || map.cell_of(p).is_none() {
        return Constraint::None;
    }
    if map.at(p) == Cell::Occupied {
        return Constraint::None;
    }
    let res = map.resolution;
    let (min, _) = map.bounds();
    let c0 = ((p.x - search_radius - min.x) / res).floor().max(0.0) as usize;
    let r0 = ((p.y - search_radius - min.y) / res).floor().max(0.0) as usize;
    let c1 = (((p.x + search_radius - min.x) / res).ceil() as usize).min(map.width);
    let r1 = (((p.y + search_radius - min.y) / res).ceil() as usize).min(map.height);
    // (distance, unit direction) of every occupied cell in range.
    let mut hits: Vec<(f64, Point2)> = Vec::new();
    for r in r0..r1 {
        for c in c0..c1 {
            if map.get(c, r) != Cell::Occupied {
                continue;
            }
            let lo = Point2::new(min.x + c as f64 * res, min.y + r as f64 * res);
            let q = Point2::new(p.x.clamp(lo.x, lo.x + res), p.y.clamp(lo.y, lo.y + res));
            let v = q - p;
            let dist = v.norm();
            if dist <= search_radius
                && let Some(n) = v.normalized()
            {
                hits.push((dist, n));
            }
        }
    }
    let Some(&(d1, n1)) = hits.iter().min_by(|a, b| a.0.total_cmp(&b.0)) else {
        return Constraint::None;
    };
    let second = hits
        .iter()
        .filter(|(_, n)| n.dot(n1).abs() < 0.5)
        .min_by(|a, b| a.0.total_cmp(&b.0));
    match second {
        Some(&(d2, n2)) if d2 <= 1.5 * d1 => {
            if n1.x.abs() >= n2.x.abs() {
                Constraint::Corner { d_x: d1, d_y: d2 }
            } else {
                Constraint::Corner { d_x: d2, d_y: d1 }
            }
        }
        _ => Constraint::Wall { d: d1 },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mfnav_geom::Pose2;

    fn tmp(name: &str, text: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("mfnav-wp-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn reads_the_documented_yaml() {
        let p = tmp(
            "good.yaml",
            "frame: map\nswitch_radius: 0.3\nwaypoints:\n  - {x: 0.00, y: 7.53, d: 1.0}\n  - {x: -21.35, y: 7.53, d: [1.0, 1.5]}\n  - {x: 5, y: 2}\n",
        );
        let l = load_waypoints(&p, None).unwrap();
        assert_eq!(l.switch_radius, 0.3);
        assert_eq!(l.waypoints.len(), 3);
        assert_eq!(l.waypoints[0].constraint, Constraint::Wall { d: 1.0 });
        assert_eq!(
            l.waypoints[1].constraint,
            Constraint::Corner { d_x: 1.0, d_y: 1.5 }
        );
        assert_eq!(l.waypoints[2].constraint, Constraint::None);
        assert_eq!(l.waypoints[2].position, Point2::new(5.0, 2.0));
        let p = tmp("noradius.yaml", "waypoints:\n  - {x: 1, y: 2}\n");
        assert_eq!(
            load_waypoints(&p, None).unwrap().switch_radius,
            DEFAULT_SWITCH_RADIUS
        );
    }

    #[test]
    fn yaml_round_trip() {
        let list = WaypointList {
            frame: "map".into(),
            switch_radius: 0.25,
            waypoints: vec![
                Waypoint {
                    position: Point2::new(0.1 + 0.2, -21.35),
                    constraint: Constraint::Corner { d_x: 1.0, d_y: 0.7 },
                    wall_yaw: None,
                    corner_yaws: None,
                },
                Waypoint {
                    position: Point2::new(5.0, -2.0),
                    constraint: Constraint::Corner { d_x: 1.1, d_y: 0.9 },
                    wall_yaw: None,
                    corner_yaws: Some([0.35, 2.2]),
                },
                Waypoint {
                    position: Point2::new(6.0, -2.0),
                    constraint: Constraint::Wall { d: 0.9 },
                    wall_yaw: Some(-1.2),
                    corner_yaws: None,
                },
                Waypoint {
                    position: Point2::new(3.0, 4.0),
                    constraint: Constraint::Wall { d: 1.25 },
                    wall_yaw: None,
                    corner_yaws: None,
                },
                Waypoint {
                    position: Point2::new(-1e-3, 1e6),
                    constraint: Constraint::None,
                    wall_yaw: None,
                    corner_yaws: None,
                },
            ],
        };
        let p = tmp("rt.yaml", "");
        save_waypoints_yaml(&list, &p).unwrap();
        assert_eq!(load_waypoints(&p, None).unwrap(), list);
    }

    #[test]
    fn malformed_yaml_names_line_and_field() {
        let cases = [
            ("waypoints:\n  - {x: 1, y: 2}\n  - {x: 1, d: 1.0}\n", 3, "y"),
            ("waypoints:\n  - {x: 1, y: abc}\n", 2, "y"),
            ("waypoints:\n  - {x: 1, y: 2, d: -1.0}\n", 2, "d"),
            ("waypoints:\n  - {x: 1, y: 2, d: [1.0, 2.0, 3.0]}\n", 2, "d"),
            ("waypoints:\n  - {x: 1, y: 2, d: [1.0, 0]}\n", 2, "d"),
            ("waypoints:\n  - {x: 1, y: 2, z: 3}\n", 2, "z"),
            (
                "waypoints:\n  - {x: 1, y: 2, d: 1.0, wall_yaw: [1.0, 2.0]}\n",
                2,
                "wall_yaw",
            ),
            (
                "waypoints:\n  - {x: 1, y: 2, d: [1.0, 1.0], wall_yaw: 1.0}\n",
                2,
                "wall_yaw",
            ),
            (
                "waypoints:\n  - {x: 1, y: 2, d: [1.0, 1.0], wall_yaw: [1, 2, 3]}\n",
                2,
                "wall_yaw",
            ),
            (
                "waypoints:\n  - {x: 1, y: 2, d: 1.0, wall_yaw: .inf}\n",
                2,
                "wall_yaw",
            ),
            (
                "waypoints:\n  - {x: 1, y: 2, d: [1.0, 1.0], wall_yaw: [0.5, 3.64]}\n",
                2,
                "wall_yaw",
            ),
            (
                "switch_radius: 0.0\nwaypoints:\n  - {x: 1, y: 2}\n",
                1,
                "switch_radius",
            ),
            ("waypoints:\n  - {x: .nan, y: 2}\n", 2, "x"),
            ("waypoints: [\n", 2, ""),
            ("frame: map\n", 1, "waypoints"),
            ("waypoint:\n  - {x: 1, y: 2}\n", 1, "waypoint"),
        ];
        for (text, line, field) in cases {
            let p = tmp("bad.yaml", text);
            let e = load_waypoints(&p, None).unwrap_err();
            let msg = e.to_string();
            match &e {
                WaypointError::Yaml { line: l, .. } => assert_eq!(*l, line, "{msg}"),
                other => panic!("{text}: {other:?}"),
            }
            assert!(msg.contains("bad.yaml") && msg.contains(field), "{msg}");
        }
        let p = tmp("frame.yaml", "frame: odom\nwaypoints:\n  - {x: 1, y: 2}\n");
        assert!(matches!(
            load_waypoints(&p, None),
            Err(WaypointError::BadFrame { .. })
        ));
        let p = tmp("empty.yaml", "waypoints: []\n");
        assert!(matches!(
            load_waypoints(&p, None),
            Err(WaypointError::Empty { .. })
        ));
        assert!(matches!(
            load_waypoints("/nonexistent/wp.yaml", None),
            Err(WaypointError::Io { .. })
        ));
    }

    #[test]
    fn csv_reads_and_names_bad_fields() {
        let p = tmp(
            "good.csv",
            "# course\nx,y,d,d2\n0,7.53,1.0,1.0  # corner\n\n1.5, 2.0, 0.8\n3,4\n",
        );
        let l = load_waypoints(&p, None).unwrap();
        assert_eq!(
            l.waypoints.iter().map(|w| w.constraint).collect::<Vec<_>>(),
            vec![
                Constraint::Corner { d_x: 1.0, d_y: 1.0 },
                Constraint::Wall { d: 0.8 },
                Constraint::None
            ]
        );
        let cases = [
            ("1,2\n3\n", 2, "line"),
            ("1,2,3,4,5\n", 1, "line"),
            ("# c\nabc,2\n", 2, "x"),
            ("1,nan\n", 1, "y"),
            ("1,2,-1\n", 1, "d"),
            ("1,2,1,zero\n", 1, "d2"),
            ("1,2,1,\n", 1, "d2"),
        ];
        for (text, line, field) in cases {
            let p = tmp("bad.csv", text);
            match load_waypoints(&p, None).unwrap_err() {
                e @ WaypointError::Csv { .. } => {
                    let WaypointError::Csv {
                        line: l, field: f, ..
                    } = &e
                    else {
                        unreachable!()
                    };
                    assert_eq!((*l, *f), (line, field), "{e}");
                    assert!(e.to_string().contains("bad.csv"));
                }
                other => panic!("{text}: {other:?}"),
            }
        }
        let p = tmp("empty.csv", "# nothing\n");
        assert!(matches!(
            load_waypoints(&p, None),
            Err(WaypointError::Empty { .. })
        ));
    }

    /// An L-shaped corner: walls x = 0 and y = 0 (cells below/left occupied).
    fn corner_map() -> OccupancyGrid {
        let mut g = OccupancyGrid::new(100, 100, 0.05, Pose2::new(-0.5, -0.5, 0.0), Cell::Free);
        for i in 0..100 {
            for k in 0..10 {
                g.set(k, i, Cell::Occupied);
                g.set(i, k, Cell::Occupied);
            }
        }
        g
    }

    #[test]
    fn constraint_is_inferred_from_the_map() {
        let g = corner_map();
        match infer_constraint(&g, Point2::new(1.0, 1.2), 5.0) {
            Constraint::Corner { d_x, d_y } => {
                assert!((d_x - 1.0).abs() < 1e-9 && (d_y - 1.2).abs() < 1e-9)
            }
            c => panic!("{c:?}"),
        }
        match infer_constraint(&g, Point2::new(1.0, 3.0), 5.0) {
            Constraint::Wall { d } => assert!((d - 1.0).abs() < 1e-9),
            c => panic!("{c:?}"),
        }
        assert_eq!(
            infer_constraint(&g, Point2::new(4.0, 4.0), 1.0),
            Constraint::None
        );
        let p = tmp(
            "infer.yaml",
            "waypoints:\n  - {x: 1.0, y: 3.0}\n  - {x: 1.0, y: 3.0, d: 2.0}\n",
        );
        let l = load_waypoints(&p, Some(&g)).unwrap();
        assert!(matches!(l.waypoints[0].constraint, Constraint::Wall { .. }));
        assert_eq!(l.waypoints[1].constraint, Constraint::Wall { d: 2.0 });
    }
}
