//! The report as tables laid out like the paper's Tables 3 and 4 (waypoints
//! down, Feedback OFF and ON across), with the paper's own figures beside
//! the measured ones when the course has the paper's ten waypoints.

use crate::paper::{PaperFigures, PaperMode};
use crate::run::ExperimentReport;
use crate::stats::{ModeReport, WaypointStats};
use std::fmt::Write as _;

/// One table: a row-label column, then groups of columns.
struct Grid {
    title: String,
    corner: String,
    groups: Vec<(String, Vec<&'static str>)>,
    rows: Vec<(String, Vec<String>)>,
}

#[derive(Clone, Copy)]
enum Metric {
    Loc,
    Wp,
}

fn num(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_owned(), |x| format!("{x:.2}"))
}

fn width(s: &str) -> usize {
    s.chars().count()
}

fn stat(s: &WaypointStats, m: Metric) -> (Option<f64>, Option<f64>) {
    match m {
        Metric::Loc => (s.loc_mean_m, s.loc_std_m),
        Metric::Wp => (s.wp_mean_m, s.wp_std_m),
    }
}

fn averages(r: &ModeReport, m: Metric) -> (Option<f64>, Option<f64>, Option<f64>) {
    match m {
        Metric::Loc => (
            r.loc_error_mean_m,
            r.loc_error_std_m,
            r.loc_error_std_across_waypoints_m,
        ),
        Metric::Wp => (
            r.wp_error_mean_m,
            r.wp_error_std_m,
            r.wp_error_std_across_waypoints_m,
        ),
    }
}

fn paper_row(p: &PaperMode, i: usize, m: Metric) -> (f64, f64) {
    let w = &p.per_waypoint[i];
    match m {
        Metric::Loc => (w.loc_mean_m, w.loc_std_m),
        Metric::Wp => (w.wp_mean_m, w.wp_std_m),
    }
}

fn paper_averages(p: &PaperMode, m: Metric) -> (f64, f64, f64) {
    match m {
        Metric::Loc => (
            p.loc_error_mean_m,
            p.loc_error_mean_of_std_m,
            p.loc_error_std_m,
        ),
        Metric::Wp => (
            p.wp_error_mean_m,
            p.wp_error_mean_of_std_m,
            p.wp_error_std_m,
        ),
    }
}

fn mode_name(feedback: bool) -> &'static str {
    if feedback {
        "Feedback ON"
    } else {
        "Feedback OFF"
    }
}

fn error_grid(report: &ExperimentReport, m: Metric) -> Grid {
    let paper: Option<&PaperFigures> = report.compare_with_paper().then_some(&report.paper);
    let mut groups = Vec::new();
    for r in report.runs.iter() {
        groups.push((mode_name(r.feedback).to_owned(), vec!["n", "μ", "σ"]));
        if paper.is_some() {
            groups.push((
                format!("paper {}", r.label().to_uppercase()),
                vec!["μ", "σ"],
            ));
        }
    }
    let mut rows = Vec::new();
    for i in 0..report.waypoint_count {
        let mut cells = Vec::new();
        for r in report.runs.iter() {
            let s = &r.per_waypoint[i];
            let (mu, sigma) = stat(s, m);
            cells.extend([s.samples.to_string(), num(mu), num(sigma)]);
            if let Some(p) = paper {
                let (pm, ps) = paper_row(p.mode(r.feedback), i, m);
                cells.extend([num(Some(pm)), num(Some(ps))]);
            }
        }
        rows.push(((i + 1).to_string(), cells));
    }
    let mut avg = Vec::new();
    let mut spread = Vec::new();
    for r in report.runs.iter() {
        let (mu, sigma, across) = averages(r, m);
        avg.extend([String::new(), num(mu), num(sigma)]);
        spread.extend([String::new(), String::new(), num(across)]);
        if let Some(p) = paper {
            let (pm, ps, pa) = paper_averages(p.mode(r.feedback), m);
            avg.extend([num(Some(pm)), num(Some(ps))]);
            spread.extend([String::new(), num(Some(pa))]);
        }
    }
    rows.push(("Average".to_owned(), avg));
    rows.push(("σ of the μ".to_owned(), spread));
    let title = match m {
        Metric::Loc => "Table 3: Localization errors [m]",
        Metric::Wp => "Table 4: Waypoint estimation errors [m]",
    };
    Grid {
        title: title.to_owned(),
        corner: "Waypoint No.".to_owned(),
        groups,
        rows,
    }
}

