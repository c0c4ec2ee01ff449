//! The whole stack as real processes over shared memory, started by
//! `mfnav up`, each test in a namespace of its own.
//!
//! The process binaries (`mfnav-estimator`, `mfnav-navigator`,
//! `mfnav-sim-driver`) are looked up next to the `mfnav` binary, where
//! `mfnav up` finds them; [`mfnav_testkit::workspace_binary`] builds them
//! there first, so this test runs alone as well as in a workspace run.

use mfnav_plumbing::list_services;
use mfnav_testkit::{Child, unique_namespace};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

const MFNAV: &str = env!("CARGO_BIN_EXE_mfnav");

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(unique_namespace(tag));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn require_stack_binaries() {
    let dir = Path::new(MFNAV).parent().unwrap();
    for b in ["mfnav-estimator", "mfnav-navigator", "mfnav-sim-driver"] {
        let built = mfnav_testkit::workspace_binary(b);
        assert_eq!(built.parent(), Some(dir), "{b} is not next to {MFNAV}");
    }
}

/// Runs `mfnav up` to completion and returns (exit code, report, stderr).
fn up(descriptor: &Path, ns: &str, extra: &[&str]) -> (i32, Value, String) {
    require_stack_binaries();
    let report = temp_dir("report").join("report.json");
    let out = Command::new(MFNAV)
        .arg("up")
        .arg(descriptor)
        .args(["--namespace", ns, "--quiet", "--json"])
        .arg(&report)
        .args(extra)
        .output()
        .expect("mfnav up runs");
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let text = std::fs::read_to_string(&report)
        .unwrap_or_else(|e| panic!("no report ({e}); stderr:\n{stderr}"));
    let json: Value = serde_json::from_str(&text).expect("the report is JSON");
    (out.status.code().unwrap_or(-1), json, stderr)
}

/// A descriptor for the small test loop in `mode`, with an estimator that
/// restarts on failure.
fn loop_descriptor(dir: &Path, mode: &str) -> PathBuf {
    let world = repo().join("deploy/worlds/test-loop");
    world_descriptor(
        dir,
        mode,
        &world.join("map.yaml"),
        &world.join("waypoints.yaml"),
        None,
    )
}

