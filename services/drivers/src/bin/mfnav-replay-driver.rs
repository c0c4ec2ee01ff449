//! `mfnav-replay-driver`: a recorded robot log as a sensor driver process.
//!
//! Reads a ROS 1 bag (`sensor_msgs/LaserScan`, `nav_msgs/Odometry`; bz2 and
//! lz4 chunks) or a CARMEN log (`ODOM`, `FLASER`, `ROBOTLASER1`; plain or
//! gzip) with the readers of `mfnav-logs`, and publishes its scans and
//! odometry into the stack, interleaved by stamp (all odometry up to a
//! scan's stamp before the scan), with the log's own stamps. A CARMEN log
//! without `ODOM` lines (the Radish `.clf` files) gets its odometry from the
//! laser lines' odometry pose. Messages of other types and topics are skipped;
//! their counts are logged at the end. The logs carry no ground truth, so no
//! `ground_truth` topic is published.
//!
//! Clock modes:
//!
//! - `recorded`: the log's timing, paced by a `WaitLoop` timer (`--tick-ms`):
//!   every tick publishes what is due by then.
//! - `accelerated`: the same at `--speed` times the recorded rate.
//! - `lockstep`: after each scan, waits for the `PoseEstimate` whose
//!   `scan_seq` is the scan's wire sequence number before sending the next;
//!   no answer within `--answer-timeout-ms` is an error.
//!
//! The bag container is read by `mfnav-logs`' own reader. The maintained
//! crate, `rosbag` 0.6.3, was checked and does not serve: it panics on
//! truncated files and reports no offsets (details in `mfnav_logs`). The
//! chunks are decompressed with `bzip2` and `lz4_flex`, gzip with `flate2`.
//!
//! The whole file is read and checked before the first message goes out: a
//! truncated or corrupt file stops the driver (exit 1) with the readers'
//! message, which names the byte offset (bags) or line and field (CARMEN).
//! At the end of the log the driver prints a summary line on stdout and
//! exits 0.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use clap::{Parser, ValueEnum};
use ipc_types::{LaserScan, Odometry, PoseEstimate};
use mfnav_logs::LogEvent;
use mfnav_logs::raw::{RawLog, load_raw_log};
use mfnav_plumbing::bridge::{fill_odom_msg, fill_scan_msg};
use mfnav_plumbing::{Control, LoopEvent, Stack, WaitLoop};

/// Clock modes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Mode {
    /// The log's own timing.
    Recorded,
    /// The log's timing sped up by `--speed`.
    Accelerated,
    /// Wait for the estimator's answer to every scan.
    Lockstep,
}

#[derive(Parser)]
#[command(about = "Replays a recorded log (ROS 1 bag or CARMEN) as scan and odom")]
struct Args {
    /// The log: `.bag`, or CARMEN `.clf` / `.log` / `.gz`.
    #[arg(long)]
    log: PathBuf,
    /// Namespace of the stack's services.
    #[arg(long, default_value = ipc_types::DEFAULT_NAMESPACE)]
    namespace: String,
    /// Clock mode.
    #[arg(long, value_enum, default_value_t = Mode::Recorded)]
    mode: Mode,
    /// Accelerated mode: times the recorded rate.
    #[arg(long, default_value_t = 10.0)]
    speed: f64,
    /// First scan to replay (index into the log's scans).
    #[arg(long, default_value_t = 0)]
    start_index: usize,
    /// Scans to replay (default: to the end of the log).
    #[arg(long)]
    count: Option<usize>,
    /// Recorded and accelerated modes: timer period, milliseconds.
    #[arg(long, default_value_t = 2)]
    tick_ms: u64,
    /// Lockstep: how long to wait for the pose answering a scan.
    #[arg(long, default_value_t = 10_000)]
    answer_timeout_ms: u64,
    /// Subscribers of scan and odom to wait for before the first message.
    #[arg(long, default_value_t = 1)]
    wait_for_subscribers: usize,
}

/// The events to send: scans `start..start + count` and the odometry over
/// their time span (from the last sample at or before the first scan).
fn events(log: &RawLog, start: usize, count: Option<usize>) -> anyhow::Result<Vec<LogEvent<'_>>> {
    if start >= log.scans.len() {
        bail!(
            "--start-index {start} is past the log's {} scans",
            log.scans.len()
        );
    }
    let end = count.map_or(log.scans.len(), |n| (start + n).min(log.scans.len()));
    let scans = &log.scans[start..end];
    let (t0, t1) = (scans[0].stamp_ns, scans[scans.len() - 1].stamp_ns);
    let first = log
        .odom
        .partition_point(|o| o.stamp_ns <= t0)
        .saturating_sub(1);
    let odom = log.odom[first.min(log.odom.len())..]
        .iter()
        .take_while(|o| o.stamp_ns <= t1);
    Ok(mfnav_logs::merge_events(scans, odom))
}

