//! `mfnav eval-suite`: the localisation robustness suite, at the defaults
//! and with nothing chosen per log: the Radish logs against their relations
//! (several seeds each, mean and worst seed), and simulated replays through
//! ten more buildings ([`crate::buildings`], several seeds each, mean and
//! worst). One markdown table and one JSON.

use crate::args::{EvalLogArgs, Seeds};
use crate::buildings::{DriveParams, DriveScore, load_building, score_drive, simulate};
use crate::evaluate::evaluate;
use crate::report::FeedbackComparison;
use anyhow::Context;
use mfnav_estimation::EstimatorParams;
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `mfnav eval-suite`.
#[derive(Debug, Clone, clap::Args)]
pub struct SuiteArgs {
    /// Folder of the Radish logs (`intel.bag`, `mit-csail.bag`, their
    /// relations and corrected logs).
    #[arg(long)]
    pub radish: Option<PathBuf>,
    /// Folder of the buildings' corrected logs (`*-corrected.log.gz`).
    #[arg(long)]
    pub buildings: Option<PathBuf>,
    /// Seeds of the Radish replays.
    #[arg(long, default_value = "1-5", value_parser = crate::args::parse_seeds)]
    pub radish_seeds: Seeds,
    /// Seeds of every building's drive.
    #[arg(long, default_value = "1-3", value_parser = crate::args::parse_seeds)]
    pub building_seeds: Seeds,
    /// The waypoint feedback in every building: dead reckoning, waypoints
    /// every 4 m of the path where a straight wall is near, courses of 5,
    /// feedback OFF and ON with this many estimator seeds on the drive of
    /// the first building seed (as `eval-log --feedback-seeds` on a real
    /// log); 0: not run.
    #[arg(long, default_value_t = 0)]
    pub feedback_seeds: usize,
    /// Only the logs and buildings whose name contains one of these.
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Estimator configuration (its `[estimator]` table); default: the
    /// estimator's built-in defaults, as a robot gets them.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Write the table here (markdown; `-`: standard output).
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Write everything here (JSON; `-`: standard output, instead of the table).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// One Radish log over its seeds.
#[derive(Debug, Clone, Serialize)]
pub struct RadishRow {
    /// The log.
    pub log: String,
    /// Mean translational relation error per seed, metres.
    pub per_seed: Vec<f64>,
    /// Their mean.
    pub mean: f64,
    /// The worst seed.
    pub worst: f64,
    /// The worst seed's largest position error against the corrected poses.
    pub worst_max_error: f64,
    /// Odometry alone, mean translational relation error.
    pub odometry: f64,
    /// CPU per filter update (first seed), milliseconds.
    pub cpu_ms_per_update: f64,
    /// LIDAR updates made while LOST, summed over the seeds.
    pub lost_updates: u64,
    /// Lowest smoothed beam-match share of any seed (-1 when not measured).
    pub lowest_beam_match: f64,
}

/// One building over its seeds.
#[derive(Debug, Clone, Serialize)]
pub struct BuildingRow {
    /// The building.
    pub building: String,
    /// Path length, metres.
    pub path_m: f64,
    /// Every seed's score.
    pub runs: Vec<DriveScore>,
    /// Mean of the seeds' mean position errors.
    pub mean: f64,
    /// The worst seed's mean position error.
    pub worst: f64,
    /// The largest position error of any seed.
    pub max: f64,
    /// Odometry alone, mean over seeds of the mean position error.
    pub odometry: f64,
    /// LIDAR updates made while LOST, summed over the seeds.
    pub lost_updates: u64,
    /// Lowest smoothed beam-match share of any seed.
    pub lowest_beam_match: f64,
    /// The waypoint feedback in dead reckoning (`--feedback-seeds`), as
    /// `eval-log` reports it: the average self-position error over the
    /// waypoint positions of a course OFF and ON (`off_pose_avg`,
    /// `on_pose_avg`), per waypoint, and the gates' counts.
    pub feedback: Option<FeedbackComparison>,
}

/// The whole suite.
#[derive(Debug, Clone, Serialize)]
pub struct SuiteReport {
    /// The estimator parameters (the defaults unless `--config`).
    pub params: EstimatorParams,
    /// The Radish logs.
    pub radish: Vec<RadishRow>,
    /// The buildings.
    pub buildings: Vec<BuildingRow>,
}

fn wanted(only: &[String], name: &str) -> bool {
    only.is_empty() || only.iter().any(|o| name.contains(o.as_str()))
}

/// Runs the suite.
pub fn run_suite(args: &SuiteArgs) -> anyhow::Result<SuiteReport> {
    let params = match &args.config {
        Some(p) => {
            mfnav_config::StackFile::<mfnav_config::Ignored, EstimatorParams>::load(p)?.estimator
        }
        None => EstimatorParams::default(),
    };
    let mut report = SuiteReport {
        params: params.clone(),
        radish: Vec::new(),
        buildings: Vec::new(),
    };
    if let Some(dir) = &args.radish {
        for log in ["intel", "mit-csail"] {
            if wanted(&args.only, log) {
                report.radish.push(radish_row(dir, log, args)?);
            }
        }
    }
    if let Some(dir) = &args.buildings {
        let mut logs: Vec<PathBuf> = std::fs::read_dir(dir)
            .with_context(|| format!("reading {}", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.to_string_lossy().ends_with("-corrected.log.gz"))
            .collect();
        logs.sort();
        for log in logs {
            let name = log
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .to_string();
            if wanted(&args.only, &name) {
                let row = building_row(&log, &params, &args.building_seeds, args.feedback_seeds)?;
                eprintln!(
                    "{:<20} mean {:.3} m  worst {:.3} m  max {:.3} m{}",
                    row.building,
                    row.mean,
                    row.worst,
                    row.max,
                    row.feedback.as_ref().map_or(String::new(), |f| format!(
                        "  feedback OFF {:.2} m  ON {:.2} m\n{:<20} {}",
                        f.off_pose_avg.0,
                        f.on_pose_avg.0,
                        "",
                        crate::report::measurement_line(f)
                    ))
                );
                report.buildings.push(row);
            }
        }
    }
    Ok(report)
}

fn radish_row(dir: &std::path::Path, log: &str, args: &SuiteArgs) -> anyhow::Result<RadishRow> {
    let map = std::env::temp_dir().join(format!("mfnav-suite-{}-{log}.yaml", std::process::id()));
    crate::map_build::map_build(crate::map_build::MapBuildArgs {
        log: dir.join(format!("{log}-corrected.log.gz")),
        out: map.clone(),
        resolution: 0.05,
        max_range: 0.0,
        strict: false,
    })?;
    let eval = EvalLogArgs {
        log: dir.join(format!("{log}.bag")),
        map: map.clone(),
        relations: dir.join(format!("{log}.relations")),
        corrected: Some(dir.join(format!("{log}-corrected.log.gz"))),
        start_index: None,
        start: None,
        count: None,
        json: None,
        trajectory_out: None,
        particles: None,
        beams: None,
        config: args.config.clone(),
        seeds: args.radish_seeds.clone(),
        feedback_seeds: 0,
        waypoints_per_course: 5,
        waypoint_spacing: 4.0,
        max_waypoints: 0,
        max_wall_angle_deg: 90.0,
        waypoints_out: None,
    };
    let r = evaluate(&eval)?;
    let _ = std::fs::remove_file(&map);
    let _ = std::fs::remove_file(map.with_extension("pgm"));
    eprintln!(
        "{log:<20} mean {:.3} m  worst {:.3} m",
        r.lidar_map_mean, r.lidar_map_worst
    );
    Ok(RadishRow {
        log: log.to_string(),
        per_seed: r.runs.iter().map(|s| s.lidar_map.trans_mean).collect(),
        mean: r.lidar_map_mean,
        worst: r.lidar_map_worst,
        worst_max_error: r.lidar_map_worst_max_error.unwrap_or(f64::NAN),
        odometry: r.odometry.trans_mean,
        cpu_ms_per_update: r.runs.first().map_or(0.0, |s| s.timing.cpu_ms_per_update),
        lost_updates: r.runs.iter().map(|s| s.counters.lost_updates).sum(),
        lowest_beam_match: r
            .runs
            .iter()
            .filter_map(|s| s.beam_match.map(|b| b.0))
            .fold(f64::INFINITY, f64::min),
    })
}

fn building_row(
    log: &std::path::Path,
    params: &EstimatorParams,
    seeds: &Seeds,
    feedback_seeds: usize,
) -> anyhow::Result<BuildingRow> {
    let b = load_building(log)?;
    let drive = DriveParams::default();
    let feedback = match (feedback_seeds, seeds.0.first()) {
        (n, Some(&seed)) if n > 0 => building_feedback(&b, seed, &drive, params, n)?,
        _ => None,
    };
    // The seeds run side by side (each replay is single-threaded).
    let runs: Vec<anyhow::Result<DriveScore>> = std::thread::scope(|scope| {
        let handles: Vec<_> = seeds
            .0
            .iter()
            .map(|&seed| {
                let b = &b;
                let drive = &drive;
                scope.spawn(move || score_drive(b, &simulate(b, seed, drive), params, seed))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("a replay panicked")))
            })
            .collect()
    });
    let runs: Vec<DriveScore> = runs.into_iter().collect::<anyhow::Result<_>>()?;
    let n = runs.len().max(1) as f64;
    Ok(BuildingRow {
        building: b.name.clone(),
        path_m: crate::buildings::path_length(&b),
        mean: runs.iter().map(|r| r.mean_error_m).sum::<f64>() / n,
        worst: runs.iter().map(|r| r.mean_error_m).fold(0.0, f64::max),
        max: runs.iter().map(|r| r.max_error_m).fold(0.0, f64::max),
        odometry: runs.iter().map(|r| r.odometry_mean_error_m).sum::<f64>() / n,
        lost_updates: runs.iter().map(|r| r.lost_updates).sum(),
        lowest_beam_match: runs
            .iter()
            .map(|r| r.lowest_beam_match)
            .fold(f64::INFINITY, f64::min),
        runs,
        feedback,
    })
}

