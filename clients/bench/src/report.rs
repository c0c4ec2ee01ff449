//! Output of a run: terminal table, Markdown, SVG plot, and the targets.

use crate::{Report, TargetCheck, TransportResult};
use anyhow::Context;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

fn us(ns: u64) -> String {
    let v = ns as f64 / 1000.0;
    if v >= 100.0 {
        format!("{v:.0}")
    } else if v >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// `driver 1.2, estimator 30.1, ...`, total last.
fn cpu_line(run: &crate::pipeline::PipelineRun) -> String {
    let mut parts: Vec<String> = run
        .cpu_percent
        .iter()
        .map(|(k, v)| format!("{} {v:.2}", k.trim_start_matches("mfnav-")))
        .collect();
    parts.push(format!(
        "total {:.2}",
        run.cpu_percent.values().sum::<f64>()
    ));
    parts.join(", ")
}

fn cpu(p: Option<f64>) -> String {
    p.map_or_else(|| "-".to_string(), |p| format!("{p:.2}"))
}

fn find<'a>(
    r: &'a Report,
    name: &str,
    payload: &str,
    pinning: &str,
    method: &str,
) -> Option<&'a TransportResult> {
    r.transports.iter().find(|t| {
        t.name == name && t.payload == payload && t.pinning == pinning && t.method == method
    })
}

/// The targets, for every pinning and figure kind this run measured.
pub fn check_targets(r: &Report) -> Vec<TargetCheck> {
    let mut out = Vec::new();
    for pinning in ["separate", "same"] {
        for method in ["half_rtt", "oneway"] {
            let get =
                |n: &str, p: &str| find(r, n, p, pinning, method).map(|t| t.stats.p50_ns as f64);
            for zc in [
                "plumbing-event",
                "iceoryx2-event",
                "plumbing-busy",
                "iceoryx2-busy",
            ] {
                if let (Some(big), Some(scan)) = (get(zc, "blob1m"), get(zc, "scan1081")) {
                    let ratio = big / scan.max(1.0);
                    out.push(TargetCheck {
                        target: format!(
                            "{zc} p50 1 MiB / p50 scan, {method}, {pinning} cores (<= 1.3)"
                        ),
                        measured: ratio,
                        limit: 1.3,
                        pass: ratio <= 1.3,
                    });
                }
            }
            if let (Some(uds), Some(zc)) = (
                get("uds-bincode", "blob1m"),
                get("plumbing-event", "blob1m"),
            ) {
                let ratio = uds / zc.max(1.0);
                out.push(TargetCheck {
                    target: format!(
                        "uds-bincode p50 / plumbing-event p50 at 1 MiB, {method}, {pinning} cores (>= 10)"
                    ),
                    measured: ratio,
                    limit: 10.0,
                    pass: ratio >= 10.0,
                });
            }
            for payload in ["scan1081", "blob64k", "blob1m"] {
                if let (Some(pl), Some(raw)) = (
                    get("plumbing-event", payload),
                    get("iceoryx2-event", payload),
                ) {
                    let ratio = pl / raw.max(1.0);
                    out.push(TargetCheck {
                        target: format!(
                            "plumbing-event p50 / iceoryx2-event p50, {payload}, {method}, {pinning} cores (<= 1.5)"
                        ),
                        measured: ratio,
                        limit: 1.5,
                        pass: ratio <= 1.5,
                    });
                }
            }
        }
    }
    for pinning in ["separate", "same"] {
        let periodic = |n: &str| find(r, n, "scan1081", pinning, "periodic");
        if let Some(pred) = periodic("plumbing-predictive") {
            let p50 = pred.stats.p50_ns as f64;
            out.push(TargetCheck {
                target: format!(
                    "plumbing-predictive p50, scan1081, sender at 40 Hz, {pinning} cores (<= 3 us)"
                ),
                measured: p50,
                limit: 3000.0,
                pass: pred.stats.samples > 0 && p50 <= 3000.0,
            });
            if let Some(cpu) = pred.cpu_percent {
                out.push(TargetCheck {
                    target: format!(
                        "plumbing-predictive receiver cpu %, scan1081, 40 Hz, {pinning} cores (<= 1.0)"
                    ),
                    measured: cpu,
                    limit: 1.0,
                    pass: cpu <= 1.0,
                });
            }
            if let Some(uds) = periodic("uds-bincode") {
                let ratio = uds.stats.p50_ns as f64 / p50.max(1.0);
                out.push(TargetCheck {
                    target: format!(
                        "uds-bincode p50 / plumbing-predictive p50, scan1081, 40 Hz, {pinning} cores (>= 5)"
                    ),
                    measured: ratio,
                    limit: 5.0,
                    pass: ratio >= 5.0,
                });
            }
        }
    }
    for pinning in ["separate", "same"] {
        let periodic = |n: &str| find(r, n, "scan1081", pinning, "periodic");
        if let (Some(bridged), Some(local)) = (periodic("bridge"), periodic("plumbing-event")) {
            let added = bridged.stats.p50_ns as f64 - local.stats.p50_ns as f64;
            out.push(TargetCheck {
                target: format!(
                    "bridge p50 - plumbing-event p50 (the bridge's added latency), scan1081, 40 Hz, {pinning} cores (<= 200 us)"
                ),
                measured: added,
                limit: 200_000.0,
                pass: bridged.stats.samples > 0 && added <= 200_000.0,
            });
        }
    }
    for run in &r.pipeline.runs {
        if run.particles == 2000
            && run.wake == "event"
            && let Some(s) = run.stages.get("scan_to_cmd")
        {
            {
                out.push(TargetCheck {
                    target:
                        "pipeline scan -> cmd_vel p99 at 2000 particles, event wake-up (< 5 ms)"
                            .to_string(),
                    measured: s.p99_ns as f64,
                    limit: 5e6,
                    pass: s.samples > 0 && (s.p99_ns as f64) < 5e6,
                });
            }
        }
    }
    out
}

