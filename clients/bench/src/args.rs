//! The arguments of `mfnav bench` and the runs they ask for.

use crate::payload::PayloadKind;
use crate::transport::Transport;
use mfnav_plumbing::Wake;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Name of the endpoint binary.
pub const ENDPOINT_BIN: &str = "mfnav-bench-endpoint";

/// Where the two endpoints of a transport run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PinArg {
    /// Each endpoint pinned to its own core.
    Separate,
    /// Both endpoints pinned to one core.
    Same,
    /// Both of the above.
    Both,
}

impl PinArg {
    fn pinnings(self) -> Vec<Pinning> {
        match self {
            PinArg::Separate => vec![Pinning::Separate],
            PinArg::Same => vec![Pinning::Same],
            PinArg::Both => vec![Pinning::Separate, Pinning::Same],
        }
    }
}

/// One pinning of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pinning {
    /// Separate cores.
    Separate,
    /// One core.
    Same,
}

impl Pinning {
    /// Name in tables and JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Pinning::Separate => "separate",
            Pinning::Same => "same",
        }
    }
}

/// Estimator modes the pipeline can run in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EstimatorMode {
    /// Odometry and the waypoint feedback (the stack's default).
    DeadReckoning,
    /// LIDAR likelihood field against the map (the heavier cycle).
    LidarMap,
}

impl EstimatorMode {
    /// The name in the estimator's configuration.
    pub fn as_str(self) -> &'static str {
        match self {
            EstimatorMode::DeadReckoning => "dead-reckoning",
            EstimatorMode::LidarMap => "lidar-map",
        }
    }
}

/// Scheduling policy of the pipeline's processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sched {
    /// The default time-sharing scheduler (`SCHED_OTHER`).
    Other,
    /// `SCHED_FIFO` priority 20 for the stack's processes and the observer
    /// (as on a robot; needs root or CAP_SYS_NICE / an rtprio limit).
    Fifo,
}

/// Arguments of `mfnav bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Smoke mode: a few hundred iterations per transport and a few seconds
    /// of pipeline per particle count (what CI runs).
    #[arg(long)]
    pub quick: bool,
    /// Recorded ping-pong iterations per transport run [default: 10000; quick: 300].
    #[arg(long)]
    pub iterations: Option<u64>,
    /// Ping-pong iterations before recording starts [default: 1000; quick: 50].
    #[arg(long)]
    pub warmup: Option<u64>,
    /// Pin the two endpoints to separate cores, to one core, or both in turn.
    #[arg(long, value_enum, default_value_t = PinArg::Both)]
    pub pin: PinArg,
    /// Transports to measure (comma separated) [default: all].
    #[arg(long, value_enum, value_delimiter = ',')]
    pub transports: Vec<Transport>,
    /// Payloads to carry (comma separated) [default: all].
    #[arg(long, value_enum, value_delimiter = ',')]
    pub payloads: Vec<PayloadKind>,
    /// Skip the transport part (ping-pong and periodic runs).
    #[arg(long)]
    pub no_transport: bool,
    /// Skip the periodic runs (sender at 40 Hz, one way, per wake-up strategy).
    #[arg(long)]
    pub no_periodic: bool,
    /// Recorded time of each periodic run, seconds [default: 20; quick: 2].
    #[arg(long = "periodic-s")]
    pub periodic_seconds: Option<f64>,
    /// Skip the pipeline part.
    #[arg(long)]
    pub no_pipeline: bool,
    /// Skip the LIDAR driver part (`mfnav-urg-driver`'s added latency).
    #[arg(long)]
    pub no_driver: bool,
    /// Estimator particle counts of the pipeline runs.
    #[arg(long, value_delimiter = ',', default_values_t = [500, 2000, 5000])]
    pub particles: Vec<usize>,
    /// Wake-up strategies of the pipeline runs (each particle count runs
    /// once per strategy; the estimator wakes this way for scans, the
    /// navigator for poses: the inputs that start their cycles).
    #[arg(long, value_delimiter = ',', default_values_t = [Wake::Event, Wake::Predictive])]
    pub pipeline_wake: Vec<Wake>,
    /// Estimator mode of the pipeline runs.
    #[arg(long, value_enum, default_value_t = EstimatorMode::DeadReckoning)]
    pub estimator_mode: EstimatorMode,
    /// Scheduling policy of the pipeline's processes.
    #[arg(long, value_enum, default_value_t = Sched::Other)]
    pub pipeline_sched: Sched,
    /// Recorded pipeline time per particle count, seconds [default: 30; quick: 3].
    #[arg(long = "pipeline-s", alias = "pipeline-seconds")]
    pub pipeline_seconds: Option<f64>,
    /// Pipeline warm-up per particle count, seconds [default: 2; quick: 1].
    #[arg(long = "pipeline-warmup-s", alias = "pipeline-warmup-seconds")]
    pub pipeline_warmup_seconds: Option<f64>,
    /// Measure under load: a `nice -n 19` busy loop on every CPU for the
    /// whole run (the stack and the endpoints keep their normal priority).
    #[arg(long)]
    pub hog: bool,
    /// Write the results as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the results as a Markdown section for the README. When the file
    /// exists and holds the lines `<!-- mfnav-bench:begin -->` and
    /// `<!-- mfnav-bench:end -->`, only the text between them is replaced.
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// With `--markdown`: replace the text between
    /// `<!-- mfnav-bench:NAME:begin -->` and `<!-- mfnav-bench:NAME:end -->`
    /// instead (one README can hold several generated sections).
    #[arg(long, requires = "markdown")]
    pub section: Option<String>,
    /// Do not measure: render the table, `--markdown` and `--json` from a
    /// report an earlier run wrote with `--json` (`--plot` needs a measuring
    /// run: the JSON holds no distributions).
    #[arg(long, conflicts_with = "plot")]
    pub from_json: Option<PathBuf>,
    /// Write a plot of the latency distributions (`.svg`, or `.png`
    /// rasterised from the same SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Directory of `mfnav-bench-endpoint` and the stack's binaries
    /// [default: next to the current executable].
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
    /// World directory with `map.yaml` and `waypoints.yaml`
    /// [default: deploy/worlds/fmt-course of the workspace].
    #[arg(long)]
    pub world: Option<PathBuf>,
}