/// The feedback comparison on one drive through building `b`: its truth
/// plays the corrected poses of a real log (where the waypoints go, where
/// each course starts, what the errors are measured against). `None` when
/// the building has too few straight walls near its path for one course.
fn building_feedback(
    b: &crate::buildings::Building,
    seed: u64,
    drive: &DriveParams,
    params: &EstimatorParams,
    seeds: usize,
) -> anyhow::Result<Option<FeedbackComparison>> {
    const PER_COURSE: usize = 5;
    let gen_params = crate::waypoints::WaypointGenParams::default();
    let d = simulate(b, seed, drive);
    let truth: Vec<crate::truth::CorrectedPose> = d
        .truth
        .iter()
        .enumerate()
        .map(|(i, &(stamp_ns, pose))| crate::truth::CorrectedPose {
            raw_index: i,
            stamp_ns,
            pose,
            mean_diff: 0.0,
        })
        .collect();
    let placed = crate::waypoints::generate_waypoints(&b.map, &truth, &gen_params);
    if placed.len() < PER_COURSE {
        eprintln!(
            "{}: {} waypoints along the path, not one course of {PER_COURSE}: no feedback figures",
            b.name,
            placed.len()
        );
        return Ok(None);
    }
    let cmp = crate::feedback::feedback_comparison_of(
        &d.log,
        &truth,
        placed,
        params,
        PER_COURSE,
        gen_params.spacing,
        seeds,
    )
    .with_context(|| format!("the feedback comparison in {}", b.name))?;
    Ok(Some(cmp))
}