fn summary_grid(report: &ExperimentReport) -> Grid {
    let compare = report.compare_with_paper();
    let mut groups = Vec::new();
    let mut finished = Vec::new();
    let mut failures = Vec::new();
    let mut minima = Vec::new();
    let mut wall = Vec::new();
    for r in report.runs.iter() {
        groups.push((mode_name(r.feedback).to_owned(), vec![""]));
        finished.push(format!("{} / {}", r.finished, r.trials));
        failures.push(if r.failures.is_empty() {
            "none".to_owned()
        } else {
            r.failures
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        });
        minima.push(
            r.results
                .iter()
                .map(|t| t.local_minima)
                .sum::<u64>()
                .to_string(),
        );
        wall.push(format!("{:.1}", r.wall_time_s));
        if compare {
            let p = report.paper.mode(r.feedback);
            groups.push((format!("paper {}", r.label().to_uppercase()), vec![""]));
            finished.push(format!("{} / {}", p.finished, p.trials));
            failures.push(format!("{}", p.trials - p.finished));
            minima.push(String::new());
            wall.push(String::new());
        }
    }
    Grid {
        title: format!(
            "Runs: {} trials per mode, seed {}, {} waypoints",
            report.trials, report.seed, report.waypoint_count
        ),
        corner: String::new(),
        groups,
        rows: vec![
            ("finished".to_owned(), finished),
            ("failures".to_owned(), failures),
            ("local minima".to_owned(), minima),
            ("wall time [s]".to_owned(), wall),
        ],
    }
}

impl Grid {
    fn text(&self) -> String {
        let ncols: usize = self.groups.iter().map(|g| g.1.len()).sum();
        let mut widths = vec![0usize; ncols];
        let mut c = 0;
        for (_, cols) in &self.groups {
            for name in cols {
                widths[c] = width(name);
                c += 1;
            }
        }
        for (_, cells) in &self.rows {
            for (w, cell) in widths.iter_mut().zip(cells) {
                *w = (*w).max(width(cell));
            }
        }
        // Widen a group's last column when its label is longer than its columns.
        let mut c = 0;
        for (label, cols) in &self.groups {
            let span: usize =
                widths[c..c + cols.len()].iter().sum::<usize>() + 2 * (cols.len() - 1);
            if width(label) > span {
                widths[c + cols.len() - 1] += width(label) - span;
            }
            c += cols.len();
        }
        let label_w = self
            .rows
            .iter()
            .map(|r| width(&r.0))
            .chain([width(&self.corner)])
            .max()
            .unwrap_or(0);
        let pad = |s: &str, w: usize, right: bool| {
            let fill = " ".repeat(w.saturating_sub(width(s)));
            if right {
                format!("{fill}{s}")
            } else {
                format!("{s}{fill}")
            }
        };
        let mut out = String::new();
        let _ = writeln!(out, "{}", self.title);
        // Group labels.
        let mut line = pad("", label_w, false);
        let mut c = 0;
        for (label, cols) in &self.groups {
            let span: usize =
                widths[c..c + cols.len()].iter().sum::<usize>() + 2 * (cols.len() - 1);
            let _ = write!(line, " | {}", pad(label, span, false));
            c += cols.len();
        }
        let _ = writeln!(out, "{}", line.trim_end());
        // Column names, unless every column is unnamed.
        if self
            .groups
            .iter()
            .any(|g| g.1.iter().any(|n| !n.is_empty()))
        {
            let mut line = pad(&self.corner, label_w, false);
            let mut c = 0;
            for (_, cols) in &self.groups {
                let names: Vec<String> = cols
                    .iter()
                    .enumerate()
                    .map(|(k, n)| pad(n, widths[c + k], true))
                    .collect();
                let _ = write!(line, " | {}", names.join("  "));
                c += cols.len();
            }
            let _ = writeln!(out, "{}", line.trim_end());
        }
        let mut rule = "-".repeat(label_w);
        let mut c = 0;
        for (_, cols) in &self.groups {
            let span: usize =
                widths[c..c + cols.len()].iter().sum::<usize>() + 2 * (cols.len() - 1);
            let _ = write!(rule, "-+-{}", "-".repeat(span));
            c += cols.len();
        }
        let _ = writeln!(out, "{rule}");
        for (label, cells) in &self.rows {
            let mut line = pad(label, label_w, false);
            let mut c = 0;
            for (_, cols) in &self.groups {
                let parts: Vec<String> = (0..cols.len())
                    .map(|k| pad(&cells[c + k], widths[c + k], true))
                    .collect();
                let _ = write!(line, " | {}", parts.join("  "));
                c += cols.len();
            }
            let _ = writeln!(out, "{}", line.trim_end());
        }
        out
    }

