//! Figures with `plotters`, drawn as SVG (text as SVG `<text>`) and written
//! as SVG or PNG by the path's extension (`mfnav-figure`: the PNG is the
//! same SVG rasterised, 3x, with the system's fonts). Sized for a paper:
//! text stays legible with the figure scaled to one column.
//!
//! - [`plot_figure8`]: the paper's Figure 8, mean error against waypoint
//!   number for Feedback ON and OFF with +-1 standard deviation bands, one
//!   panel for the self-position error (Table 3) and one for the waypoint
//!   error (Table 4), the paper's means dashed when the course has ten waypoints.
//! - [`plot_map`]: the walls of the occupancy grid, the true and believed
//!   paths of one trial per mode, the nominal and the corrected waypoints.

use crate::run::ExperimentReport;
use crate::stats::ModeReport;
use mfnav_trial::TrialResult;
use mfnav_world::{Cell, OccupancyGrid, WaypointList};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The path ends neither in `.svg` nor in `.png`.
    #[error("{0}: unsupported figure format (use .svg or .png)")]
    Format(String),
    /// The figure could not be written (no font for a PNG, I/O).
    #[error(transparent)]
    Figure(mfnav_figure::FigureError),
    /// plotters failed (usually: the file could not be written).
    #[error("drawing {path}: {message}")]
    Draw {
        /// The figure file.
        path: String,
        /// plotters' message.
        message: String,
    },
}

const OFF_COLOR: RGBColor = RGBColor(214, 39, 40);
const ON_COLOR: RGBColor = RGBColor(31, 119, 180);
const WALL_COLOR: RGBColor = RGBColor(90, 90, 90);

fn mode_color(feedback: bool) -> RGBColor {
    if feedback { ON_COLOR } else { OFF_COLOR }
}

impl From<mfnav_figure::FigureError> for PlotError {
    fn from(e: mfnav_figure::FigureError) -> Self {
        match e {
            mfnav_figure::FigureError::Format(p) => PlotError::Format(p),
            other => PlotError::Figure(other),
        }
    }
}

/// Checks that `path` names a figure format (before any work is done).
pub fn check_figure_path(path: &Path) -> Result<(), PlotError> {
    mfnav_figure::format_of(path)?;
    Ok(())
}

/// Font sizes, pixels, for figures about 900 pixels wide: at one column
/// (3.4 inches) the tick labels are 6 pt and the titles 8 pt.
const TITLE_PX: u32 = 28;
const AXIS_PX: u32 = 24;
const TICK_PX: u32 = 21;
const LEGEND_PX: u32 = 21;

/// Draws a figure of `size` pixels with `draw` and writes it to `path`
/// (SVG or PNG by its extension).
fn draw_figure<F>(path: &Path, size: (u32, u32), draw: F) -> Result<(), PlotError>
where
    F: FnOnce(
        &DrawingArea<SVGBackend<'_>, Shift>,
    ) -> Result<
        (),
        DrawingAreaErrorKind<<SVGBackend<'static> as DrawingBackend>::ErrorType>,
    >,
{
    check_figure_path(path)?;
    let err = draw_err(path);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        draw(&root).map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    mfnav_figure::save(path, &svg)?;
    Ok(())
}

fn draw_err(path: &Path) -> impl Fn(&dyn std::fmt::Display) -> PlotError + '_ {
    move |e| PlotError::Draw {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Where a figure path for one kind of figure goes: `out.svg` stays, and
/// `figure_path("out.svg", "map")` is `out-map.svg` (the CLI's `--plot`
/// writes Figure 8 to the path given and the map beside it).
pub fn figure_path(path: &Path, suffix: &str) -> std::path::PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let ext = path
        .extension()
        .map_or_else(|| "svg".to_owned(), |e| e.to_string_lossy().into_owned());
    path.with_file_name(format!("{stem}-{suffix}.{ext}"))
}

type Series = Vec<(f64, f64, f64)>; // waypoint number, mean, std

fn series(r: &ModeReport, loc: bool) -> Series {
    r.per_waypoint
        .iter()
        .filter_map(|s| {
            let (m, sd) = if loc {
                (s.loc_mean_m, s.loc_std_m)
            } else {
                (s.wp_mean_m, s.wp_std_m)
            };
            m.map(|m| (s.index as f64, m, sd.unwrap_or(0.0)))
        })
        .collect()
}

/// Draws Figure 8 of the paper from `report` into `path` (`.svg` or
/// `.png`): a legend strip over two panels with a logarithmic error axis, so
/// the feedback-ON curve (centimetres) stays readable next to OFF (metres).
pub fn plot_figure8(report: &ExperimentReport, path: impl AsRef<Path>) -> Result<(), PlotError> {
    draw_figure(path.as_ref(), (1000, 470), |root| {
        root.fill(&WHITE)?;
        let (legend, panels) = root.split_vertically(46);
        draw_figure8_legend(report, &legend)?;
        for (panel, loc) in panels.split_evenly((1, 2)).iter().zip([true, false]) {
            draw_error_panel(report, panel, loc)?;
        }
        Ok(())
    })
}

