//! What a benchmark run measured: the report `--json` writes and `--from-json` reads.

use crate::args::*;
use crate::pipeline;
use crate::stats::Stats;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The settings a run resolved from its arguments.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Settings {
    /// Smoke mode.
    pub quick: bool,
    /// Recorded iterations per transport run.
    pub iterations: u64,
    /// Warm-up iterations per transport run.
    pub warmup: u64,
    /// CPUs the endpoints were pinned to: (ping, pong) for separate, and the shared one.
    pub cpus: Vec<usize>,
    /// Estimator mode of the pipeline.
    pub estimator_mode: EstimatorMode,
    /// Scheduling policy of the pipeline's processes.
    pub pipeline_sched: Sched,
    /// Scan rate of the pipeline and of the periodic runs' sender, Hz.
    pub scan_hz: f64,
    /// Recorded seconds of each periodic run.
    #[serde(default)]
    pub periodic_seconds: f64,
    /// A `nice -n 19` busy loop ran on every CPU (`--hog`).
    #[serde(default)]
    pub hog: bool,
    /// Recorded pipeline seconds per particle count.
    pub pipeline_seconds: f64,
    /// Pipeline warm-up seconds.
    pub pipeline_warmup_seconds: f64,
}

/// The machine and its load.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Machine {
    /// CPU model from /proc/cpuinfo.
    pub cpu: String,
    /// Online CPUs.
    pub cores: usize,
    /// Kernel release.
    pub kernel: String,
    /// /proc/loadavg (1, 5, 15 min) when the run started.
    pub loadavg_start: [f64; 3],
    /// /proc/loadavg when the run ended.
    pub loadavg_end: [f64; 3],
}

/// One transport measurement (one figure kind of one run).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TransportResult {
    /// Transport name (`plumbing-event`, `uds-bincode`, ...).
    pub name: String,
    /// Payload name (`scan1081`, `blob64k`, `blob1m`).
    pub payload: String,
    /// Bytes per message on this transport (shared-memory sample, or bincode encoding).
    pub payload_bytes: usize,
    /// How the receiver waits (`event`, `busy`, `blocking-read`).
    pub wakeup: String,
    /// `separate` or `same`.
    pub pinning: String,
    /// `half_rtt` (half a ping-pong round trip), `oneway` (sender stamp to
    /// receiver clock, ping-pong) or `periodic` (one way, the sender at 40 Hz).
    pub method: String,
    /// The receiver's CPU time over wall time while recording, percent of a core.
    #[serde(default)]
    pub cpu_percent: Option<f64>,
    /// The statistics.
    #[serde(flatten)]
    pub stats: Stats,
    /// Percentile curve for the plot (not serialised).
    #[serde(skip)]
    pub curve: Vec<(f64, u64)>,
}

/// The pipeline part.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct PipelineReport {
    /// What each stage measures.
    pub stage_definitions: BTreeMap<String, String>,
    /// One run per particle count.
    pub runs: Vec<pipeline::PipelineRun>,
}

/// One target of the issue, checked against this run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TargetCheck {
    /// The target.
    pub target: String,
    /// The measured value (ratio or nanoseconds).
    pub measured: f64,
    /// The limit.
    pub limit: f64,
    /// Whether the measurement meets the limit.
    pub pass: bool,
}

/// Everything a run measured.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Report {
    /// The machine and its load.
    pub machine: Machine,
    /// The resolved settings.
    pub settings: Settings,
    /// Transport results.
    pub transports: Vec<TransportResult>,
    /// Pipeline results.
    pub pipeline: PipelineReport,
    /// The LIDAR driver's added latency (absent with `--no-driver`).
    #[serde(default)]
    pub driver: Option<crate::driver::DriverLatency>,
    /// The targets.
    pub targets: Vec<TargetCheck>,
}
