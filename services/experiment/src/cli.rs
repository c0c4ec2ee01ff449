//! The `mfnav experiment` command: its arguments (a `clap::Args` a command
//! line can flatten into a subcommand) and [`run_cli`], which loads the
//! course, runs the experiment and writes the outputs.

use crate::plot::{PlotError, plot_report};
use crate::run::{ExperimentError, ExperimentReport, ExperimentSpec, run_experiment, to_json};
use crate::table::{render_markdown, render_table};
use mfnav_estimation::{EstimatorParams, Mode};
use mfnav_geom::Pose2;
use mfnav_output::Output;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;

/// Which feedback modes to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FeedbackArg {
    /// Mutual feedback on only.
    On,
    /// Mutual feedback off only.
    Off,
    /// Both, OFF then ON (the paper's experiment).
    Both,
}

/// How the self-position filter is corrected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LocalizationArg {
    /// Odometry only (the paper's experiment).
    DeadReckoning,
    /// LIDAR likelihood field against the map.
    LidarMap,
}

/// The arguments of `mfnav experiment`.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct ExperimentArgs {
    /// Trials per mode.
    #[arg(long, default_value_t = 10)]
    pub trials: usize,
    /// Which feedback modes to run.
    #[arg(long, value_enum, default_value = "both")]
    pub feedback: FeedbackArg,
    /// Experiment seed (each trial's seed is derived from it).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// OS threads (0: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Map YAML (map_server format); default: the paper's course.
    #[arg(long, requires_all = ["waypoints", "start"])]
    pub map: Option<PathBuf>,
    /// Waypoint file (YAML or CSV) for `--map`.
    #[arg(long, requires = "map")]
    pub waypoints: Option<PathBuf>,
    /// Start pose `X,Y,YAW` (metres, radians) for `--map`.
    #[arg(long, requires = "map", allow_hyphen_values = true)]
    pub start: Option<String>,
    /// Self-position correction (default: the configuration's, which
    /// defaults to dead reckoning). Without `--config`, dead reckoning runs
    /// with the estimator profile of the paper's wheelchair
    /// (`fog-wheelchair`) and `lidar-map` with the default one
    /// (`wheel-odometry`), as a robot without a gyro gets it.
    #[arg(long, value_enum)]
    pub localization: Option<LocalizationArg>,
    /// Stack configuration TOML (`[sim]`, `[estimator]`, `[planner]`,
    /// `time_limit_s`); default: the built-in defaults. The other options
    /// override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Dead-reckoning noise profile by name (from `--noise-profiles`);
    /// default: the configuration's (the paper's calibration).
    #[arg(long)]
    pub noise: Option<String>,
    /// The noise profile file `--noise` picks from.
    #[arg(long, default_value = "deploy/noise-profiles.toml")]
    pub noise_profiles: PathBuf,
    /// Sim-time limit per trial, seconds (0: from the configuration, whose
    /// 0 means a limit from the course length).
    #[arg(long = "time-limit-s", alias = "time-limit", default_value_t = 0.0)]
    pub time_limit: f64,
    /// Write the report as JSON here (`-`: standard output, instead of the
    /// tables).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write Figure 8 here (`.svg`) and the map figure beside it (`NAME-map.svg`).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Write the tables as Markdown here (`-`: standard output, instead of
    /// the plain tables).
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// No progress bar even on a terminal.
    #[arg(long)]
    pub quiet: bool,
}

impl Default for ExperimentArgs {
    fn default() -> Self {
        Self {
            trials: 10,
            feedback: FeedbackArg::Both,
            seed: 1,
            threads: 0,
            map: None,
            waypoints: None,
            start: None,
            localization: None,
            config: None,
            noise: None,
            noise_profiles: PathBuf::from("deploy/noise-profiles.toml"),
            time_limit: 0.0,
            json: None,
            plot: None,
            markdown: None,
            quiet: false,
        }
    }
}

/// Why the command failed.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The map, waypoint file or start pose could not be used.
    #[error("{0}")]
    Input(String),
    /// The experiment could not run.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// An output file could not be written.
    #[error("{path}: {source}")]
    Write {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// An output path cannot be written (checked before the trials run).
    #[error("{0}")]
    Output(String),
}

/// Parses a start pose `X,Y,YAW`.
pub fn parse_start(s: &str) -> Result<Pose2, CliError> {
    s.parse::<Pose2>()
        .map_err(|e| CliError::Input(format!("--start: {e}")))
}

