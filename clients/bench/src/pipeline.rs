//! The pipeline measurement: the real stack processes in realtime mode,
//! watched from outside by an observer process.
//!
//! The stack's processes stamp their messages with simulated time and are not
//! changed for the benchmark, so wall-clock stage latencies are measured by an
//! observer (`mfnav-bench-endpoint observe`): a separate process that
//! subscribes `scan`, `pose` and `cmd_vel` like any other client, waits on a
//! `WaitLoop` (event wake-up, no busy polling) and reads `CLOCK_MONOTONIC`
//! when it receives each sample. A pose is matched to its scan by
//! `pose.scan_seq`, a command by `cmd_vel.scan_seq`.
//!
//! What each stage measures (all as seen by the observer):
//!
//! - `scan_to_pose`: observer receives pose(k) - observer receives scan(k) =
//!   the estimator's wake-up on scan k, its cycle (odometry integration,
//!   filter update, waypoint filter, publishing waypoints then pose) and the
//!   pose's delivery to the observer, minus the scan's delivery to the
//!   observer. The driver-publish -> estimator-receive hop is inside it; its
//!   cost alone is the `plumbing-event` scan row of the transport table.
//! - `pose_to_cmd`: observer receives cmd_vel(k) - observer receives pose(k):
//!   the navigator's wake-up, planning and publishing, with the same
//!   observer offsets.
//! - `scan_to_cmd`: observer receives cmd_vel(k) - observer receives scan(k):
//!   the whole chain. The scan's own stamp is simulated time; the observer's
//!   receipt of the scan stands for its publication, so this is also
//!   "scan stamp -> cmd_vel" on the wall clock, minus the one observer hop
//!   (a few microseconds, see the transport table).
//! - `scan_interval`: time between the observer's receipts of consecutive
//!   scans (25 ms at 40 Hz): the driver's pacing and its jitter.
//!
//! Every figure includes the observer's own wake-up latency for the later
//! sample minus that for the earlier one; on 2 cores the observer competes
//! with the stack for the CPU, so it is an upper bound on the stack's own
//! latency, not a lower one.

use crate::clock::now_ns;
use crate::stats::Stats;
use anyhow::{Context, bail};
use ipc_types::{LaserScan, PoseEstimate, VelocityCommand};
use mfnav_plumbing::{Control, LoopEvent, Stack, WaitLoop};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Stage names and what they measure (for the JSON and the README).
pub const STAGES: [(&str, &str); 4] = [
    (
        "scan_to_pose",
        "observer receipt of pose(k) - of scan(k): driver publish -> estimator receive + estimator compute + pose publish",
    ),
    (
        "pose_to_cmd",
        "observer receipt of cmd_vel(k) - of pose(k): estimator publish -> navigator receive + navigator compute + cmd publish",
    ),
    (
        "scan_to_cmd",
        "observer receipt of cmd_vel(k) - of scan(k): scan publication -> cmd_vel, the whole chain",
    ),
    (
        "scan_interval",
        "between observer receipts of consecutive scans: the driver's 40 Hz pacing",
    ),
];

/// Arguments of `mfnav-bench-endpoint observe`.
#[derive(Debug, Clone, clap::Args)]
pub struct ObserverArgs {
    /// Namespace of the stack.
    #[arg(long)]
    pub namespace: String,
    /// Scans to record after the warm-up.
    #[arg(long)]
    pub scans: u64,
    /// Scans before recording starts.
    #[arg(long)]
    pub warmup: u64,
    /// Records are written here (JSON).
    #[arg(long)]
    pub out: PathBuf,
    /// Stop when no scan arrives for this long once scans flowed, ms.
    #[arg(long, default_value_t = 2000)]
    pub idle_ms: u64,
    /// Give up when no scan arrives this long after start, ms.
    #[arg(long, default_value_t = 60_000)]
    pub startup_ms: u64,
}

/// What the observer saw of one scan (CLOCK_MONOTONIC ns; 0 = never).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub struct ScanRecord {
    /// The scan's sequence number.
    pub seq: u64,
    /// The scan's (simulated) stamp.
    pub stamp_ns: u64,
    /// Receipt of the scan.
    pub scan_rx: u64,
    /// Receipt of the pose answering it.
    pub pose_rx: u64,
    /// Receipt of the first cmd_vel answering it.
    pub cmd_rx: u64,
    /// Pose particles the estimator reported in the answering pose.
    #[serde(default)]
    pub particle_count: u32,
}

