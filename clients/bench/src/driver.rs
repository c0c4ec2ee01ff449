//! The LIDAR driver's added latency: `mfnav-urg-driver` reading a
//! UTM-30LX's 1081-step `ME` stream (ranges and intensities) from
//! `mfnav-urg-sim` over loopback TCP, from the moment the last byte of a
//! scan was read to the moment its `LaserScan` is in shared memory
//! (decoding, checksums, unit conversion, publishing), as the driver itself
//! times it (`--latency-out`). The emulator serves the scans of a simulator
//! standing still (`mfnav-sim-driver --no-scan`), so the run also shows the
//! rate the stack sees from the sensor.

use crate::children::{spawn, unique_namespace};
use crate::stats::Stats;
use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// What the driver run measured.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DriverLatency {
    /// The driver and how it reads (`mfnav-urg-driver, ME over TCP`).
    pub driver: String,
    /// Beams per scan.
    pub beams: usize,
    /// Scans per second the driver published (first to last read).
    pub scan_hz: f64,
    /// Bytes read to sample published.
    #[serde(flatten)]
    pub stats: Stats,
}

/// One driver run: the processes, in `dir`, for `warmup` + `seconds`.
pub(crate) struct DriverRunner<'a> {
    pub bin_dir: &'a Path,
    pub world: &'a Path,
    pub dir: &'a Path,
    pub seconds: f64,
    pub warmup: f64,
}

/// The UTM-30LX's steps AMIN..=AMAX, what `mfnav-urg-sim` serves.
const BEAMS: usize = 1081;

impl DriverRunner<'_> {
    fn bin(&self, name: &str) -> anyhow::Result<Command> {
        let p = self.bin_dir.join(name);
        if !p.exists() {
            bail!(
                "{} not found; build it first: cargo build -p mfnav-drivers (same profile)",
                p.display()
            );
        }
        let mut cmd = Command::new(p);
        if std::env::var_os("RUST_LOG").is_none() {
            // The driver's warning until the simulator's clock is known is expected.
            cmd.env("RUST_LOG", "error");
        }
        Ok(cmd)
    }

    /// Runs the processes and reads the driver's figures.
    pub fn execute(&self) -> anyhow::Result<DriverLatency> {
        let ns = unique_namespace("urg");
        let map = self.world.join("map.yaml");
        if !map.exists() {
            bail!("{} not found (pass --world)", map.display());
        }
        let start = "0,0,1.5707963267948966";
        let out = self.dir.join("urg-driver-latency.txt");

        let mut emulator = {
            let mut cmd = self.bin("mfnav-urg-sim")?;
            cmd.args(["--namespace", &ns, "--tcp", "127.0.0.1:0", "--map"])
                .arg(&map);
            spawn("mfnav-urg-sim", cmd).context("starting the emulator")?
        };
        let addr = emulator
            .wait_for_line(Duration::from_secs(30), |l| l.starts_with("tcp "))
            .and_then(|l| l.split_once(' ').map(|(_, a)| a.to_string()))
            .context("the emulator did not say where it serves")?;
        let mut sim = {
            let mut cmd = self.bin("mfnav-sim-driver")?;
            cmd.args(["--namespace", &ns, "--map"]).arg(&map).args([
                "--start",
                start,
                "--mode",
                "realtime",
                "--no-scan",
            ]);
            spawn("mfnav-sim-driver", cmd).context("starting the simulator")?
        };
        let mut driver = {
            let mut cmd = self.bin("mfnav-urg-driver")?;
            cmd.args(["--namespace", &ns, "--tcp", &addr])
                .args(["--clock-from", "ground-truth", "--latency-out"])
                .arg(&out);
            spawn("mfnav-urg-driver", cmd).context("starting the driver")?
        };
        let began = Instant::now();
        std::thread::sleep(Duration::from_secs_f64(self.warmup + self.seconds));
        let grace = Duration::from_secs(5);
        let driver_exit = driver.terminate(grace);
        sim.terminate(grace);
        emulator.terminate(grace);
        if !driver_exit.success() {
            bail!("mfnav-urg-driver exited with {driver_exit}");
        }
        let text =
            std::fs::read_to_string(&out).with_context(|| format!("reading {}", out.display()))?;
        let rows = parse_rows(&text).with_context(|| format!("in {}", out.display()))?;
        let first_read = rows.first().map_or(0.0, |r| r.0);
        // The warm-up counts from the first scan, not from the start (the
        // processes take a moment to find each other).
        let recorded: Vec<(f64, u64)> = rows
            .into_iter()
            .filter(|r| r.0 >= first_read + self.warmup)
            .collect();
        if recorded.len() < 2 {
            bail!(
                "the driver published {} scans in {:.1} s after the warm-up",
                recorded.len(),
                began.elapsed().as_secs_f64()
            );
        }
        let span = recorded[recorded.len() - 1].0 - recorded[0].0;
        let samples: Vec<u64> = recorded.iter().map(|r| r.1).collect();
        Ok(DriverLatency {
            driver: "mfnav-urg-driver, ME over loopback TCP".into(),
            beams: BEAMS,
            scan_hz: (recorded.len() - 1) as f64 / span.max(1e-9),
            stats: Stats::of_samples(&samples),
        })
    }
}

/// The lines `read_at_s added_ns` of `--latency-out`.
fn parse_rows(text: &str) -> anyhow::Result<Vec<(f64, u64)>> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            let mut it = l.split_whitespace();
            let at = it.next().and_then(|v| v.parse::<f64>().ok());
            let ns = it.next().and_then(|v| v.parse::<u64>().ok());
            match (at, ns) {
                (Some(at), Some(ns)) if at.is_finite() => Ok((at, ns)),
                _ => bail!("line {}: expected `read_at_s added_ns`, got {l:?}", i + 1),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_parse_and_bad_lines_are_named() {
        assert_eq!(
            parse_rows("1.5 2000\n\n1.525 1800\n").unwrap(),
            vec![(1.5, 2000), (1.525, 1800)]
        );
        let e = parse_rows("1.5 2000\n1.525\n").unwrap_err().to_string();
        assert!(e.contains("line 2"), "{e}");
    }
}