    fn markdown(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "**{}**\n", self.title);
        let mut header = vec![if self.corner.is_empty() {
            " ".to_owned()
        } else {
            self.corner.clone()
        }];
        for (label, cols) in &self.groups {
            for name in cols {
                header.push(if name.is_empty() {
                    label.clone()
                } else {
                    format!("{label} {name}")
                });
            }
        }
        let _ = writeln!(out, "| {} |", header.join(" | "));
        let align: Vec<&str> = std::iter::once(":---")
            .chain(std::iter::repeat_n("---:", header.len() - 1))
            .collect();
        let _ = writeln!(out, "|{}|", align.join("|"));
        for (label, cells) in &self.rows {
            let _ = writeln!(out, "| {} | {} |", label, cells.join(" | "));
        }
        out
    }
}

fn grids(report: &ExperimentReport) -> Vec<Grid> {
    vec![
        summary_grid(report),
        error_grid(report, Metric::Loc),
        error_grid(report, Metric::Wp),
    ]
}

fn footnote(report: &ExperimentReport) -> String {
    let mut s = String::from(
        "n: trials that reached the waypoint; σ: sample standard deviation over them. \
Average: the mean of the per-waypoint μ and σ. σ of the μ: the population standard deviation of \
the per-waypoint μ (the spread along the course).",
    );
    if report.compare_with_paper() {
        s.push_str(
            " The paper's Average σ is computed that way (its printed 0.86/0.62 and 0.76/0.63 \
appear in the σ of the μ row); its Average-row σ here is the mean of its per-waypoint σ.",
        );
    }
    s
}

/// The report as terminal text: the run summary, then Tables 3 and 4 with
/// the paper's figures beside them when the course has ten waypoints.
pub fn render_table(report: &ExperimentReport) -> String {
    let mut out = String::new();
    for g in grids(report) {
        out.push_str(&g.text());
        out.push('\n');
    }
    out.push_str(&wrap(&footnote(report), 100));
    out
}

/// The same tables as Markdown (for a README).
pub fn render_markdown(report: &ExperimentReport) -> String {
    let mut out = String::new();
    for g in grids(report) {
        out.push_str(&g.markdown());
        out.push('\n');
    }
    out.push_str(&footnote(report));
    out.push('\n');
    out
}

fn wrap(text: &str, cols: usize) -> String {
    let mut out = String::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && width(&line) + 1 + width(word) > cols {
            out.push_str(&line);
            out.push('\n');
            line.clear();
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        out.push_str(&line);
        out.push('\n');
    }
    out
}
