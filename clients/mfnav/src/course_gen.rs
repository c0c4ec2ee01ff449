//! `mfnav course-gen`: writes a generated corridor world (map.yaml, map.pgm,
//! waypoints.yaml) from `mfnav_sim::course`.
//!
//! Defaults: the paper's course (`fmt-course`), 0.05 m cells, 2.5 m
//! corridors. Door recesses (`CorridorFeatures`) are on for `fmt-course`
//! (`CourseParams::paper`) and off for `test-loop` (`CourseParams::default`);
//! `--features` overrides that, `--seed` picks another placement. The
//! shipped worlds are rebuilt with `mfnav course-gen deploy/worlds/fmt-course`
//! and `mfnav course-gen --course test-loop deploy/worlds/test-loop`.

use anyhow::{Context, bail};
use mfnav_sim::course::{
    CorridorFeatures, Course, CourseParams, paper_course_with, test_loop_course,
};
use mfnav_sim::oblique::{ObliqueParams, oblique_loop_course};
use std::path::{Path, PathBuf};

/// The generated courses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum CourseKind {
    /// The paper's course (Tsukuba Challenge 2010, ten waypoints).
    FmtCourse,
    /// A small rectangular loop of corridors (the tests' world).
    TestLoop,
    /// A loop of corridors meeting at oblique corners (40-75 degree turns,
    /// walls in every direction, single-wall waypoints 0.9-1.3 m from a
    /// wall); `--seed` draws the world.
    ObliqueLoop,
}

/// Arguments of `mfnav course-gen`.
#[derive(clap::Args)]
pub struct CourseGenArgs {
    /// Folder to write map.yaml, map.pgm and waypoints.yaml into (created).
    out_dir: PathBuf,
    /// Which course.
    #[arg(long, value_enum, default_value_t = CourseKind::FmtCourse)]
    course: CourseKind,
    /// Door recesses along the corridors [default: on for fmt-course, off
    /// for test-loop].
    #[arg(long, value_parser = ["on", "off"])]
    features: Option<String>,
    /// Seed of the recesses' placement (needs the features on); for
    /// `oblique-loop`, of the whole world [default: 1].
    #[arg(long)]
    seed: Option<u64>,
    /// Cell size, m [default: 0.05].
    #[arg(long)]
    resolution: Option<f64>,
    /// Corridor width, m [default: 2.5].
    #[arg(long)]
    corridor_width: Option<f64>,
}

/// Runs `mfnav course-gen`.
pub fn run(args: CourseGenArgs) -> anyhow::Result<()> {
    if args.course == CourseKind::ObliqueLoop {
        return run_oblique(&args);
    }
    let mut params = match args.course {
        CourseKind::TestLoop => CourseParams::default(),
        _ => CourseParams::paper(),
    };
    match args.features.as_deref() {
        Some("on") => params.features = params.features.or(Some(CorridorFeatures::default())),
        Some(_) => params.features = None,
        None => {}
    }
    if let Some(seed) = args.seed {
        match params.features.as_mut() {
            Some(f) => f.seed = seed,
            None => bail!("--seed places the door recesses: it needs --features on"),
        }
    }
    if let Some(r) = args.resolution {
        params.resolution = r;
    }
    if let Some(w) = args.corridor_width {
        params.corridor_width = w;
    }
    let c = match args.course {
        CourseKind::TestLoop => test_loop_course(params),
        _ => paper_course_with(params),
    }
    .context("building the course")?;
    let features = params
        .features
        .map_or("off".to_owned(), |f| format!("on (seed {})", f.seed));
    write_course(&args.out_dir, &c, &format!("features {features}"))
}

/// `--course oblique-loop`: the door-recess options do not apply.
fn run_oblique(args: &CourseGenArgs) -> anyhow::Result<()> {
    if args.features.as_deref() == Some("on") {
        bail!("--features: the oblique loop has no door recesses");
    }
    let mut p = ObliqueParams::default();
    p.seed = args.seed.unwrap_or(p.seed);
    p.resolution = args.resolution.unwrap_or(p.resolution);
    p.corridor_width = args.corridor_width.unwrap_or(p.corridor_width);
    let c = oblique_loop_course(p).context("building the oblique loop")?;
    write_course(&args.out_dir, &c, &format!("seed {}", p.seed))
}

/// Writes map.yaml, map.pgm and waypoints.yaml and prints a summary with the
/// start pose (`--start` of `mfnav experiment`).
fn write_course(out: &Path, c: &Course, what: &str) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    mfnav_world::save_map(&c.grid, out.join("map.yaml"))?;
    mfnav_world::save_waypoints_yaml(&c.waypoints, out.join("waypoints.yaml"))?;
    println!(
        "{}: {} x {} cells at {} m, {} waypoints, start ({}, {}, yaw {:.4}), {what}",
        out.display(),
        c.grid.width,
        c.grid.height,
        c.grid.resolution,
        c.waypoints.waypoints.len(),
        c.start.x,
        c.start.y,
        c.start.yaw,
    );
    Ok(())
}