/// The suite as markdown tables.
pub fn markdown(r: &SuiteReport) -> String {
    let mut s = String::new();
    if !r.radish.is_empty() {
        s.push_str("| log | seeds | mean | worst seed | worst max error vs corrected | odometry alone | CPU per update | LOST updates | lowest beam match |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
        for row in &r.radish {
            s.push_str(&format!(
                "| {} | {} | {:.3} m | {:.3} m | {:.2} m | {:.2} m | {:.2} ms | {} | {:.2} |\n",
                row.log,
                row.per_seed.len(),
                row.mean,
                row.worst,
                row.worst_max_error,
                row.odometry,
                row.cpu_ms_per_update,
                row.lost_updates,
                row.lowest_beam_match
            ));
        }
        s.push('\n');
    }
    if !r.buildings.is_empty() {
        let fb = r.buildings.iter().any(|b| b.feedback.is_some());
        s.push_str("| building | path | seeds | mean position error | worst seed | max | odometry alone | LOST updates | lowest beam match |");
        s.push_str(if fb {
            " feedback OFF (dead reckoning) | feedback ON |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n"
        } else {
            "\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n"
        });
        for row in &r.buildings {
            s.push_str(&format!(
                "| {} | {:.0} m | {} | {:.3} m | {:.3} m | {:.2} m | {:.2} m | {} | {:.2} |",
                row.building,
                row.path_m,
                row.runs.len(),
                row.mean,
                row.worst,
                row.max,
                row.odometry,
                row.lost_updates,
                row.lowest_beam_match
            ));
            if fb {
                s.push_str(&row.feedback.as_ref().map_or(" - | - |".to_owned(), |f| {
                    format!(" {:.2} m | {:.2} m |", f.off_pose_avg.0, f.on_pose_avg.0)
                }));
            }
            s.push('\n');
        }
    }
    s
}

/// Runs `mfnav eval-suite` and writes its outputs.
pub fn eval_suite(args: SuiteArgs) -> anyhow::Result<()> {
    // Outputs first: a mistyped folder must not cost the suite.
    mfnav_output::check_all([&args.markdown, &args.json])?;
    let report = run_suite(&args)?;
    let table = markdown(&report);
    let outputs = [&args.markdown, &args.json].map(|p| p.as_ref().map(mfnav_output::Output::new));
    // An output on standard output (`-`) replaces the table printed there.
    if !outputs.iter().flatten().any(|o| o.is_stdout()) {
        print!("{table}");
    }
    if let Some(out) = &outputs[0] {
        out.write(&table)?;
    }
    if let Some(out) = &outputs[1] {
        out.write(serde_json::to_string_pretty(&report)? + "\n")?;
    }
    Ok(())
}