/// A run's stages in pipeline order.
fn ordered_stages(run: &crate::pipeline::PipelineRun) -> Vec<(&str, &crate::stats::Stats)> {
    crate::pipeline::STAGES
        .iter()
        .filter_map(|(k, _)| run.stages.get(*k).map(|s| (*k, s)))
        .collect()
}

fn machine_line(r: &Report) -> String {
    let m = &r.machine;
    format!(
        "{} ({} cores, Linux {}); load average {:.2} {:.2} {:.2} at start, {:.2} {:.2} {:.2} at end",
        m.cpu,
        m.cores,
        m.kernel,
        m.loadavg_start[0],
        m.loadavg_start[1],
        m.loadavg_start[2],
        m.loadavg_end[0],
        m.loadavg_end[1],
        m.loadavg_end[2]
    )
}

/// The terminal table.
pub fn terminal_table(r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{}", machine_line(r));
    if r.settings.hog {
        let _ = writeln!(
            s,
            "loaded: a nice -n 19 busy loop on every CPU throughout (--hog)"
        );
    }
    if !r.transports.is_empty() {
        let _ = writeln!(
            s,
            "\nTransport latency, microseconds ({} iterations after {} warm-up)",
            r.settings.iterations, r.settings.warmup
        );
        let _ = writeln!(
            s,
            "{:<19} {:<9} {:>8} {:<13} {:<8} {:<8} {:>8} {:>8} {:>8} {:>8} {:>9} {:>7} {:>6}",
            "transport",
            "payload",
            "bytes",
            "wakeup",
            "pinning",
            "figure",
            "p50",
            "p90",
            "p99",
            "p99.9",
            "max",
            "n",
            "cpu%"
        );
        for t in &r.transports {
            let _ = writeln!(
                s,
                "{:<19} {:<9} {:>8} {:<13} {:<8} {:<8} {:>8} {:>8} {:>8} {:>8} {:>9} {:>7} {:>6}",
                t.name,
                t.payload,
                t.payload_bytes,
                t.wakeup,
                t.pinning,
                t.method,
                us(t.stats.p50_ns),
                us(t.stats.p90_ns),
                us(t.stats.p99_ns),
                us(t.stats.p999_ns),
                us(t.stats.max_ns),
                t.stats.samples,
                cpu(t.cpu_percent)
            );
        }
    }
    if !r.pipeline.runs.is_empty() {
        let _ = writeln!(
            s,
            "\nPipeline (realtime, {} Hz scans, estimator {:?}, scheduler {:?}), microseconds, as seen by the observer",
            r.settings.scan_hz, r.settings.estimator_mode, r.settings.pipeline_sched
        );
        let _ = writeln!(
            s,
            "{:>9} {:<10} {:<14} {:>9} {:>9} {:>9} {:>9} {:>9} {:>7}",
            "particles", "wake", "stage", "p50", "p90", "p99", "p99.9", "max", "n"
        );
        for run in &r.pipeline.runs {
            for (stage, st) in ordered_stages(run) {
                let _ = writeln!(
                    s,
                    "{:>9} {:<10} {:<14} {:>9} {:>9} {:>9} {:>9} {:>9} {:>7}",
                    run.particles,
                    run.wake,
                    stage,
                    us(st.p50_ns),
                    us(st.p90_ns),
                    us(st.p99_ns),
                    us(st.p999_ns),
                    us(st.max_ns),
                    st.samples
                );
            }
            let _ = writeln!(
                s,
                "{:>9} scans {}, answered by a pose {}, by a cmd_vel {}; particles reported {}..{}",
                "",
                run.scans,
                run.with_pose,
                run.with_cmd,
                run.reported_particles.0,
                run.reported_particles.1
            );
            if !run.derived_p50_ns.is_empty() {
                let parts: Vec<String> = run
                    .derived_p50_ns
                    .iter()
                    .map(|(k, v)| format!("{k} {}", us(*v)))
                    .collect();
                let _ = writeln!(s, "{:>9} derived p50 (estimate): {}", "", parts.join(", "));
            }
            if !run.cpu_percent.is_empty() {
                let _ = writeln!(s, "{:>9} cpu % of a core: {}", "", cpu_line(run));
            }
        }
    }
    if let Some(d) = &r.driver {
        driver_terminal(d, &mut s);
    }
    if !r.targets.is_empty() {
        let _ = writeln!(s, "\nTargets");
        for t in &r.targets {
            let v = if t.limit >= 1000.0 {
                format!("{} us", us(t.measured as u64))
            } else {
                format!("{:.2}", t.measured)
            };
            let _ = writeln!(
                s,
                "  [{}] {}: {v}",
                if t.pass { "pass" } else { "FAIL" },
                t.target
            );
        }
    }
    s
}