/// The legend of Figure 8, one row: each mode's mean (solid, with its band),
/// and the paper's means (dashed) when shown.
fn draw_figure8_legend<DB: DrawingBackend>(
    report: &ExperimentReport,
    area: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let mut entries: Vec<(String, RGBColor, bool)> = Vec::new();
    for r in report.runs.iter() {
        let mode = r.label().to_uppercase();
        entries.push((
            format!("Feedback {mode} (mean ± sd)"),
            mode_color(r.feedback),
            false,
        ));
    }
    if report.compare_with_paper() {
        for r in report.runs.iter() {
            let mode = r.label().to_uppercase();
            entries.push((format!("paper {mode}"), mode_color(r.feedback), true));
        }
    }
    let font = ("sans-serif", LEGEND_PX).into_font();
    let y = 26;
    let mut x = 40;
    for (label, color, dashed) in entries {
        if dashed {
            for k in 0..3 {
                let x0 = x + k * 11;
                area.draw(&PathElement::new(
                    vec![(x0, y), (x0 + 7, y)],
                    color.stroke_width(2),
                ))?;
            }
        } else {
            area.draw(&Rectangle::new(
                [(x, y - 8), (x + 30, y + 8)],
                color.mix(0.18).filled(),
            ))?;
            area.draw(&PathElement::new(
                vec![(x, y), (x + 30, y)],
                color.stroke_width(3),
            ))?;
        }
        area.draw(&Text::new(
            label.clone(),
            (x + 38, y - LEGEND_PX as i32 / 2 - 1),
            font.clone(),
        ))?;
        // Advance by the label's estimated width (about half an em per
        // character in a sans-serif face).
        x += 38 + (label.chars().count() as f64 * 0.52 * LEGEND_PX as f64) as i32 + 26;
    }
    Ok(())
}

