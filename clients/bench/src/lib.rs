//! `mfnav bench`: latency of the transports and of the stack's pipeline on
//! this machine, every endpoint a separate process.
//!
//! [`run`] is the whole command (`mfnav bench` calls it with its
//! [`BenchArgs`]). It starts `mfnav-bench-endpoint` processes (found next to
//! the current executable, or in `--bin-dir`) and never measures in its own
//! process:
//!
//! 1. **Transport** ([`transport`]): ping-pong between two endpoint processes
//!    for each transport (the stack's plumbing with event wake-up and with busy
//!    polling, bare iceoryx2 with an event and busy, a Unix stream socket and
//!    UDP loopback carrying bincode), payload (1081-beam `LaserScan`, 64 KiB,
//!    1 MiB) and pinning (`separate` cores, `same` core). Two figures per
//!    run: half the round trip, and the one-way time from the sender's
//!    `CLOCK_MONOTONIC` stamp to the receiver's clock (the clock is shared
//!    by all processes).
//! 2. **Pipeline** ([`pipeline`]): `mfnav-sim-driver --mode realtime`,
//!    `mfnav-estimator` and `mfnav-navigator` for each particle count, watched
//!    by an observer process that times scans, poses and commands.
//! 3. **Driver** ([`driver`]): `mfnav-urg-driver` reading the 1081-step
//!    stream of `mfnav-urg-sim` over loopback TCP; its added latency from
//!    the last byte read to the sample in shared memory, and the scan rate.
//!
//! Histograms are HdrHistograms; the warm-up is excluded; results go to a
//! terminal table and optionally `--json`, `--markdown` (README table naming
//! the CPU) and `--plot` (SVG). `--quick` is the smoke mode CI runs.
//!
//! ```text
//! mfnav bench --quick --json /tmp/bench.json
//! mfnav bench --pin both --json bench.json --markdown bench.md --plot bench.svg
//! ```

// Unsafe code is allowed only where an item says so, with its reason.
#![deny(unsafe_code)]
#![deny(missing_docs)]

pub mod clock;
pub mod driver;
pub mod payload;
pub mod pipeline;
pub mod report;
pub mod stats;
pub mod transport;

mod args;
mod children;
mod machine;
mod measure;
mod results;

pub use args::*;
pub use machine::machine_info;
pub use measure::measure;
pub use results::*;

use anyhow::Context;

/// Runs the benchmark (`mfnav bench`).
pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    // Outputs are checked before minutes of measuring; `-` is stdout.
    mfnav_output::check_all([&args.json, &args.markdown, &args.plot])?;
    if args.plot.as_ref().is_some_and(|p| p.as_os_str() == "-") {
        anyhow::bail!("--plot -: the plot is a file (.svg or .png); give it a path");
    }
    if let Some(p) = &args.plot {
        mfnav_figure::format_of(p)?;
    }
    let report = match &args.from_json {
        Some(p) => serde_json::from_slice::<Report>(
            &std::fs::read(p).with_context(|| format!("reading {}", p.display()))?,
        )
        .with_context(|| format!("{} is not a report of mfnav bench --json", p.display()))?,
        None => measure(&args)?,
    };
    print!("{}", report::terminal_table(&report));
    if let Some(p) = &args.json {
        let out = mfnav_output::Output::new(p);
        out.write(serde_json::to_string_pretty(&report)? + "\n")?;
        eprintln!("wrote {}", out.display());
    }
    if let Some(p) = &args.markdown {
        let out = mfnav_output::Output::new(p);
        let mut section = report::markdown(&report);
        if let Some(name) = &args.section {
            section = section.replacen(
                "### Measured latency",
                &format!("#### Measured latency: {name}"),
                1,
            );
        }
        let existing = (!out.is_stdout())
            .then(|| std::fs::read_to_string(p).ok())
            .flatten();
        let text = match existing.as_deref().and_then(|e| match &args.section {
            Some(name) => report::splice_between(
                e,
                &format!("<!-- mfnav-bench:{name}:begin -->"),
                &format!("<!-- mfnav-bench:{name}:end -->"),
                &section,
            ),
            None => report::splice(e, &section),
        }) {
            Some(spliced) => spliced,
            None => section,
        };
        out.write(text)?;
        eprintln!("wrote {}", out.display());
    }
    if let Some(p) = &args.plot {
        report::plot(&report, p)?;
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}
