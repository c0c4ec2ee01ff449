//! `cargo run -p mfnav-recorder --example replay -- FILE --namespace NS ...`:
//! the replayer as a process (the `mfnav replay` command does the same).
use clap::Parser;

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: mfnav_recorder::ReplayArgs,
}

fn main() -> anyhow::Result<()> {
    mfnav_plumbing::init_logging();
    mfnav_recorder::replay(Cli::parse().args)
}
