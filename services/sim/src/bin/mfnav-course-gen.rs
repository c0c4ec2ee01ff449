//! Writes a generated corridor world (map.yaml + map.pgm + waypoints.yaml).
//!
//! ```text
//! mfnav-course-gen [--course fmt-course|test-loop] <out-dir> [resolution] [corridor-width]
//! ```
//! Defaults: the paper's course (`fmt-course`), 0.05 m cells, 2.5 m
//! corridors. The shipped worlds are rebuilt with
//! `cargo run -p mfnav-sim --bin mfnav-course-gen -- deploy/worlds/fmt-course`
//! and `... -- --course test-loop deploy/worlds/test-loop`.

use mfnav_sim::course::{CourseParams, paper_course_with, test_loop_course};
use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage: mfnav-course-gen [--course fmt-course|test-loop] <out-dir> [resolution] [corridor-width]";

fn run() -> Result<(), String> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "-h" || a == "--help") {
        println!("{USAGE}");
        return Ok(());
    }
    let mut course = "fmt-course".to_owned();
    if let Some(i) = args.iter().position(|a| a == "--course") {
        if i + 1 >= args.len() {
            return Err(format!("--course needs a value\n{USAGE}"));
        }
        course = args.remove(i + 1);
        args.remove(i);
    }
    let out = PathBuf::from(args.first().ok_or(USAGE)?);
    let mut params = CourseParams::default();
    if let Some(r) = args.get(1) {
        params.resolution = r
            .parse()
            .map_err(|_| format!("resolution `{r}` is not a number\n{USAGE}"))?;
    }
    if let Some(w) = args.get(2) {
        params.corridor_width = w
            .parse()
            .map_err(|_| format!("corridor width `{w}` is not a number\n{USAGE}"))?;
    }
    if args.len() > 3 {
        return Err(format!("too many arguments\n{USAGE}"));
    }
    let c = match course.as_str() {
        "fmt-course" => paper_course_with(params),
        "test-loop" => test_loop_course(params),
        other => return Err(format!("unknown course `{other}`\n{USAGE}")),
    }
    .map_err(|e| e.to_string())?;
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    mfnav_world::save_map(&c.grid, out.join("map.yaml")).map_err(|e| e.to_string())?;
    mfnav_world::save_waypoints_yaml(&c.waypoints, out.join("waypoints.yaml"))
        .map_err(|e| e.to_string())?;
    println!(
        "{}: {} x {} cells at {} m, {} waypoints, start ({}, {}, yaw {:.4})",
        out.display(),
        c.grid.width,
        c.grid.height,
        c.grid.resolution,
        c.waypoints.waypoints.len(),
        c.start.x,
        c.start.y,
        c.start.yaw
    );
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mfnav-course-gen: {e}");
            ExitCode::FAILURE
        }
    }
}
