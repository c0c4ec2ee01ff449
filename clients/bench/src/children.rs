//! The benchmark's child processes: started, followed by their stdout, checked.

use anyhow::bail;
use indicatif::ProgressBar;
use mfnav_plumbing::{ChildProcess as Child, SpawnOptions};
use std::process::Command;
use std::time::Duration;

/// Starts a benchmark process with its stdout captured (it reports progress
/// there); it dies with the benchmark and is stopped when dropped.
pub(crate) fn spawn(name: &str, cmd: Command) -> std::io::Result<Child> {
    let options = SpawnOptions {
        capture_stdout: true,
        ..SpawnOptions::default()
    };
    Child::spawn(name, cmd, &options)
}

/// A namespace of this benchmark run's own: `bench<pid>-<tag>`.
pub(crate) fn unique_namespace(tag: &str) -> String {
    format!("bench{}-{tag}", std::process::id())
}

pub(crate) fn quiet(mut cmd: Command) -> Command {
    if std::env::var_os("RUST_LOG").is_none() {
        cmd.env("RUST_LOG", "warn");
    }
    cmd
}

/// Waits for a child's line starting with `prefix`; errors name the child.
pub(crate) fn expect_line(
    child: &mut Child,
    name: &str,
    prefix: &str,
    timeout: Duration,
) -> anyhow::Result<String> {
    match child.wait_for_line(timeout, |l| l.starts_with(prefix)) {
        Some(l) => Ok(l),
        None => {
            let status = child.wait_timeout(Duration::from_millis(100));
            bail!("{name} did not report {prefix:?} within {timeout:?} (exit status: {status:?})")
        }
    }
}

/// Follows `progress N` lines until `done`.
pub(crate) fn follow(
    child: &mut Child,
    name: &str,
    bar: &ProgressBar,
    base: u64,
    stall: Duration,
) -> anyhow::Result<()> {
    follow_with(child, name, bar, base, stall, |_| {})
}

/// [`follow`], calling `on_progress(N)` at every progress line.
pub(crate) fn follow_with(
    child: &mut Child,
    name: &str,
    bar: &ProgressBar,
    base: u64,
    stall: Duration,
    mut on_progress: impl FnMut(u64),
) -> anyhow::Result<()> {
    loop {
        let Some(line) = child.wait_for_line(stall, |l| l.starts_with("progress") || l == "done")
        else {
            let status = child.wait_timeout(Duration::from_millis(100));
            bail!("{name} made no progress for {stall:?} (exit status: {status:?})");
        };
        if line == "done" {
            return Ok(());
        }
        if let Some(n) = line
            .split_whitespace()
            .nth(1)
            .and_then(|n| n.parse::<u64>().ok())
        {
            bar.set_position(base + n);
            on_progress(n);
        }
    }
}

pub(crate) fn expect_success(child: &mut Child, name: &str) -> anyhow::Result<()> {
    match child.wait_timeout(Duration::from_secs(20)) {
        Some(s) if s.success() => Ok(()),
        Some(s) => bail!("{name} failed: {s}"),
        None => {
            child.terminate(Duration::from_secs(2));
            bail!("{name} did not exit")
        }
    }
}

/// CPU time (user + system) of process `pid` so far, ns; `None` once it is gone.
pub(crate) fn process_cpu_ns(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) may hold spaces; the fields after its ')'
    // start with field 3, so utime (14) and stime (15) are the 12th and 13th.
    let rest = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: u64 = fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?;
    Some(ticks * 1_000_000_000 / clock_ticks_per_second())
}

#[allow(unsafe_code)]
fn clock_ticks_per_second() -> u64 {
    // SAFETY: sysconf only reads a system constant.
    let t = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if t > 0 { t as u64 } else { 100 }
}