/// The LIDAR driver's lines of the terminal table.
fn driver_terminal(d: &crate::driver::DriverLatency, s: &mut String) {
    let _ = writeln!(
        s,
        "\nLIDAR driver ({}, {} beams, {:.1} scans/s), bytes read -> sample published, microseconds",
        d.driver, d.beams, d.scan_hz
    );
    let _ = writeln!(
        s,
        "{:>9} {:>9} {:>9} {:>9} {:>9} {:>7}",
        "p50", "p90", "p99", "p99.9", "max", "n"
    );
    let st = &d.stats;
    let _ = writeln!(
        s,
        "{:>9} {:>9} {:>9} {:>9} {:>9} {:>7}",
        us(st.p50_ns),
        us(st.p90_ns),
        us(st.p99_ns),
        us(st.p999_ns),
        us(st.max_ns),
        st.samples
    );
}

/// The Markdown section for the README (generated, never typed).
pub fn markdown(r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "### Measured latency\n");
    let _ = writeln!(
        s,
        "Generated by `mfnav bench`{}{}. Machine: {}; {}.\n",
        if r.settings.quick {
            " --quick (smoke mode, not representative)"
        } else {
            ""
        },
        if r.settings.hog { " --hog" } else { "" },
        machine_line(r),
        if r.settings.hog {
            "loaded: a `nice -n 19` busy loop on every CPU throughout"
        } else {
            "no load but the benchmark's own processes"
        }
    );
    if !r.transports.is_empty() {
        transport_markdown(r, &mut s);
    }
    if !r.pipeline.runs.is_empty() {
        pipeline_markdown(r, &mut s);
    }
    if let Some(d) = &r.driver {
        driver_markdown(r, d, &mut s);
    }
    if !r.targets.is_empty() {
        targets_markdown(r, &mut s);
    }
    s
}

/// The transport table.
fn transport_markdown(r: &Report, s: &mut String) {
    let _ = writeln!(
        s,
        "Transport, one process per endpoint, microseconds; `half_rtt` is half a ping-pong round trip, \
         `oneway` the sender's CLOCK_MONOTONIC stamp to the receiver's clock; {} iterations after {} warm-up. \
         `periodic` is one way with the sender publishing at {} Hz, paced by the simulator's timer, and the \
         receiver idle between samples, {} s recorded after 1 s. \
         `bytes` is the shared-memory sample or the bincode encoding; `receiver cpu %` is the receiver's \
         CPU time over wall time while recording (100 = one core).\n",
        r.settings.iterations, r.settings.warmup, r.settings.scan_hz, r.settings.periodic_seconds
    );
    let _ = writeln!(
        s,
        "| transport | payload | bytes | wake-up | pinning | figure | p50 | p90 | p99 | p99.9 | max | samples | receiver cpu % |"
    );
    let _ = writeln!(
        s,
        "|---|---|---:|---|---|---|---:|---:|---:|---:|---:|---:|---:|"
    );
    for t in &r.transports {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            t.name,
            t.payload,
            t.payload_bytes,
            t.wakeup,
            t.pinning,
            t.method,
            us(t.stats.p50_ns),
            us(t.stats.p90_ns),
            us(t.stats.p99_ns),
            us(t.stats.p999_ns),
            us(t.stats.max_ns),
            t.stats.samples,
            cpu(t.cpu_percent)
        );
    }
    let _ = writeln!(s);
}