/// Runs the observer to completion (the body of the observer process).
pub fn run_observer(args: &ObserverArgs) -> anyhow::Result<()> {
    let stack = Stack::open(&args.namespace, "bench-observer")?;
    let scans = stack.subscriber::<LaserScan>()?;
    let poses = stack.subscriber::<PoseEstimate>()?;
    let cmds = stack.subscriber::<VelocityCommand>()?;
    println!("ready");
    let mut records: BTreeMap<u64, ScanRecord> = BTreeMap::new();
    let wanted = args.warmup + args.scans;
    let mut seen = 0u64;
    let started = Instant::now();
    let mut waits = WaitLoop::new();
    let idle = Duration::from_millis(args.idle_ms.max(1));
    let scan_in = waits.input(scans.listener(), Some(idle));
    let pose_in = waits.input(poses.listener(), None);
    let cmd_in = waits.input(cmds.listener(), None);
    let mut failure: Option<anyhow::Error> = None;
    let mut done = false;
    waits.run(|event| {
        let step = (|| -> anyhow::Result<Control> {
            // Later stages drain the earlier ones first, so a scan is always
            // timed before its pose and a pose before its command.
            let drain_scans = |records: &mut BTreeMap<u64, ScanRecord>, seen: &mut u64| {
                scans.drain(|m| {
                    let r = records.entry(m.header.seq).or_default();
                    r.seq = m.header.seq;
                    r.stamp_ns = m.header.stamp_ns;
                    r.scan_rx = now_ns();
                    *seen += 1;
                })
            };
            match event {
                LoopEvent::Ready(i) if i == scan_in => {
                    let before = seen;
                    drain_scans(&mut records, &mut seen)?;
                    if seen / 40 != before / 40 {
                        println!("progress {seen}");
                    }
                }
                LoopEvent::Ready(i) if i == pose_in => {
                    drain_scans(&mut records, &mut seen)?;
                    poses.drain(|m| {
                        let r = records.entry(m.scan_seq).or_default();
                        if r.pose_rx == 0 {
                            r.pose_rx = now_ns();
                            r.particle_count = m.particle_count;
                        }
                    })?;
                }
                LoopEvent::Ready(i) if i == cmd_in => {
                    drain_scans(&mut records, &mut seen)?;
                    poses.drain(|m| {
                        let r = records.entry(m.scan_seq).or_default();
                        if r.pose_rx == 0 {
                            r.pose_rx = now_ns();
                            r.particle_count = m.particle_count;
                        }
                    })?;
                    cmds.drain(|m| {
                        let r = records.entry(m.scan_seq).or_default();
                        if r.cmd_rx == 0 {
                            r.cmd_rx = now_ns();
                        }
                    })?;
                }
                LoopEvent::DeadlineMissed(i) if i == scan_in => {
                    if seen > 0 {
                        // The driver stopped (course finished or ended): keep what we have.
                        done = true;
                        return Ok(Control::Stop);
                    }
                    if started.elapsed() > Duration::from_millis(args.startup_ms) {
                        bail!("no scan within {} ms of start", args.startup_ms);
                    }
                }
                _ => {}
            }
            // Two more scans give the last wanted one time to be answered.
            if seen >= wanted + 2 {
                done = true;
                return Ok(Control::Stop);
            }
            Ok(Control::Continue)
        })();
        match step {
            Ok(c) => c,
            Err(e) => {
                failure = Some(e);
                Control::Stop
            }
        }
    })?;
    if let Some(e) = failure {
        return Err(e);
    }
    if !done {
        bail!("interrupted after {seen} scans");
    }
    let list: Vec<ScanRecord> = records.into_values().filter(|r| r.scan_rx > 0).collect();
    std::fs::write(&args.out, serde_json::to_vec(&list)?)
        .with_context(|| format!("writing {}", args.out.display()))?;
    println!("done");
    Ok(())
}

/// One pipeline run: a particle count and the statistics of its stages.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PipelineRun {
    /// Pose particles of the estimator.
    pub particles: usize,
    /// Scans recorded (after the warm-up).
    pub scans: u64,
    /// Of those, scans a pose answered.
    pub with_pose: u64,
    /// Of those, scans a cmd_vel answered.
    pub with_cmd: u64,
    /// Particle counts the estimator reported in its poses (min, max) over
    /// the recorded scans: the configuration really took effect.
    pub reported_particles: (u32, u32),
    /// Statistics per stage (see [`STAGES`]).
    pub stages: BTreeMap<String, Stats>,
    /// Estimates of the stages the observer cannot see directly, medians in
    /// ns (see [`derive_p50`]); empty when the run measured no transports.
    #[serde(default)]
    pub derived_p50_ns: BTreeMap<String, u64>,
    /// How the estimator and the navigator woke for their inputs
    /// (`event`, `predictive`, ...).
    #[serde(default = "event_wake")]
    pub wake: String,
    /// CPU time over wall time of each stack process over the recorded
    /// scans, percent of one core.
    #[serde(default)]
    pub cpu_percent: BTreeMap<String, f64>,
}