/// A tick label of the logarithmic axis: no float noise (0.1, not 0.10000000000000002).
fn log_tick(v: &f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

fn draw_error_panel<DB: DrawingBackend>(
    report: &ExperimentReport,
    area: &DrawingArea<DB, Shift>,
    loc: bool,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let n = report.waypoint_count.max(1);
    let paper = report.compare_with_paper();
    // The axis spans the smallest positive mean (halved) to the largest
    // mean + sd; a zero error is drawn on the floor, 1 mm at the lowest.
    let (mut lo, mut hi) = (f64::MAX, 0.5f64);
    let mut take = |m: f64, top: f64| {
        if m > 0.0 {
            lo = lo.min(m);
        }
        hi = hi.max(top);
    };
    for r in report.runs.iter() {
        for (_, m, s) in series(r, loc) {
            take(m, m + s);
        }
        if paper {
            for w in &report.paper.mode(r.feedback).per_waypoint {
                let m = if loc { w.loc_mean_m } else { w.wp_mean_m };
                take(m, m);
            }
        }
    }
    let floor = if lo == f64::MAX {
        0.01
    } else {
        (lo / 2.0).clamp(1e-3, 0.05)
    };
    let top = hi * 1.5;
    let clamp = move |v: f64| v.clamp(floor, top);
    let title = if loc {
        "Self-position error (Table 3)"
    } else {
        "Waypoint estimation error (Table 4)"
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", TITLE_PX))
        .margin(12)
        .x_label_area_size(52)
        .y_label_area_size(74)
        .build_cartesian_2d(0.5f64..n as f64 + 0.5, (floor..top).log_scale())?;
    chart
        .configure_mesh()
        .light_line_style(TRANSPARENT)
        .bold_line_style(BLACK.mix(0.12))
        .x_desc("waypoint number")
        .y_desc("error [m], log scale")
        .label_style(("sans-serif", TICK_PX))
        .axis_desc_style(("sans-serif", AXIS_PX))
        .x_labels(n.min(20))
        .x_label_formatter(&|x| format!("{}", x.round() as i64))
        .y_label_formatter(&log_tick)
        .draw()?;
    for r in report.runs.iter() {
        let color = mode_color(r.feedback);
        let s = series(r, loc);
        if s.is_empty() {
            continue;
        }
        let mut band: Vec<(f64, f64)> = s.iter().map(|&(x, m, sd)| (x, clamp(m + sd))).collect();
        band.extend(s.iter().rev().map(|&(x, m, sd)| (x, clamp(m - sd))));
        chart.draw_series(std::iter::once(Polygon::new(
            band,
            color.mix(0.18).filled(),
        )))?;
        chart.draw_series(LineSeries::new(
            s.iter().map(|&(x, m, _)| (x, clamp(m))),
            color.stroke_width(3),
        ))?;
        chart.draw_series(
            s.iter()
                .map(|&(x, m, _)| Circle::new((x, clamp(m)), 4, color.filled())),
        )?;
        if paper {
            let p = report.paper.mode(r.feedback);
            let pts: Vec<(f64, f64)> = p
                .per_waypoint
                .iter()
                .map(|w| {
                    let m = if loc { w.loc_mean_m } else { w.wp_mean_m };
                    (w.index as f64, clamp(m))
                })
                .collect();
            chart.draw_series(DashedLineSeries::new(
                pts,
                7,
                5,
                color.mix(0.8).stroke_width(2),
            ))?;
        }
    }
    Ok(())
}

/// Rectangles (map frame: min corner, max corner) covering the occupied
/// cells, merged over blocks of cells so that the longer side of the
/// occupied region has at most `max_blocks` blocks, and over runs along rows.
/// A wall block: lower-left and upper-right corners, metres.
type WallRect = ((f64, f64), (f64, f64));

fn wall_rects(map: &OccupancyGrid, max_blocks: usize) -> Vec<WallRect> {
    let (mut c0, mut c1, mut r0, mut r1) = (usize::MAX, 0, usize::MAX, 0);
    for row in 0..map.height {
        for col in 0..map.width {
            if map.get(col, row) == Cell::Occupied {
                c0 = c0.min(col);
                c1 = c1.max(col);
                r0 = r0.min(row);
                r1 = r1.max(row);
            }
        }
    }
    if c0 == usize::MAX {
        return Vec::new();
    }
    let span = (c1 - c0 + 1).max(r1 - r0 + 1);
    let b = span.div_ceil(max_blocks.max(1)).max(1);
    let (ox, oy, res) = (map.origin.x, map.origin.y, map.resolution);
    let mut rects = Vec::new();
    let mut br = r0;
    while br <= r1 {
        let mut run: Option<usize> = None;
        let mut bc = c0;
        while bc <= c1 + b {
            let occupied = bc <= c1
                && (br..(br + b).min(r1 + 1))
                    .any(|r| (bc..(bc + b).min(c1 + 1)).any(|c| map.get(c, r) == Cell::Occupied));
            match (occupied, run) {
                (true, None) => run = Some(bc),
                (false, Some(start)) => {
                    rects.push((
                        (ox + start as f64 * res, oy + br as f64 * res),
                        (
                            ox + bc.min(c1 + 1) as f64 * res,
                            oy + (br + b).min(r1 + 1) as f64 * res,
                        ),
                    ));
                    run = None;
                }
                _ => {}
            }
            bc += b;
        }
        br += b;
    }
    rects
}

/// Draws the map figure into the SVG file `path`: the walls of `map`, the
/// nominal `waypoints` (numbered from 1), and for each `(label, trial)` its
/// true path (solid), believed path (dashed) and last corrected waypoints
/// (crosses, believed frame). A label starting with "on" or "off" picks the
/// mode's colour.
pub fn plot_map(
    map: &OccupancyGrid,
    waypoints: &WaypointList,
    trials: &[(&str, &TrialResult)],
    path: impl AsRef<Path>,
) -> Result<(), PlotError> {
    let path = path.as_ref();
    check_figure_path(path)?;
    let rects = wall_rects(map, 500);
    let extent = map_extent(map, &rects, waypoints, trials);
    let (x0, y0, x1, y1) = extent;
    // Equal scale on both axes.
    let (extra_w, extra_h) = (110.0, 130.0);
    let mut px = (1000.0 - extra_w) / (x1 - x0);
    if (y1 - y0) * px + extra_h > 1400.0 {
        px = (1400.0 - extra_h) / (y1 - y0);
    }
    let size = (
        ((x1 - x0) * px + extra_w).max(300.0) as u32,
        ((y1 - y0) * px + extra_h).max(200.0) as u32,
    );
    draw_figure(path, size, |root| {
        draw_map(root, &rects, extent, waypoints, trials)
    })
}

/// Walls, waypoints and paths, with a metre of margin.
fn map_extent(
    map: &OccupancyGrid,
    rects: &[WallRect],
    waypoints: &WaypointList,
    trials: &[(&str, &TrialResult)],
) -> (f64, f64, f64, f64) {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    let mut grow = |x: f64, y: f64| {
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x);
        y1 = y1.max(y);
    };
    for &((ax, ay), (bx, by)) in rects {
        grow(ax, ay);
        grow(bx, by);
    }
    for w in &waypoints.waypoints {
        grow(w.position.x, w.position.y);
    }
    for (_, t) in trials {
        for p in &t.trajectory {
            grow(p.truth.x, p.truth.y);
            grow(p.believed.x, p.believed.y);
        }
    }
    if x0 > x1 {
        let (min, max) = map.bounds();
        (x0, y0, x1, y1) = (min.x, min.y, max.x, max.y);
    }
    let margin = 1.0;
    (x0 - margin, y0 - margin, x1 + margin, y1 + margin)
}

type MapChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The map figure on `root`.
fn draw_map<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rects: &[WallRect],
    (x0, y0, x1, y1): (f64, f64, f64, f64),
    waypoints: &WaypointList,
    trials: &[(&str, &TrialResult)],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(root)
        .caption("Map, paths and waypoints", ("sans-serif", TITLE_PX))
        .margin(10)
        .x_label_area_size(52)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .label_style(("sans-serif", TICK_PX))
        .axis_desc_style(("sans-serif", AXIS_PX))
        .draw()?;
    chart
        .draw_series(
            rects
                .iter()
                .map(|&(a, b)| Rectangle::new([a, b], WALL_COLOR.filled())),
        )?
        .label("walls")
        .legend(|(x, y)| Rectangle::new([(x, y - 4), (x + 12, y + 4)], WALL_COLOR.filled()));
    for (label, t) in trials {
        draw_trial(&mut chart, label, t)?;
    }
    chart
        .draw_series(
            waypoints
                .waypoints
                .iter()
                .map(|w| Circle::new((w.position.x, w.position.y), 4, BLACK.stroke_width(2))),
        )?
        .label("nominal waypoints")
        .legend(|(x, y)| Circle::new((x + 6, y), 4, BLACK.stroke_width(2)));
    chart.draw_series(waypoints.waypoints.iter().enumerate().map(|(i, w)| {
        Text::new(
            format!("{}", i + 1),
            (w.position.x + 0.4, w.position.y + 0.4),
            ("sans-serif", TICK_PX),
        )
    }))?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", LEGEND_PX))
        .border_style(BLACK)
        .background_style(WHITE.mix(0.85))
        .draw()?;
    Ok(())
}

