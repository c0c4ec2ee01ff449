//! Whole experiments on small courses: determinism, pairing, failures, the
//! command on a second shipped map.

use mfnav_experiment::{
    ExperimentArgs, ExperimentSpec, FeedbackArg, render_markdown, render_table, run_cli,
    run_experiment, to_json, trial_seed,
};
use mfnav_sim::course::{CourseParams, build_course, test_loop_course};
use mfnav_trial::StackConfig;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

fn loop_spec(trials: usize, seed: u64, threads: usize) -> ExperimentSpec {
    let c = test_loop_course(CourseParams::default()).expect("the test loop builds");
    ExperimentSpec {
        trials,
        modes: vec![false, true],
        seed,
        config: StackConfig::default(),
        map: c.grid,
        waypoints: c.waypoints,
        start: c.start,
        threads,
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mfnav-experiment-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn trial_seeds_differ_between_trials_and_experiments() {
    let a: Vec<u64> = (0..100).map(|i| trial_seed(1, i)).collect();
    let mut sorted = a.clone();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), 100);
    assert_ne!(trial_seed(1, 0), trial_seed(2, 0));
    assert_eq!(trial_seed(7, 3), trial_seed(7, 3));
}

#[test]
fn same_seed_gives_identical_json_whatever_the_thread_count() {
    let calls = AtomicUsize::new(0);
    let last = AtomicUsize::new(0);
    let one = run_experiment(&loop_spec(2, 42, 1), |done, total| {
        calls.fetch_add(1, Ordering::SeqCst);
        last.fetch_max(done, Ordering::SeqCst);
        assert_eq!(total, 4);
    })
    .unwrap();
    assert_eq!(
        calls.load(Ordering::SeqCst),
        4,
        "one progress call per trial"
    );
    assert_eq!(last.load(Ordering::SeqCst), 4);
    let again = run_experiment(&loop_spec(2, 42, 1), |_, _| {}).unwrap();
    let two = run_experiment(&loop_spec(2, 42, 2), |_, _| {}).unwrap();
    let j1 = to_json(&one, false);
    assert_eq!(j1, to_json(&again, false), "same seed, same JSON");
    assert_eq!(
        j1,
        to_json(&two, false),
        "1 thread and 2 threads, same JSON"
    );
    assert!(!j1.contains("wall_time_s"));
    assert!(to_json(&one, true).contains("wall_time_s"));

    // Paired: trial i has the same seed in both modes, different seeds across trials.
    let on = one.runs.on.as_ref().unwrap();
    let off = one.runs.off.as_ref().unwrap();
    let seeds =
        |r: &mfnav_experiment::ModeReport| r.results.iter().map(|t| t.seed).collect::<Vec<_>>();
    assert_eq!(seeds(on), seeds(off));
    assert_eq!(seeds(on), [trial_seed(42, 0), trial_seed(42, 1)]);
    // Only the first trial of each mode keeps its trajectory.
    assert!(!on.results[0].trajectory.is_empty());
    assert!(on.results[1].trajectory.is_empty());

    // The JSON shape.
    let v: serde_json::Value = serde_json::from_str(&to_json(&one, true)).unwrap();
    assert_eq!(v["seed"], 42);
    assert_eq!(v["trials"], 2);
    for mode in ["on", "off"] {
        let m = &v["runs"][mode];
        for key in [
            "trials",
            "finished",
            "failures",
            "loc_error_mean_m",
            "loc_error_std_m",
            "wp_error_mean_m",
            "wp_error_std_m",
            "per_waypoint",
            "wall_time_s",
        ] {
            assert!(m.get(key).is_some(), "runs.{mode}.{key} missing");
        }
        assert_eq!(m["trials"], 2);
        let wps = m["per_waypoint"].as_array().unwrap();
        assert_eq!(wps.len(), 4);
        for (i, w) in wps.iter().enumerate() {
            assert_eq!(w["index"], i + 1);
            for key in [
                "loc_mean_m",
                "loc_std_m",
                "wp_mean_m",
                "wp_std_m",
                "samples",
            ] {
                assert!(w.get(key).is_some(), "per_waypoint.{key} missing");
            }
        }
        assert!(
            m.get("results").is_none(),
            "trajectories are not serialised"
        );
    }
    assert_eq!(v["paper"]["off"]["finished"], 7);
    assert_eq!(v["paper"]["on"]["loc_error_mean_m"], 1.2);

    // A different seed gives different trials.
    let other = run_experiment(&loop_spec(2, 43, 2), |_, _| {}).unwrap();
    assert_ne!(j1, to_json(&other, false));

    // Four waypoints: no paper column.
    let table = render_table(&one);
    assert!(table.contains("Table 3"), "{table}");
    assert!(!table.contains("paper"), "{table}");
}

#[test]
fn only_the_modes_run_are_reported() {
    let mut spec = loop_spec(1, 5, 1);
    spec.modes = vec![true];
    let r = run_experiment(&spec, |_, _| {}).unwrap();
    let v: serde_json::Value = serde_json::from_str(&to_json(&r, true)).unwrap();
    assert!(v["runs"].get("on").is_some());
    assert!(v["runs"].get("off").is_none());
    assert!(!render_table(&r).contains("Feedback OFF"));
}