/// The pipeline tables and the stage definitions.
fn pipeline_markdown(r: &Report, s: &mut String) {
    let _ = writeln!(
        s,
        "Pipeline: sim driver (realtime, {} Hz), estimator ({:?}), navigator, scheduler {:?}; `wake` is \
         how the estimator wakes for scans and the navigator for poses (the inputs that start their \
         cycles); microseconds as seen by \
         an observer process (event wake-up; each figure includes the observer's wake-up); {} s recorded \
         after {} s warm-up per particle count and strategy; `cpu %` is each process's CPU time over \
         the recorded time (100 = one core).\n",
        r.settings.scan_hz,
        r.settings.estimator_mode,
        r.settings.pipeline_sched,
        r.settings.pipeline_seconds,
        r.settings.pipeline_warmup_seconds
    );
    let _ = writeln!(
        s,
        "| particles | wake | stage | p50 | p90 | p99 | p99.9 | max | samples |"
    );
    let _ = writeln!(s, "|---:|---|---|---:|---:|---:|---:|---:|---:|");
    for run in &r.pipeline.runs {
        for (stage, st) in ordered_stages(run) {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                run.particles,
                run.wake,
                stage,
                us(st.p50_ns),
                us(st.p90_ns),
                us(st.p99_ns),
                us(st.p999_ns),
                us(st.max_ns),
                st.samples
            );
        }
    }
    if r.pipeline
        .runs
        .iter()
        .any(|run| !run.cpu_percent.is_empty())
    {
        let _ = writeln!(s, "\n| particles | wake | cpu % of a core |");
        let _ = writeln!(s, "|---:|---|---|");
        for run in &r.pipeline.runs {
            let _ = writeln!(
                s,
                "| {} | {} | {} |",
                run.particles,
                run.wake,
                cpu_line(run)
            );
        }
    }
    if r.pipeline
        .runs
        .iter()
        .any(|run| !run.derived_p50_ns.is_empty())
    {
        let _ = writeln!(
            s,
            "\nDerived medians (estimates: the observed stage minus the `plumbing-event` one-way \
             scan median of this run as the hop), microseconds:\n"
        );
        let _ = writeln!(
            s,
            "| particles | wake | driver -> estimator hop | estimator cycle | estimator -> navigator hop | navigator cycle |"
        );
        let _ = writeln!(s, "|---:|---|---:|---:|---:|---:|");
        for run in &r.pipeline.runs {
            let d = |k: &str| {
                run.derived_p50_ns
                    .get(k)
                    .map_or("-".to_string(), |v| us(*v))
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} |",
                run.particles,
                run.wake,
                d("driver_to_estimator_hop"),
                d("estimator_cycle"),
                d("estimator_to_navigator_hop"),
                d("navigator_cycle")
            );
        }
    }
    let _ = writeln!(s, "\nStages:\n");
    for (k, _) in crate::pipeline::STAGES {
        if let Some(v) = r.pipeline.stage_definitions.get(k) {
            let _ = writeln!(s, "- `{k}`: {v}");
        }
    }
    let _ = writeln!(s);
}

