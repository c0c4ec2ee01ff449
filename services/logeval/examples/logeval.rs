//! The two commands without the `mfnav` client:
//! `cargo run --release -p mfnav-logeval --example logeval -- map-build --log L --out M.yaml`
//! and `... -- eval-log --log L --map M.yaml --relations R --corrected C`.

use clap::{Parser, Subcommand};

#[derive(Parser)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// `mfnav map build`.
    MapBuild(mfnav_logeval::MapBuildArgs),
    /// `mfnav eval-log`.
    EvalLog(Box<mfnav_logeval::EvalLogArgs>),
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::MapBuild(a) => mfnav_logeval::map_build(a),
        Command::EvalLog(a) => mfnav_logeval::eval_log(*a),
    }
}