/// A descriptor for `map` and `waypoints` in `mode`; `config` (a stack
/// configuration) goes to the estimator and the navigator.
fn world_descriptor(
    dir: &Path,
    mode: &str,
    map: &Path,
    waypoints: &Path,
    config: Option<&Path>,
) -> PathBuf {
    let config = config.map_or(String::new(), |c| format!("config = \"{}\"", c.display()));
    let text = format!(
        r#"
clock = "{mode}"
[world]
map = "{map}"
waypoints = "{wps}"
start = [0.0, 0.0, 1.5707963267948966]
[[process]]
name = "estimator"
binary = "mfnav-estimator"
{config}
args = ["--map", "{{map}}", "--waypoints", "{{waypoints}}", "--start", "{{start}}", "--seed", "{{seed}}", "--feedback", "{{feedback}}"]
restart = {{ policy = "on-failure", max_restarts = 3, backoff_ms = 100 }}
publishes = ["pose", "waypoints", "particles"]
subscribes = ["scan", "odom"]
[[process]]
name = "navigator"
binary = "mfnav-navigator"
{config}
args = ["--deadline-ms", "{deadline}"]
publishes = ["cmd_vel", "nav_status"]
subscribes = ["pose", "waypoints", "scan"]
[[process]]
name = "simulator"
binary = "mfnav-sim-driver"
args = ["--map", "{{map}}", "--start", "{{start}}", "--seed", "{{seed}}", "--mode", "{{mode}}", "--time-limit-s", "600"]
ends_run = true
publishes = ["scan", "odom", "ground_truth"]
subscribes = ["cmd_vel", "pose", "nav_status"]
"#,
        map = map.display(),
        wps = waypoints.display(),
        deadline = if mode == "lockstep" { 10_000 } else { 300 },
    );
    let path = dir.join(format!("loop-{mode}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn assert_well_formed(report: &Value) {
    for key in [
        "finished",
        "reason",
        "waypoints_reached",
        "waypoint_count",
        "sim_time_s",
        "wall_time_s",
        "waypoints",
        "loc_error_mean_m",
        "wp_error_mean_m",
    ] {
        assert!(report.get(key).is_some(), "report lacks {key}: {report}");
    }
    let wps = report["waypoints"].as_array().unwrap();
    assert_eq!(
        wps.len() as u64,
        report["waypoints_reached"].as_u64().unwrap()
    );
    for (i, w) in wps.iter().enumerate() {
        assert_eq!(w["index"].as_u64().unwrap(), i as u64 + 1);
        assert!(w["loc_error_m"].as_f64().unwrap().is_finite());
        assert!(w["wp_error_m"].as_f64().unwrap().is_finite());
    }
}

#[test]
fn the_paper_course_runs_to_the_end_as_processes_and_leaves_nothing_behind() {
    let ns = unique_namespace("fmt");
    // With the live view (any free port) beside it: it must neither slow
    // the lockstep run nor outlive it.
    let (code, report, stderr) = up(
        &repo().join("deploy/fmt-course.toml"),
        &ns,
        &["--view", "0"],
    );
    assert_eq!(code, 0, "mfnav up failed: {report}\n{stderr}");
    assert_eq!(report["finished"], true, "{report}");
    assert_eq!(report["reason"], "finished");
    assert_eq!(report["waypoints_reached"], 10);
    assert_eq!(report["waypoint_count"], 10);
    assert_well_formed(&report);
    let left = list_services(&ns).unwrap();
    assert!(left.is_empty(), "services left behind: {left:?}");
}

#[test]
fn a_run_recorded_by_mfnav_up_holds_every_scan_from_the_first_and_its_settings() {
    let ns = unique_namespace("uprec");
    let dir = temp_dir("uprec");
    let descriptor = loop_descriptor(&dir, "lockstep");
    let file = dir.join("run.mcap");
    let file_arg = file.display().to_string();
    let (code, report, stderr) = up(&descriptor, &ns, &["--seed", "3", "--record", &file_arg]);
    assert_eq!(code, 0, "{report}\n{stderr}");
    let bytes = std::fs::read(&file).expect("the recording was written");
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    // The recorder subscribed before the simulator started: the first scan
    // (sequence 0) and every one after it are there.
    let mut seqs: Vec<u32> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/raw/scan")
        .map(|m| m.sequence)
        .collect();
    seqs.sort_unstable();
    assert!(seqs.len() > 100, "{} scans", seqs.len());
    assert_eq!(seqs, (0..seqs.len() as u32).collect::<Vec<_>>());
    assert!(summary.channels.values().any(|c| c.topic == "/map"));
    // The run's settings are in the file's metadata.
    let index = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "mfnav")
        .expect("an mfnav metadata record");
    let meta = mcap::read::metadata(&bytes, index).unwrap();
    assert_eq!(meta.metadata["seed"], "3");
    assert_eq!(meta.metadata["mode"], "lockstep");
    assert_eq!(
        meta.metadata["descriptor"],
        descriptor.display().to_string()
    );
    let left = list_services(&ns).unwrap();
    assert!(left.is_empty(), "services left behind: {left:?}");
}

/// A corridor from the origin north, and a closed room east of it: a
/// waypoint in the room is free space the robot can never reach.
fn corridor_with_a_closed_room(dir: &Path) -> (PathBuf, PathBuf) {
    use mfnav_world::{Cell, OccupancyGrid};
    let res = 0.05;
    let mut g = OccupancyGrid::new(
        200,
        180,
        res,
        mfnav_geom::Pose2::new(-2.0, -1.5, 0.0),
        Cell::Occupied,
    );
    let mut free = |x0: f64, y0: f64, x1: f64, y1: f64| {
        for col in 0..g.width {
            for row in 0..g.height {
                let x = -2.0 + (col as f64 + 0.5) * res;
                let y = -1.5 + (row as f64 + 0.5) * res;
                if x > x0 && x < x1 && y > y0 && y < y1 {
                    g.set(col, row, Cell::Free);
                }
            }
        }
    };
    free(-1.0, -1.0, 1.0, 7.0);
    free(3.0, 2.0, 5.0, 4.0);
    let map = dir.join("room.yaml");
    mfnav_world::save_map(&g, &map).unwrap();
    let waypoints = dir.join("room-waypoints.yaml");
    std::fs::write(
        &waypoints,
        "frame: map\nswitch_radius: 0.25\nwaypoints:\n  - {x: 0.0, y: 2.5}\n  - {x: 4.0, y: 3.0}\n  - {x: 0.0, y: 5.5}\n",
    )
    .unwrap();
    (map, waypoints)
}

/// A waypoint the planner gives up on, with `skip_unreachable`: the
/// navigator process asks the estimator process to skip it (over the wire,
/// in `NavStatus`), and the run goes on exactly as the in-process trial.
#[test]
fn lockstep_processes_skip_an_unreachable_waypoint_as_the_trial_does() {
    let ns = unique_namespace("skip");
    let dir = temp_dir("skip");
    let (map_path, wps_path) = corridor_with_a_closed_room(&dir);
    let config_path = dir.join("stack.toml");
    std::fs::write(&config_path, "[planner]\nskip_unreachable = true\n").unwrap();
    let descriptor = world_descriptor(&dir, "lockstep", &map_path, &wps_path, Some(&config_path));
    let (code, report, stderr) = up(&descriptor, &ns, &["--seed", "3"]);

    let map = mfnav_world::load_map(&map_path).unwrap();
    let wps = mfnav_world::load_waypoints(&wps_path, Some(&map)).unwrap();
    let start = mfnav_geom::Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
    let mut config = mfnav_trial::StackConfig::default();
    config.planner.skip_unreachable = true;
    let trial = mfnav_trial::Trial::new(&config, map, wps, start, 3)
        .unwrap()
        .run();
    assert_eq!(trial.outcome, mfnav_trial::Outcome::Finished, "the trial");
    assert_eq!(code, 0, "{report}\n{stderr}");
    assert_eq!(report["finished"], true, "{report}");
    // The second waypoint was given up on: the robot never came near it.
    let processes = report["waypoints"].as_array().unwrap();
    assert_eq!(processes.len(), 3, "{report}");
    let truth = &processes[1]["truth"];
    let (tx, ty) = (truth[0].as_f64().unwrap(), truth[1].as_f64().unwrap());
    assert!((tx - 4.0).hypot(ty - 3.0) > 2.0, "{report}");
    assert_eq!(processes.len(), trial.waypoints.len());
    for (p, t) in processes.iter().zip(&trial.waypoints) {
        assert_eq!(
            p["sim_time_s"].as_f64().unwrap(),
            t.time_s,
            "waypoint {}",
            t.index
        );
        assert_eq!(
            p["loc_error_m"].as_f64().unwrap(),
            t.loc_error_m,
            "waypoint {}",
            t.index
        );
        assert_eq!(
            p["wp_error_m"].as_f64().unwrap(),
            t.wp_error_m,
            "waypoint {}",
            t.index
        );
    }
}

/// The same seed in-process (`mfnav_trial::Trial`) and as processes in
/// lockstep: the same numbers, to the bit.
#[test]
fn a_lockstep_run_of_the_processes_equals_the_in_process_run() {
    let ns = unique_namespace("determinism");
    let dir = temp_dir("determinism");
    let descriptor = loop_descriptor(&dir, "lockstep");
    let (code, report, stderr) = up(&descriptor, &ns, &["--seed", "7"]);
    assert_eq!(code, 0, "{report}\n{stderr}");

    let world = repo().join("deploy/worlds/test-loop");
    let map = mfnav_world::load_map(world.join("map.yaml")).unwrap();
    let wps = mfnav_world::load_waypoints(world.join("waypoints.yaml"), Some(&map)).unwrap();
    let start = mfnav_geom::Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
    let trial = mfnav_trial::Trial::new(&mfnav_trial::StackConfig::default(), map, wps, start, 7)
        .unwrap()
        .run();
    assert_eq!(trial.outcome, mfnav_trial::Outcome::Finished);
    let processes = report["waypoints"].as_array().unwrap();
    assert_eq!(processes.len(), trial.waypoints.len());
    for (p, t) in processes.iter().zip(&trial.waypoints) {
        assert_eq!(
            p["loc_error_m"].as_f64().unwrap(),
            t.loc_error_m,
            "waypoint {}",
            t.index
        );
        assert_eq!(
            p["wp_error_m"].as_f64().unwrap(),
            t.wp_error_m,
            "waypoint {}",
            t.index
        );
        assert_eq!(
            p["sim_time_s"].as_f64().unwrap(),
            t.time_s,
            "waypoint {}",
            t.index
        );
        let pose = |v: &Value| -> Vec<f64> {
            v.as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_f64().unwrap())
                .collect()
        };
        assert_eq!(
            pose(&p["truth"]),
            [t.truth.x, t.truth.y, t.truth.yaw],
            "waypoint {}",
            t.index
        );
        assert_eq!(
            pose(&p["believed"]),
            [t.believed.x, t.believed.y, t.believed.yaw],
            "waypoint {}",
            t.index
        );
    }
}