/// The experiment `args` describe (the paper's course unless `--map` is given).
pub fn spec_from_args(args: &ExperimentArgs) -> Result<ExperimentSpec, CliError> {
    let mut spec = ExperimentSpec::paper(args.seed);
    if let Some(map) = &args.map {
        let (Some(wps), Some(start)) = (&args.waypoints, &args.start) else {
            return Err(CliError::Input(
                "--map needs --waypoints and --start".to_owned(),
            ));
        };
        spec.map = mfnav_world::load_map(map).map_err(|e| CliError::Input(e.to_string()))?;
        spec.waypoints = mfnav_world::load_waypoints(wps, Some(&spec.map))
            .map_err(|e| CliError::Input(e.to_string()))?;
        spec.start = parse_start(start)?;
    }
    if let Some(path) = &args.config {
        spec.config = mfnav_config::load_toml(path).map_err(|e| CliError::Input(e.to_string()))?;
    }
    if let Some(name) = &args.noise {
        spec.config.sim.noise = mfnav_sim::NoiseProfiles::load(&args.noise_profiles)
            .and_then(|p| p.get(name))
            .map_err(|e| CliError::Input(e.to_string()))?;
    }
    spec.trials = args.trials;
    spec.threads = args.threads;
    spec.modes = match args.feedback {
        FeedbackArg::On => vec![true],
        FeedbackArg::Off => vec![false],
        FeedbackArg::Both => vec![false, true],
    };
    if let Some(l) = args.localization {
        if args.config.is_none() && l == LocalizationArg::LidarMap {
            spec.config.estimator = EstimatorParams::default();
        }
        spec.config.estimator.mode = match l {
            LocalizationArg::DeadReckoning => Mode::DeadReckoning,
            LocalizationArg::LidarMap => Mode::LidarMap,
        };
    }
    if args.time_limit > 0.0 {
        spec.config.time_limit_s = args.time_limit;
    }
    Ok(spec)
}

/// Runs `mfnav experiment`: loads the course, runs the trials (a progress
/// bar on stderr when it is a terminal), prints the tables to `out` and
/// writes the JSON, Markdown and figure files asked for.
pub fn run_cli(args: &ExperimentArgs, out: &mut dyn Write) -> Result<ExperimentReport, CliError> {
    // Outputs first: a mistyped folder must not cost the whole run.
    let output_error = |e: mfnav_output::OutputError| CliError::Output(e.to_string());
    mfnav_output::check_all([&args.json, &args.markdown, &args.plot]).map_err(output_error)?;
    if args
        .plot
        .as_ref()
        .is_some_and(|p| Output::new(p).is_stdout())
    {
        return Err(CliError::Output(
            "--plot -: the figures are two files, give a path".into(),
        ));
    }
    if let Some(p) = &args.plot {
        crate::plot::check_figure_path(p)?;
    }
    let spec = spec_from_args(args)?;
    let bar = !args.quiet && std::io::stderr().is_terminal();
    let report = run_experiment(&spec, |done, total| {
        if bar {
            let width = 40;
            let filled = done * width / total.max(1);
            let mut e = std::io::stderr().lock();
            let _ = write!(
                e,
                "\r[{}{}] {done}/{total} trials",
                "#".repeat(filled),
                " ".repeat(width - filled)
            );
            if done == total {
                let _ = writeln!(e);
            }
            let _ = e.flush();
        }
    })?;
    let write = |path: &PathBuf, text: String| Output::new(path).write(text).map_err(output_error);
    let stdout_taken = [&args.json, &args.markdown]
        .into_iter()
        .flatten()
        .any(|p| Output::new(p).is_stdout());
    let stdout_err = |source| CliError::Write {
        path: "<output>".to_owned(),
        source,
    };
    if !stdout_taken {
        write!(out, "{}", render_table(&report)).map_err(stdout_err)?;
    }
    if let Some(p) = &args.json {
        write(p, to_json(&report, true))?;
    }
    if let Some(p) = &args.markdown {
        write(p, render_markdown(&report))?;
    }
    if let Some(p) = &args.plot {
        for written in plot_report(&report, &spec.map, &spec.waypoints, p)? {
            writeln!(out, "wrote {}", written.display()).map_err(stdout_err)?;
        }
    }
    Ok(report)
}