/// One trial's true path (solid), believed path (dashed) and corrected
/// waypoints (crosses); a label starting with "on" or "off" picks the
/// mode's colour.
fn draw_trial<DB: DrawingBackend>(
    chart: &mut MapChart<'_, DB>,
    label: &str,
    t: &TrialResult,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let color = if label.to_ascii_lowercase().starts_with("on") {
        ON_COLOR
    } else if label.to_ascii_lowercase().starts_with("off") {
        OFF_COLOR
    } else {
        RGBColor(44, 160, 44)
    };
    let step = (t.trajectory.len() / 3000).max(1);
    let path = |f: fn(&mfnav_trial::TrajectoryPoint) -> (f64, f64)| -> Vec<(f64, f64)> {
        t.trajectory
            .iter()
            .step_by(step)
            .chain(t.trajectory.last())
            .map(f)
            .collect()
    };
    chart
        .draw_series(LineSeries::new(
            path(|p| (p.truth.x, p.truth.y)),
            color.stroke_width(2),
        ))?
        .label(format!("{label}: true path"))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    chart
        .draw_series(DashedLineSeries::new(
            path(|p| (p.believed.x, p.believed.y)),
            5,
            4,
            color.mix(0.7).stroke_width(1),
        ))?
        .label(format!("{label}: believed path"))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 8, y)], color.stroke_width(1)));
    chart
        .draw_series(
            t.corrected_waypoints
                .iter()
                .map(|p| Cross::new((p.x, p.y), 5, color.stroke_width(2))),
        )?
        .label(format!("{label}: corrected waypoints"))
        .legend(move |(x, y)| Cross::new((x + 6, y), 4, color.stroke_width(2)));
    Ok(())
}

/// Draws both figures of `report`: Figure 8 to `path` and the map with the
/// first trial of each mode to [`figure_path`]`(path, "map")`. Returns the
/// paths written.
pub fn plot_report(
    report: &ExperimentReport,
    map: &OccupancyGrid,
    waypoints: &WaypointList,
    path: impl AsRef<Path>,
) -> Result<Vec<std::path::PathBuf>, PlotError> {
    let path = path.as_ref();
    check_figure_path(path)?;
    plot_figure8(report, path)?;
    let labels: Vec<(String, &TrialResult)> = report
        .runs
        .iter()
        .filter_map(|r| {
            r.first_trial()
                .map(|t| (format!("{}, trial 1", r.label()), t))
        })
        .collect();
    let trials: Vec<(&str, &TrialResult)> = labels.iter().map(|(l, t)| (l.as_str(), *t)).collect();
    let map_path = figure_path(path, "map");
    plot_map(map, waypoints, &trials, &map_path)?;
    Ok(vec![path.to_owned(), map_path])
}