#[test]
fn two_stacks_in_different_namespaces_do_not_interfere() {
    let dir = temp_dir("twostacks");
    let descriptor = loop_descriptor(&dir, "lockstep");
    let run = |seed: &'static str| {
        let descriptor = descriptor.clone();
        std::thread::spawn(move || {
            let ns = unique_namespace("twin");
            let r = up(&descriptor, &ns, &["--seed", seed]);
            (ns, r)
        })
    };
    let a = run("3");
    let b = run("4");
    let (ns_a, (code_a, ra, ea)) = a.join().unwrap();
    let (ns_b, (code_b, rb, eb)) = b.join().unwrap();
    assert_eq!(code_a, 0, "{ra}\n{ea}");
    assert_eq!(code_b, 0, "{rb}\n{eb}");
    // Each equals a run of its own seed alone.
    let (_, alone, _) = up(&descriptor, &unique_namespace("alone"), &["--seed", "3"]);
    assert_eq!(ra["waypoints"], alone["waypoints"]);
    assert_ne!(
        ra["waypoints"], rb["waypoints"],
        "different seeds gave the same run"
    );
    assert!(list_services(&ns_a).unwrap().is_empty());
    assert!(list_services(&ns_b).unwrap().is_empty());
}

#[test]
fn a_killed_estimator_is_restarted_and_the_realtime_run_still_finishes() {
    require_stack_binaries();
    let ns = unique_namespace("kill");
    let dir = temp_dir("kill");
    let descriptor = loop_descriptor(&dir, "realtime");
    let report_path = dir.join("report.json");
    let mut cmd = Command::new(MFNAV);
    cmd.arg("up")
        .arg(&descriptor)
        .args(["--namespace", &ns, "--json"])
        .arg(&report_path);
    let mut launcher = Child::spawn("launcher", cmd).unwrap();
    // Let the robot get going (the first waypoint is 6 m away), then kill the estimator.
    std::thread::sleep(Duration::from_secs(8));
    let pgrep = Command::new("pgrep")
        .args(["-f", &format!("mfnav-estimator --namespace {ns} ")])
        .output()
        .unwrap();
    let pid: i32 = String::from_utf8_lossy(&pgrep.stdout)
        .split_whitespace()
        .next()
        .expect("the estimator runs")
        .parse()
        .unwrap();
    // SAFETY: kill(2) on the estimator started by this test's launcher.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let status = launcher
        .wait_timeout(Duration::from_secs(120))
        .expect("the run ends");
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(&report_path).unwrap()).unwrap();
    assert!(status.success(), "{report}");
    assert_eq!(report["finished"], true, "{report}");
    assert_eq!(report["restarts"]["estimator"], 1, "{report}");
    assert_eq!(report["waypoints_reached"], 4);
    // Resumed, not restarted from scratch: still well localised.
    assert!(
        report["loc_error_mean_m"].as_f64().unwrap() < 0.5,
        "{report}"
    );
    assert!(list_services(&ns).unwrap().is_empty());
}