impl Default for BenchArgs {
    fn default() -> Self {
        Self {
            quick: false,
            iterations: None,
            warmup: None,
            pin: PinArg::Both,
            transports: Vec::new(),
            payloads: Vec::new(),
            no_transport: false,
            no_periodic: false,
            periodic_seconds: None,
            no_pipeline: false,
            no_driver: false,
            particles: vec![500, 2000, 5000],
            pipeline_wake: vec![Wake::Event, Wake::Predictive],
            estimator_mode: EstimatorMode::DeadReckoning,
            pipeline_sched: Sched::Other,
            pipeline_seconds: None,
            pipeline_warmup_seconds: None,
            hog: false,
            json: None,
            markdown: None,
            section: None,
            from_json: None,
            plot: None,
            bin_dir: None,
            world: None,
        }
    }
}

/// The (transport, payload, pinning) runs `args` asks for, in order.
pub fn planned_runs(args: &BenchArgs) -> Vec<(Transport, PayloadKind, Pinning)> {
    if args.no_transport {
        return Vec::new();
    }
    let transports: Vec<Transport> = if args.transports.is_empty() {
        Transport::ALL.to_vec()
    } else {
        args.transports.clone()
    };
    let payloads: Vec<PayloadKind> = if args.payloads.is_empty() {
        PayloadKind::ALL.to_vec()
    } else {
        args.payloads.clone()
    };
    let mut runs = Vec::new();
    for pin in args.pin.pinnings() {
        for &p in &payloads {
            for &t in &transports {
                if t.carries(p) && t.pingpong() {
                    runs.push((t, p, pin));
                }
            }
        }
    }
    runs
}

/// The periodic runs `args` asks for, in order: every transport of
/// [`Transport::PERIODIC`] (or those of `--transports` among them), for the
/// payloads asked (quick mode: the scan only) that it carries.
pub fn planned_periodic_runs(args: &BenchArgs) -> Vec<(Transport, PayloadKind, Pinning)> {
    if args.no_transport || args.no_periodic {
        return Vec::new();
    }
    let transports: Vec<Transport> = Transport::PERIODIC
        .into_iter()
        .filter(|t| args.transports.is_empty() || args.transports.contains(t))
        .collect();
    let payloads: Vec<PayloadKind> = match (args.payloads.is_empty(), args.quick) {
        (false, _) => args.payloads.clone(),
        (true, true) => vec![PayloadKind::Scan],
        (true, false) => PayloadKind::ALL.to_vec(),
    };
    let mut runs = Vec::new();
    for pin in args.pin.pinnings() {
        for &p in &payloads {
            for &t in &transports {
                if t.carries(p) {
                    runs.push((t, p, pin));
                }
            }
        }
    }
    runs
}
