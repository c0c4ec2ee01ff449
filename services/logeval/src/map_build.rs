//! `mfnav map build`: an occupancy grid from a log with known (corrected) poses.

use std::path::PathBuf;

use anyhow::{Context, bail};
use mfnav_logs::mapping::MapParams;

use crate::truth::load_corrected_with;

/// Arguments of `mfnav map build`.
#[derive(Debug, Clone, clap::Args)]
pub struct MapBuildArgs {
    /// Log with corrected poses (a CARMEN log: `FLASER`/`ROBOTLASER1` lines
    /// whose pose fields hold the SLAM-corrected pose; plain or gzip).
    #[arg(long)]
    pub log: PathBuf,
    /// Map to write (map_server YAML; the PGM image is written beside it).
    #[arg(short = 'o', long = "output", alias = "out")]
    pub out: PathBuf,
    /// Cell size, metres.
    #[arg(long, default_value_t = 0.05)]
    pub resolution: f64,
    /// Beams longer than this are shortened and mark no obstacle, metres (0: no limit).
    #[arg(long, default_value_t = 0.0)]
    pub max_range: f64,
    /// A malformed log line is an error (by default it is skipped, counted
    /// and reported with its line and field).
    #[arg(long)]
    pub strict: bool,
}

/// Builds a map_server map from a log of scans with corrected poses.
pub fn map_build(args: MapBuildArgs) -> anyhow::Result<()> {
    let log = load_corrected_with(&args.log, args.strict)?;
    for line in log.malformed.describe(&args.log) {
        eprintln!("warning: {line}");
    }
    if log.lasers.is_empty() {
        bail!("{}: no laser scans to map", args.log.display());
    }
    let params = MapParams {
        max_range: (args.max_range > 0.0).then_some(args.max_range),
        ..MapParams::default()
    };
    let t = std::time::Instant::now();
    let grid = mfnav_logs::mapping::build_and_save_map(
        log.lasers.iter().map(|l| (l.robot_pose(), &l.scan)),
        args.resolution,
        &params,
        &args.out,
    )
    .with_context(|| format!("building the map {}", args.out.display()))?;
    let count = |c: mfnav_world::Cell| grid.cells.iter().filter(|&&x| x == c).count();
    println!(
        "map {}: {} x {} cells at {} m from {} scans ({} free, {} occupied) in {:.2} s",
        args.out.display(),
        grid.width,
        grid.height,
        grid.resolution,
        log.lasers.len(),
        count(mfnav_world::Cell::Free),
        count(mfnav_world::Cell::Occupied),
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