fn event_wake() -> String {
    "event".to_string()
}

/// Splits the observed stages with the transport hop measured in the same
/// run (`hop_ns`: the `plumbing-event` one-way median of the scan, separate
/// cores): a hop each for driver -> estimator and estimator -> navigator,
/// and the rest of `scan_to_pose` / `pose_to_cmd` as the processes' cycles.
/// Medians do not subtract exactly: these are estimates, labelled as such.
pub fn derive_p50(run: &mut PipelineRun, hop_ns: u64) {
    let p50 = |k: &str| run.stages.get(k).map_or(0, |s| s.p50_ns);
    let (s2p, p2c) = (p50("scan_to_pose"), p50("pose_to_cmd"));
    let d = &mut run.derived_p50_ns;
    d.insert("driver_to_estimator_hop".into(), hop_ns);
    d.insert("estimator_cycle".into(), s2p.saturating_sub(hop_ns));
    d.insert("estimator_to_navigator_hop".into(), hop_ns);
    d.insert("navigator_cycle".into(), p2c.saturating_sub(hop_ns));
}

/// Turns the observer's records into stage statistics, skipping the first
/// `warmup` scans and keeping at most `scans`.
pub fn analyse(particles: usize, records: &[ScanRecord], warmup: u64, scans: u64) -> PipelineRun {
    let mut sorted: Vec<ScanRecord> = records.to_vec();
    sorted.sort_by_key(|r| r.seq);
    let kept: Vec<&ScanRecord> = sorted
        .iter()
        .skip(warmup as usize)
        .take(scans as usize)
        .collect();
    let mut s2p = Vec::new();
    let mut p2c = Vec::new();
    let mut s2c = Vec::new();
    let mut interval = Vec::new();
    for r in &kept {
        if r.pose_rx > 0 {
            s2p.push(r.pose_rx.saturating_sub(r.scan_rx));
        }
        if r.pose_rx > 0 && r.cmd_rx > 0 {
            p2c.push(r.cmd_rx.saturating_sub(r.pose_rx));
        }
        if r.cmd_rx > 0 {
            s2c.push(r.cmd_rx.saturating_sub(r.scan_rx));
        }
    }
    for w in kept.windows(2) {
        if w[1].seq == w[0].seq + 1 {
            interval.push(w[1].scan_rx.saturating_sub(w[0].scan_rx));
        }
    }
    let counts = kept
        .iter()
        .filter(|r| r.pose_rx > 0)
        .map(|r| r.particle_count);
    let reported_particles = (counts.clone().min().unwrap_or(0), counts.max().unwrap_or(0));
    let mut stages = BTreeMap::new();
    stages.insert("scan_to_pose".to_string(), Stats::of_samples(&s2p));
    stages.insert("pose_to_cmd".to_string(), Stats::of_samples(&p2c));
    stages.insert("scan_to_cmd".to_string(), Stats::of_samples(&s2c));
    stages.insert("scan_interval".to_string(), Stats::of_samples(&interval));
    PipelineRun {
        particles,
        scans: kept.len() as u64,
        with_pose: s2p.len() as u64,
        with_cmd: s2c.len() as u64,
        reported_particles,
        stages,
        derived_p50_ns: BTreeMap::new(),
        wake: event_wake(),
        cpu_percent: BTreeMap::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_pair_answers_with_their_scans() {
        let records: Vec<ScanRecord> = (0..10u64)
            .map(|k| ScanRecord {
                seq: k,
                stamp_ns: k * 25_000_000,
                scan_rx: 1_000_000 + k * 25_000_000,
                pose_rx: if k == 5 {
                    0
                } else {
                    1_000_000 + k * 25_000_000 + 2_000_000
                },
                cmd_rx: if k == 5 {
                    0
                } else {
                    1_000_000 + k * 25_000_000 + 2_500_000
                },
                particle_count: 2000,
            })
            .collect();
        let run = analyse(2000, &records, 2, 100);
        assert_eq!(run.scans, 8);
        assert_eq!(run.with_pose, 7);
        assert_eq!(run.with_cmd, 7);
        assert_eq!(run.reported_particles, (2000, 2000));
        let s2c = run.stages["scan_to_cmd"];
        assert!((2_490_000..=2_510_000).contains(&s2c.p50_ns));
        let p2c = run.stages["pose_to_cmd"];
        assert!((499_000..=501_000).contains(&p2c.p50_ns));
        assert_eq!(run.stages["scan_interval"].samples, 7);
    }
}
