//! Runs the benchmark without the `mfnav` command line:
//! `cargo run -p mfnav-bench --example bench -- --quick`.
//! (The endpoint binary must be built: `cargo build -p mfnav-bench`.)

use clap::Parser;

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    bench: mfnav_bench::BenchArgs,
}

fn main() -> anyhow::Result<()> {
    mfnav_plumbing::init_logging();
    let cli = Cli::parse();
    let mut args = cli.bench;
    if args.bin_dir.is_none() {
        // Examples live in target/<profile>/examples; the binaries one level up.
        let exe = std::env::current_exe()?;
        if let Some(dir) = exe.parent().and_then(|d| d.parent()) {
            args.bin_dir = Some(dir.to_path_buf());
        }
    }
    mfnav_bench::run(args)
}