/// The LIDAR driver's row.
fn driver_markdown(r: &Report, d: &crate::driver::DriverLatency, s: &mut String) {
    let _ = writeln!(
        s,
        "LIDAR driver: {}, {} beams with intensities served by `mfnav-urg-sim`, from the last \
         byte of a scan read to its `LaserScan` in shared memory (decoding, check sums, \
         conversion, publishing), timed by the driver; {} s recorded after {} s warm-up; \
         microseconds.\n",
        d.driver, d.beams, r.settings.pipeline_seconds, r.settings.pipeline_warmup_seconds
    );
    let _ = writeln!(
        s,
        "| driver | beams | scans/s | p50 | p90 | p99 | p99.9 | max | samples |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    let st = &d.stats;
    let _ = writeln!(
        s,
        "| mfnav-urg-driver | {} | {:.1} | {} | {} | {} | {} | {} | {} |\n",
        d.beams,
        d.scan_hz,
        us(st.p50_ns),
        us(st.p90_ns),
        us(st.p99_ns),
        us(st.p999_ns),
        us(st.max_ns),
        st.samples
    );
}

/// The targets table.
fn targets_markdown(r: &Report, s: &mut String) {
    let _ = writeln!(s, "| target | measured | pass |");
    let _ = writeln!(s, "|---|---:|---|");
    for t in &r.targets {
        let v = if t.limit >= 1000.0 {
            format!("{} us", us(t.measured as u64))
        } else {
            format!("{:.2}", t.measured)
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            t.target,
            v,
            if t.pass { "yes" } else { "no" }
        );
    }
}

/// Marker lines between which `--markdown` replaces a README's section.
pub const BEGIN_MARKER: &str = "<!-- mfnav-bench:begin -->";
/// See [`BEGIN_MARKER`].
pub const END_MARKER: &str = "<!-- mfnav-bench:end -->";

/// `existing` with the text between the markers replaced by `section`, or
/// `None` when the markers are missing.
/// The markers count only as whole lines (prose may quote them).
pub fn splice(existing: &str, section: &str) -> Option<String> {
    splice_between(existing, BEGIN_MARKER, END_MARKER, section)
}

/// [`splice`] between any two marker lines (other generated README
/// sections use it too).
pub fn splice_between(existing: &str, begin: &str, end: &str, section: &str) -> Option<String> {
    let line_start = |from: usize, marker: &str| -> Option<usize> {
        let mut at = from;
        loop {
            let i = at + existing[at..].find(marker)?;
            let starts_line = i == 0 || existing.as_bytes()[i - 1] == b'\n';
            let rest = &existing[i + marker.len()..];
            if starts_line && (rest.is_empty() || rest.starts_with('\n')) {
                return Some(i);
            }
            at = i + marker.len();
        }
    };
    let b = line_start(0, begin)? + begin.len();
    let e = line_start(b, end)?;
    Some(format!("{}\n{}{}", &existing[..b], section, &existing[e..]))
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// Percentiles marked on the latency plot, with where they sit on its
/// "nines" axis (-log10(1 - p)).
const MARKED_PERCENTILES: [(&str, f64); 5] = [
    ("p50", std::f64::consts::LOG10_2),
    ("p90", 1.0),
    ("p99", 2.0),
    ("p99.9", 3.0),
    ("p99.99", 4.0),
];

/// The latency plot (`.svg` or `.png`): one panel per payload and pinning,
/// one line per transport: the half-round-trip latency (log scale) against
/// the percentile on a "nines" axis (-log10(1 - p): the tail spread out),
/// with p50, p90, p99, p99.9 (and p99.99) marked and labelled.
pub fn plot(r: &Report, path: &Path) -> anyhow::Result<()> {
    mfnav_figure::format_of(path)?;
    let half: Vec<&TransportResult> = r
        .transports
        .iter()
        .filter(|t| t.method == "half_rtt" && !t.curve.is_empty())
        .collect();
    let mut payloads: Vec<&str> = Vec::new();
    let mut pinnings: Vec<&str> = Vec::new();
    for t in &half {
        if !payloads.contains(&t.payload.as_str()) {
            payloads.push(&t.payload);
        }
        if !pinnings.contains(&t.pinning.as_str()) {
            pinnings.push(&t.pinning);
        }
    }
    let (cols, rows) = (payloads.len().max(1), pinnings.len().max(1));
    let mut svg = String::new();
    const LEGEND_H: u32 = 44;
    let root = SVGBackend::with_string(&mut svg, (560 * cols as u32, 430 * rows as u32 + LEGEND_H))
        .into_drawing_area();
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        root.fill(&WHITE)?;
        let (legend, panels) = root.split_vertically(LEGEND_H);
        let panels = panels.split_evenly((rows, cols));
        let names: Vec<&str> = crate::transport::Transport::ALL
            .iter()
            .map(|t| t.as_str())
            .collect();
        // One legend for every panel, in a strip above them.
        let mut x = 40;
        for (idx, name) in names.iter().enumerate() {
            if !half.iter().any(|t| t.name == *name) {
                continue;
            }
            let color = COLORS[idx % COLORS.len()];
            legend.draw(&PathElement::new(
                vec![(x, 24), (x + 30, 24)],
                color.stroke_width(3),
            ))?;
            legend.draw(&Text::new(
                name.to_string(),
                (x + 38, 13),
                ("sans-serif", 20),
            ))?;
            x += 38 + (name.len() as f64 * 0.55 * 20.0) as i32 + 36;
        }
        for (ri, pin) in pinnings.iter().enumerate() {
            for (ci, payload) in payloads.iter().enumerate() {
                let area = &panels[ri * cols + ci];
                let lines: Vec<&&TransportResult> = half
                    .iter()
                    .filter(|t| t.payload == *payload && t.pinning == *pin)
                    .collect();
                let lo = lines
                    .iter()
                    .flat_map(|t| t.curve.iter().map(|c| c.1))
                    .min()
                    .unwrap_or(1)
                    .max(1) as f64
                    / 1000.0;
                let hi = lines
                    .iter()
                    .flat_map(|t| t.curve.iter().map(|c| c.1))
                    .max()
                    .unwrap_or(1000)
                    .max(2) as f64
                    / 1000.0;
                let xmax = lines
                    .iter()
                    .flat_map(|t| t.curve.iter().map(|c| c.0))
                    .fold(1.0f64, f64::max);
                let (y0, y1) = (lo * 0.8, hi * 1.6);
                let mut chart = ChartBuilder::on(area)
                    .caption(
                        format!("{payload}, {pin} cores (half RTT)"),
                        ("sans-serif", 24),
                    )
                    .margin(10)
                    .x_label_area_size(48)
                    .y_label_area_size(64)
                    .build_cartesian_2d(0f64..xmax, (y0..y1).log_scale())?;
                chart
                    .configure_mesh()
                    .light_line_style(TRANSPARENT)
                    .bold_line_style(BLACK.mix(0.1))
                    .x_labels(0)
                    .x_desc("percentile (tail spread out: -log10(1 - p))")
                    .y_desc("latency [us]")
                    .label_style(("sans-serif", 19))
                    .axis_desc_style(("sans-serif", 20))
                    .y_label_formatter(&|v| {
                        if *v >= 1.0 {
                            format!("{v:.0}")
                        } else {
                            format!("{v:.1}")
                        }
                    })
                    .draw()?;
                for (label, x) in MARKED_PERCENTILES.iter().filter(|(_, x)| *x <= xmax) {
                    chart.draw_series(DashedLineSeries::new(
                        [(*x, y0), (*x, y1)],
                        4,
                        4,
                        BLACK.mix(0.35).stroke_width(1),
                    ))?;
                    chart.draw_series(std::iter::once(Text::new(
                        label.to_string(),
                        (*x, y1),
                        ("sans-serif", 19).into_font().color(&BLACK).pos(
                            plotters::style::text_anchor::Pos::new(
                                plotters::style::text_anchor::HPos::Center,
                                plotters::style::text_anchor::VPos::Top,
                            ),
                        ),
                    )))?;
                }
                for t in lines {
                    let idx = names.iter().position(|n| *n == t.name).unwrap_or(0);
                    let color = COLORS[idx % COLORS.len()];
                    chart.draw_series(LineSeries::new(
                        t.curve.iter().map(|&(x, y)| (x, y as f64 / 1000.0)),
                        color.stroke_width(2),
                    ))?;
                }
            }
        }
        root.present()?;
        Ok(())
    };
    draw()
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("plotting {}", path.display()))?;
    drop(root);
    mfnav_figure::save(path, &svg)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splice_replaces_only_the_marked_section() {
        let readme = format!("# Title\n\n{BEGIN_MARKER}\nold table\n{END_MARKER}\n\nTail.\n");
        let out = splice(&readme, "new table\n").unwrap();
        assert_eq!(
            out,
            format!("# Title\n\n{BEGIN_MARKER}\nnew table\n{END_MARKER}\n\nTail.\n")
        );
        assert!(splice("no markers", "x").is_none());
        // A marker quoted in prose is not a marker.
        let quoted = format!(
            "Use `{BEGIN_MARKER}` and `{END_MARKER}`.\n{BEGIN_MARKER}\nold\n{END_MARKER}\n"
        );
        let out = splice(&quoted, "new\n").unwrap();
        assert!(out.starts_with(&format!("Use `{BEGIN_MARKER}` and `{END_MARKER}`.\n")));
        assert!(out.ends_with(&format!("{BEGIN_MARKER}\nnew\n{END_MARKER}\n")));
    }
}
