//! `mfnav-bench-endpoint`: one endpoint process of `mfnav bench`.
//!
//! Started by the benchmark, never by hand: `transport` is one side of a
//! ping-pong, `observe` watches a running stack's scan, pose and cmd_vel,
//! `hog` keeps a CPU busy for the loaded runs.
//! Each prints `ready` once its ports exist, `progress N` now and then, and
//! `done` after it wrote its samples.

#![forbid(unsafe_code)]

use clap::{Parser, Subcommand};
use mfnav_bench::pipeline::{ObserverArgs, run_observer};
use mfnav_bench::transport::{EndpointArgs, run_endpoint};

#[derive(Parser)]
#[command(
    version,
    about = "One endpoint process of `mfnav bench` (started by the benchmark)"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// One side of a transport ping-pong.
    Transport(EndpointArgs),
    /// The pipeline observer.
    Observe(ObserverArgs),
    /// A CPU hog for `mfnav bench --hog`: spins on one CPU until killed
    /// (the benchmark starts it under `nice -n 19`).
    Hog {
        /// CPU to spin on.
        #[arg(long)]
        cpu: usize,
    },
}

fn main() -> anyhow::Result<()> {
    mfnav_plumbing::init_logging();
    match Cli::parse().command {
        Cmd::Transport(a) => run_endpoint(&a),
        Cmd::Observe(a) => run_observer(&a),
        Cmd::Hog { cpu } => {
            mfnav_plumbing::pin_to(cpu)?;
            println!("ready");
            loop {
                std::hint::spin_loop();
            }
        }
    }
}
