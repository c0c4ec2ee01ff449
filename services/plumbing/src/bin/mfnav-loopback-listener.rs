//! Receives what `mfnav-loopback-talker` publishes and checks it: every
//! sample's content against the known pattern, and that sequence numbers and
//! stamps only increase. Prints `ready` once subscribed, one line per sample,
//! `deadline-missed` when an input's `--deadline-ms` passes without a
//! sample, and a summary line on SIGINT/SIGTERM (with `empty=N`, the
//! wake-ups that found no sample); exits 0 when all it saw was right.

#![forbid(unsafe_code)]

use anyhow::Context;
use clap::Parser;
use ipc_types::{LaserScan, Message, Odometry};
use mfnav_plumbing::{
    Control, LoopEvent, LoopExit, PlumbingError, Stack, WaitLoop, Wake,
    with_termination_signals_blocked,
};
use std::io::Write;
use std::time::Duration;

#[derive(Parser)]
#[command(
    version,
    about = "The loopback example: a listener on the stack's services"
)]
struct Args {
    /// Namespace of the services.
    #[arg(long, default_value = ipc_types::DEFAULT_NAMESPACE)]
    namespace: String,
    /// How to wake for both inputs (event, predictive, adaptive, busy).
    #[arg(long, default_value = "event")]
    wake: Wake,
    /// Deadline on both inputs, milliseconds.
    #[arg(long)]
    deadline_ms: Option<u64>,
    /// Start a thread that takes SIGINT/SIGTERM in this one's place (as a
    /// library's worker thread may): the wait loop must still end on them.
    #[arg(long)]
    signals_on_another_thread: bool,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let stack = Stack::open(&args.namespace, "loopback-listener")?;
    let odom = stack.subscriber::<Odometry>()?;
    let scan = stack.subscriber::<LaserScan>()?;
    let mut out = std::io::stdout().lock();
    writeln!(out, "ready")?;
    out.flush()?;

    let mut errors = Vec::new();
    let (mut last_odom, mut last_scan) = (None::<u64>, None::<u64>);
    let (mut odoms, mut scans, mut empty) = (0u64, 0u64, 0u64);
    let deadline = args.deadline_ms.map(Duration::from_millis);
    let mut waits = WaitLoop::new();
    let odom_input = waits.subscriber(&odom, deadline, args.wake);
    let scan_input = waits.subscriber(&scan, deadline, args.wake);
    if args.signals_on_another_thread {
        std::thread::spawn(|| {
            loop {
                std::thread::sleep(Duration::from_secs(1));
            }
        });
    }
    // With the flag the loop runs with the signals blocked in this thread:
    // the kernel hands them to the other one.
    let run = |f: &mut dyn FnMut() -> Result<LoopExit, PlumbingError>| {
        if args.signals_on_another_thread {
            with_termination_signals_blocked(f)
        } else {
            f()
        }
    };
    let exit = run(&mut || {
        waits.run(|event| {
            if let LoopEvent::DeadlineMissed(i) = event {
                let _ = writeln!(out, "deadline-missed {i}");
            }
            let result = match event {
                LoopEvent::Ready(i) if i == odom_input => odom.drain(|m| {
                    let k = m.header().seq;
                    if last_odom.is_some_and(|l| k <= l) {
                        errors.push(format!("odometry seq {k} after {last_odom:?}"));
                    }
                    if m.pose.x != k as f64 || m.header.stamp_ns != k * 1_000_000 {
                        errors.push(format!(
                            "odometry {k} has x={} stamp={}",
                            m.pose.x, m.header.stamp_ns
                        ));
                    }
                    last_odom = Some(k);
                    odoms += 1;
                    let _ = writeln!(out, "odom {k} {} {}", m.header.stamp_ns, m.pose.x);
                }),
                LoopEvent::Ready(i) if i == scan_input => scan.drain(|m| {
                    let k = m.header.seq;
                    if last_scan.is_some_and(|l| k <= l) {
                        errors.push(format!("scan seq {k} after {last_scan:?}"));
                    }
                    let wrong = m
                        .ranges()
                        .iter()
                        .enumerate()
                        .filter(|&(i, &r)| r != (k * 10_000 + i as u64) as f32 / 1000.0)
                        .count();
                    if wrong > 0 || m.beam_count != 1081 {
                        errors.push(format!("scan {k}: {wrong} wrong beams of {}", m.beam_count));
                    }
                    last_scan = Some(k);
                    scans += 1;
                    let r = m.ranges();
                    let _ = writeln!(
                        out,
                        "scan {k} {} {} {} {}",
                        m.header.stamp_ns,
                        r.len(),
                        r[0],
                        r[r.len() - 1]
                    );
                }),
                _ => Ok(mfnav_plumbing::Drained {
                    delivered: 1,
                    ..Default::default()
                }),
            };
            if result.as_ref().is_ok_and(|d| d.delivered + d.dropped == 0) {
                empty += 1;
            }
            let _ = out.flush();
            match result {
                Ok(_) => Control::Continue,
                Err(e) => {
                    errors.push(e.to_string());
                    Control::Stop
                }
            }
        })
    });
    let exit = exit.context("wait loop failed")?;
    writeln!(
        out,
        "summary odoms={odoms} scans={scans} empty={empty} dropped={} errors={} exit={exit:?}",
        odom.dropped() + scan.dropped(),
        errors.len()
    )?;
    for e in &errors {
        eprintln!("loopback-listener: {e}");
    }
    anyhow::ensure!(errors.is_empty(), "{} samples were wrong", errors.len());
    Ok(())
}