/// The second small world shipped for tests: an open S course with a
/// straight (wall) waypoint, a left and a right turn.
fn s_course() -> mfnav_sim::course::Course {
    use mfnav_geom::Point2;
    build_course(
        Point2::new(0.0, 0.0),
        &[
            Point2::new(0.0, 4.0),
            Point2::new(0.0, 8.0),
            Point2::new(-6.0, 8.0),
            Point2::new(-6.0, 12.0),
        ],
        false,
        CourseParams::default(),
    )
    .expect("the S course builds")
}

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/s-course")
}

/// Rewrites the shipped S course: `cargo test -p mfnav-experiment --test
/// experiment -- --ignored regenerate`.
#[test]
#[ignore]
fn regenerate_the_shipped_s_course() {
    let c = s_course();
    let dir = data_dir();
    std::fs::create_dir_all(&dir).unwrap();
    mfnav_world::save_map(&c.grid, dir.join("map.yaml")).unwrap();
    mfnav_world::save_waypoints_yaml(&c.waypoints, dir.join("waypoints.yaml")).unwrap();
    println!("start {:?}", c.start);
}

#[test]
fn the_command_works_on_a_second_shipped_map() {
    let dir = data_dir();
    let out = temp_dir("s-course");
    let args = ExperimentArgs {
        trials: 2,
        feedback: FeedbackArg::Both,
        seed: 3,
        threads: 2,
        map: Some(dir.join("map.yaml")),
        waypoints: Some(dir.join("waypoints.yaml")),
        start: Some("0,0,1.5707963267948966".to_owned()),
        json: Some(out.join("report.json")),
        plot: Some(out.join("fig8.svg")),
        markdown: Some(out.join("tables.md")),
        quiet: true,
        ..ExperimentArgs::default()
    };
    let mut text = Vec::new();
    let report = run_cli(&args, &mut text).unwrap();
    let text = String::from_utf8(text).unwrap();
    assert_eq!(report.waypoint_count, 4);
    assert!(text.contains("Table 4"), "{text}");
    for r in report.runs.iter() {
        assert_eq!(r.trials, 2);
        assert_eq!(
            r.finished + r.failures.values().sum::<usize>(),
            2,
            "every trial finished or failed with a reason"
        );
        assert_eq!(r.per_waypoint.len(), 4);
        assert!(
            r.per_waypoint[0].samples > 0,
            "the first waypoint is reached"
        );
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(
        json["runs"]["on"]["per_waypoint"].as_array().unwrap().len(),
        4
    );
    let md = std::fs::read_to_string(out.join("tables.md")).unwrap();
    assert_eq!(md, render_markdown(&report));
    assert!(md.contains("| Waypoint No. |"), "{md}");
    for svg in ["fig8.svg", "fig8-map.svg"] {
        let s = std::fs::read_to_string(out.join(svg)).unwrap();
        assert!(
            s.starts_with("<svg") && s.trim_end().ends_with("</svg>"),
            "{svg}"
        );
        assert!(s.len() > 2000, "{svg} has content");
    }
    // The same course built in memory gives the same report as from the files.
    let c = s_course();
    let spec = ExperimentSpec {
        trials: 2,
        modes: vec![false, true],
        seed: 3,
        config: StackConfig::default(),
        map: mfnav_world::load_map(dir.join("map.yaml")).unwrap(),
        waypoints: c.waypoints.clone(),
        start: c.start,
        threads: 1,
    };
    assert_eq!(c.grid.width, spec.map.width);
    let r = run_experiment(&spec, |_, _| {}).unwrap();
    assert_eq!(
        r.runs.on.as_ref().unwrap().finished,
        report.runs.on.as_ref().unwrap().finished
    );
}

#[test]
fn an_unreachable_waypoint_is_a_failure_with_its_reason() {
    // The test loop with its second waypoint moved into the wall beyond the
    // first corridor's end (the wall at y = 7 .. 7.3).
    let c = test_loop_course(CourseParams::default()).unwrap();
    let dir = temp_dir("unreachable");
    mfnav_world::save_map(&c.grid, dir.join("map.yaml")).unwrap();
    std::fs::write(
        dir.join("waypoints.yaml"),
        "frame: map\nswitch_radius: 0.25\nwaypoints:\n  \
         - {x: 0.0, y: 3.0, d: 1.0}\n  - {x: 0.0, y: 7.15}\n  - {x: 8.0, y: 6.0, d: [1.0, 1.0]}\n",
    )
    .unwrap();
    let map = mfnav_world::load_map(dir.join("map.yaml")).unwrap();
    // Loaded against its map, such a file is refused, naming the waypoint.
    let e = mfnav_world::load_waypoints(dir.join("waypoints.yaml"), Some(&map)).unwrap_err();
    assert!(
        e.to_string().contains("waypoint 2") && e.to_string().contains("inside a wall"),
        "{e}"
    );
    // Without the map check (as a course built in code would be), the trials
    // fail with their reason.
    let wp = mfnav_world::load_waypoints(dir.join("waypoints.yaml"), None).unwrap();
    assert!(
        !map.is_free(wp.waypoints[1].position),
        "the waypoint is inside the wall"
    );
    let config = StackConfig {
        time_limit_s: 60.0,
        ..StackConfig::default()
    };
    let spec = ExperimentSpec {
        trials: 2,
        modes: vec![false, true],
        seed: 9,
        config,
        map,
        waypoints: wp,
        start: c.start,
        threads: 2,
    };
    let r = run_experiment(&spec, |_, _| {}).unwrap();
    for m in r.runs.iter() {
        assert_eq!(m.finished, 0, "{}: {:?}", m.label(), m.failures);
        assert_eq!(m.failures.values().sum::<usize>(), 2, "{:?}", m.failures);
        for reason in m.failures.keys() {
            assert!(
                ["collision", "stuck", "time_limit", "left_map"].contains(&reason.as_str()),
                "{reason}"
            );
        }
        assert_eq!(
            m.per_waypoint[0].samples, 2,
            "the first waypoint is reached"
        );
        assert_eq!(m.per_waypoint[1].samples, 0, "the one in the wall is not");
        assert_eq!(m.per_waypoint[2].samples, 0);
        println!("{}: {:?}", m.label(), m.failures);
    }
    let table = render_table(&r);
    assert!(
        table.contains("stuck") || table.contains("collision") || table.contains("time_limit"),
        "{table}"
    );
}

/// A map_server user's map is as often a PNG as a PGM: the shipped test
/// loop's image converted to PNG (by the `image` crate, as any tool would)
/// loads to the same grid and gives the same trials, bit for bit.
#[test]
fn a_png_map_gives_the_same_run_as_the_pgm() {
    let world = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/worlds/test-loop");
    let dir = temp_dir("png-map");
    image::open(world.join("map.pgm"))
        .expect("the shipped PGM decodes")
        .save(dir.join("map.png"))
        .unwrap();
    let yaml = std::fs::read_to_string(world.join("map.yaml")).unwrap();
    assert!(yaml.contains("map.pgm"), "{yaml}");
    std::fs::write(dir.join("map.yaml"), yaml.replace("map.pgm", "map.png")).unwrap();
    let pgm = mfnav_world::load_map(world.join("map.yaml")).unwrap();
    let png = mfnav_world::load_map(dir.join("map.yaml")).unwrap();
    assert_eq!(png, pgm, "the same grid");
    let waypoints = mfnav_world::load_waypoints(world.join("waypoints.yaml"), Some(&pgm)).unwrap();
    let start = test_loop_course(CourseParams::default()).unwrap().start;
    let run = |map| {
        let spec = ExperimentSpec {
            trials: 1,
            modes: vec![true],
            seed: 5,
            config: StackConfig::default(),
            map,
            waypoints: waypoints.clone(),
            start,
            threads: 1,
        };
        to_json(&run_experiment(&spec, |_, _| {}).unwrap(), false)
    };
    let (a, b) = (run(pgm), run(png));
    assert!(a.contains("\"finished\""), "{a}");
    assert_eq!(a, b);
}

/// Walls in every direction: a generated loop of corridors meeting at
/// 40-75 degree corners (`mfnav course-gen --course oblique-loop`), dead
/// reckoning with the paper's noise. The feedback must work there as on the
/// right-angled paper course: every trial finishes and ON beats OFF, at
/// most 0.5 m on average. (Before corners were measured at their own angle
/// and crossing walls gated out, ON was 0.46 m on this world with trials
/// stuck at the corners, OFF 0.57 m; now 0.19 m.)
#[test]
fn feedback_wins_on_a_loop_with_oblique_corners() {
    use mfnav_sim::oblique::{ObliqueParams, oblique_loop_course};
    let c = oblique_loop_course(ObliqueParams::default()).expect("the oblique loop builds");
    let spec = ExperimentSpec {
        trials: 4,
        modes: vec![false, true],
        seed: 1,
        config: StackConfig {
            estimator: mfnav_estimation::EstimatorParams::fog_wheelchair(),
            ..StackConfig::default()
        },
        map: c.grid,
        waypoints: c.waypoints,
        start: c.start,
        threads: 0,
    };
    let r = run_experiment(&spec, |_, _| {}).unwrap();
    let (off, on) = (r.runs.off.unwrap(), r.runs.on.unwrap());
    let (off_m, on_m) = (
        off.loc_error_mean_m.expect("OFF reached waypoints"),
        on.loc_error_mean_m.expect("ON reached waypoints"),
    );
    eprintln!(
        "oblique loop: OFF {off_m:.3} m ({} finished), ON {on_m:.3} m ({} finished)",
        off.finished, on.finished
    );
    assert_eq!(on.finished, spec.trials, "ON: every trial finishes");
    assert!(on_m < off_m, "ON {on_m:.3} m must beat OFF {off_m:.3} m");
    assert!(on_m <= 0.5, "ON {on_m:.3} m");
}
