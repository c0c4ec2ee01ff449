//! `cargo run -p mfnav-recorder --example record -- --output FILE --namespace NS ...`:
//! the recorder as a process (the `mfnav record` command does the same).
use clap::Parser;

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: mfnav_recorder::RecordArgs,
}

fn main() -> anyhow::Result<()> {
    mfnav_plumbing::init_logging();
    mfnav_recorder::record(Cli::parse().args)
}