fn main() -> anyhow::Result<()> {
    mfnav_plumbing::init_logging();
    let args = Args::parse();
    if args.mode == Mode::Accelerated && !(args.speed.is_finite() && args.speed > 0.0) {
        bail!("--speed {} must be a positive number", args.speed);
    }
    let t = Instant::now();
    let log = load_raw_log(&args.log).with_context(|| format!("reading {}", args.log.display()))?;
    let events = events(&log, args.start_index, args.count)?;
    let scans_total = events
        .iter()
        .filter(|e| matches!(e, LogEvent::Scan(_)))
        .count();
    tracing::info!(
        log = %args.log.display(),
        scans = scans_total,
        odom = events.len() - scans_total,
        odom_from_laser = log.odom_from_laser,
        read_s = t.elapsed().as_secs_f64(),
        mode = ?args.mode,
        "log read"
    );

    let stack = Stack::open(&args.namespace, "replay-driver")?;
    let scan_pub = stack.publisher::<LaserScan>()?;
    let odom_pub = stack.publisher::<Odometry>()?;
    let poses = stack.subscriber::<PoseEstimate>()?;

    let mut waits = WaitLoop::new();
    let pose_in = waits.input(poses.listener(), None);
    let timer = waits.timer(match args.mode {
        Mode::Lockstep => Duration::from_millis(20),
        _ => Duration::from_millis(args.tick_ms.max(1)),
    });
    let speed = match args.mode {
        Mode::Accelerated => args.speed,
        _ => 1.0,
    };
    let answer_timeout = Duration::from_millis(args.answer_timeout_ms);
    let t0 = events[0].stamp_ns();

    let mut next = 0usize;
    let mut started: Option<Instant> = None;
    let mut awaiting: Option<(u64, Instant)> = None;
    let (mut sent_scans, mut sent_odom, mut answered) = (0usize, 0usize, 0usize);
    let mut failure: Option<anyhow::Error> = None;

    // Publishes one event; returns the scan's wire sequence number for scans.
    let publish = |e: &LogEvent<'_>| -> anyhow::Result<Option<u64>> {
        match e {
            LogEvent::Odom(o) => {
                odom_pub.publish_with(|m| fill_odom_msg(o, m))?;
                Ok(None)
            }
            LogEvent::Scan(s) => {
                let mut fill_error = None;
                let seq = scan_pub.publish_with(|m| {
                    if let Err(err) = fill_scan_msg(s, m) {
                        fill_error = Some(err);
                    }
                })?;
                if let Some(err) = fill_error {
                    bail!("scan at {} ns: {err}", s.stamp_ns);
                }
                Ok(Some(seq))
            }
        }
    };

    let exit = waits.run(|event| {
        let step: anyhow::Result<bool> = (|| {
            if started.is_none() {
                let ready = scan_pub.subscriber_count() >= args.wait_for_subscribers
                    && odom_pub.subscriber_count() >= args.wait_for_subscribers;
                if !ready {
                    return Ok(false);
                }
                tracing::info!("subscribers present: starting the replay");
                started = Some(Instant::now());
            }
            match args.mode {
                Mode::Recorded | Mode::Accelerated => {
                    // Poses are not waited for; drop them as they come.
                    poses.drain(|_| {})?;
                    if event != LoopEvent::Timer(timer) {
                        return Ok(false);
                    }
                    let elapsed = started.expect("started").elapsed().as_secs_f64();
                    let due = t0 + (elapsed * speed * 1e9) as u64;
                    while next < events.len() && events[next].stamp_ns() <= due {
                        match publish(&events[next])? {
                            Some(_) => sent_scans += 1,
                            None => sent_odom += 1,
                        }
                        next += 1;
                    }
                    Ok(next == events.len())
                }
                Mode::Lockstep => {
                    if let Some((k, since)) = awaiting {
                        let mut got = false;
                        poses.drain(|m| got |= m.scan_seq == k)?;
                        if !got {
                            if since.elapsed() > answer_timeout {
                                bail!(
                                    "scan {k} was not answered within {answer_timeout:?}: the estimator did not publish a pose for it"
                                );
                            }
                            return Ok(false);
                        }
                        answered += 1;
                        awaiting = None;
                    } else if event == LoopEvent::Ready(pose_in) {
                        poses.drain(|_| {})?;
                    }
                    // Odometry up to and including the next scan.
                    while next < events.len() {
                        let seq = publish(&events[next])?;
                        next += 1;
                        if let Some(seq) = seq {
                            sent_scans += 1;
                            awaiting = Some((seq, Instant::now()));
                            break;
                        }
                        sent_odom += 1;
                    }
                    Ok(awaiting.is_none() && next == events.len())
                }
            }
        })();
        match step {
            Ok(false) => Control::Continue,
            Ok(true) => Control::Stop,
            Err(e) => {
                failure = Some(e);
                Control::Stop
            }
        }
    })?;
    if let Some(e) = failure {
        return Err(e.context("replay failed"));
    }
    let wall = started.map_or(0.0, |s| s.elapsed().as_secs_f64());
    let log_s = (events[events.len() - 1].stamp_ns() - t0) as f64 * 1e-9;
    if !log.skipped.is_empty() {
        let s: Vec<String> = log
            .skipped
            .iter()
            .map(|(k, v)| format!("{k}: {v}"))
            .collect();
        tracing::info!(
            "skipped messages (unknown types or topics): {}",
            s.join(", ")
        );
    }
    let complete = next == events.len() && awaiting.is_none();
    tracing::info!(
        ?exit,
        scans = sent_scans,
        odom = sent_odom,
        answered,
        log_s,
        wall_s = wall,
        "replay driver stopping"
    );
    let skipped_total: usize = log.skipped.values().sum();
    println!(
        "replay {}: scans={sent_scans} odom={sent_odom} answered={answered} skipped={skipped_total} log_s={log_s:.3} wall_s={wall:.3}",
        if complete { "done" } else { "interrupted" }
    );
    Ok(())
}