#[test]
fn a_process_that_keeps_crashing_is_given_up_on_with_a_clear_message() {
    let dir = temp_dir("crashloop");
    let descriptor = dir.join("crash.toml");
    std::fs::write(
        &descriptor,
        r#"
clock = "realtime"
[[process]]
name = "crasher"
binary = "false"
restart = { policy = "on-failure", max_restarts = 2, backoff_ms = 10 }
"#,
    )
    .unwrap();
    let (code, report, stderr) = up(&descriptor, &unique_namespace("crash"), &[]);
    assert_ne!(code, 0);
    assert_eq!(report["finished"], false);
    let reason = report["reason"].as_str().unwrap();
    assert!(
        reason.contains("crasher")
            && reason.contains("exited with code 1")
            && reason.contains("gave up after 2 restarts"),
        "{reason}"
    );
    assert_eq!(report["restarts"]["crasher"], 2);
    assert!(stderr.contains("gave up after 2 restarts"), "{stderr}");
}

#[test]
fn every_shipped_descriptor_is_valid() {
    require_stack_binaries();
    let mut checked = 0;
    for entry in std::fs::read_dir(repo().join("deploy")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml")
            && path.file_name().unwrap() != "noise-profiles.toml"
        {
            let out = Command::new(MFNAV)
                .arg("up")
                .arg(&path)
                .arg("--check")
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}: {}",
                path.display(),
                String::from_utf8_lossy(&out.stderr)
            );
            checked += 1;
        }
    }
    assert!(
        checked >= 3,
        "expected at least three descriptors, checked {checked}"
    );
}
