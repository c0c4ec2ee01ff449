//! `mfnav experiment` as an example binary: runs the experiment, prints the
//! tables and writes the JSON, Markdown and SVG files asked for.
//!
//! ```text
//! cargo run --release -p mfnav-experiment --example experiment -- \
//!     [--trials N] [--feedback on|off|both] [--seed S] [--threads T]
//!     [--map MAP.yaml --waypoints WP.yaml --start X,Y,YAW]
//!     [--config STACK.toml] [--noise PROFILE] [--noise-profiles FILE]
//!     [--localization dead-reckoning|lidar-map] [--time-limit-s S]
//!     [--json PATH] [--plot PATH.svg] [--markdown PATH] [--quiet]
//! ```
use clap::Parser;
use mfnav_experiment::{ExperimentArgs, run_cli};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "experiment",
    about = "The paper's experiment: Tables 3 and 4, Figure 8"
)]
struct Cmd {
    #[command(flatten)]
    args: ExperimentArgs,
}

fn main() -> ExitCode {
    let cmd = Cmd::parse();
    let started = std::time::Instant::now();
    match run_cli(&cmd.args, &mut std::io::stdout()) {
        Ok(_) => {
            eprintln!("total wall time {:.1} s", started.elapsed().as_secs_f64());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("experiment: {e}");
            ExitCode::FAILURE
        }
    }
}
