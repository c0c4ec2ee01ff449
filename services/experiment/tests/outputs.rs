//! Tables, figures and command-line handling on hand-made reports (no simulation).

use mfnav_experiment::{
    CliError, ExperimentArgs, ExperimentReport, LocalizationArg, PaperFigures, PlotError, Runs,
    aggregate_mode, parse_start, plot_figure8, plot_map, render_markdown, render_table,
    spec_from_args,
};
use mfnav_geom::{Point2, Pose2};
use mfnav_trial::{Failure, Outcome, TrajectoryPoint, TrialResult, WaypointRecord};
use std::path::{Path, PathBuf};

fn trial(seed: u64, outcome: Outcome, n: usize, scale: f64) -> TrialResult {
    TrialResult {
        seed,
        outcome,
        waypoints: (0..n)
            .map(|i| WaypointRecord {
                index: i,
                time_s: i as f64,
                loc_error_m: scale * (i + 1) as f64,
                wp_error_m: 0.5 * scale * (i + 1) as f64,
                believed: Pose2::new(i as f64, 0.1, 0.0),
                truth: Pose2::new(i as f64, 0.0, 0.0),
                corrected: Point2::new(i as f64, 0.1),
            })
            .collect(),
        sim_time_s: n as f64,
        trajectory: (0..50)
            .map(|k| TrajectoryPoint {
                stamp_ns: k * 25_000_000,
                truth: Pose2::new(k as f64 * 0.1, 0.0, 0.0),
                believed: Pose2::new(k as f64 * 0.1, 0.05, 0.0),
                cmd: Default::default(),
                active: 0,
            })
            .collect(),
        corrected_waypoints: (0..n).map(|i| Point2::new(i as f64, 0.1)).collect(),
        local_minima: 1,
        feedback_cycles: 0,
    }
}

fn report(waypoints: usize) -> ExperimentReport {
    let off = vec![
        trial(1, Outcome::Finished, waypoints, 0.2),
        trial(2, Outcome::Failed(Failure::Collision), waypoints / 2, 0.3),
    ];
    let on = vec![
        trial(1, Outcome::Finished, waypoints, 0.1),
        trial(2, Outcome::Finished, waypoints, 0.12),
    ];
    ExperimentReport {
        seed: 5,
        trials: 2,
        waypoint_count: waypoints,
        runs: Runs {
            on: Some(aggregate_mode(true, on, waypoints, 1.0)),
            off: Some(aggregate_mode(false, off, waypoints, 2.0)),
        },
        paper: PaperFigures::new(),
    }
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mfnav-experiment-out-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn the_paper_columns_appear_with_ten_waypoints_only() {
    let ten = render_table(&report(10));
    assert!(
        ten.contains("paper OFF") && ten.contains("paper ON"),
        "{ten}"
    );
    assert!(
        ten.contains("1.57"),
        "the paper's Table 3 OFF average: {ten}"
    );
    assert!(
        ten.contains("3.21  3.27"),
        "the paper's Table 3 OFF row 10: {ten}"
    );
    assert!(ten.contains("7 / 10"), "{ten}");
    assert!(ten.contains("collision 1"), "{ten}");
    // Lines of a table have equal widths up to trailing blanks.
    let t3: Vec<&str> = ten
        .split("Table 3")
        .nth(1)
        .unwrap()
        .lines()
        .skip(4)
        .take(12)
        .collect();
    assert_eq!(t3.len(), 12);
    assert!(
        t3[0].starts_with("1 ") && t3[11].starts_with("σ of the μ"),
        "{ten}"
    );
    let bars = |l: &str| {
        l.char_indices()
            .filter(|c| c.1 == '|')
            .map(|c| l[..c.0].chars().count())
            .collect::<Vec<_>>()
    };
    assert!(t3.iter().all(|l| bars(l) == bars(t3[0])), "{ten}");

    let five = render_table(&report(5));
    assert!(!five.contains("paper"), "{five}");
    assert!(five.contains("Table 4"), "{five}");
    let md = render_markdown(&report(5));
    assert!(
        md.contains("| Waypoint No. | Feedback OFF n | Feedback OFF μ |"),
        "{md}"
    );
    assert_eq!(
        md.lines().filter(|l| l.starts_with("| 3 |")).count(),
        2,
        "{md}"
    );
    let md10 = render_markdown(&report(10));
    assert!(md10.contains("paper ON μ"), "{md10}");
}

#[test]
fn figures_are_svg_or_png_files() {
    let r = report(10);
    let fig = temp("fig8.svg");
    plot_figure8(&r, &fig).unwrap();
    let svg = std::fs::read_to_string(&fig).unwrap();
    assert!(svg.starts_with("<svg"));
    assert!(svg.contains("Feedback OFF") && svg.contains("Feedback ON"));
    assert!(svg.contains("paper"));
    assert!(matches!(
        plot_figure8(&r, temp("fig8.pdf")),
        Err(PlotError::Format(_))
    ));
    // The same figure as PNG, 3x: 3000 pixels wide. Its text needs a
    // system font; a machine without any gets the error that says so.
    let png = temp("fig8.png");
    match plot_figure8(&r, &png) {
        Ok(()) => {
            let bytes = std::fs::read(&png).unwrap();
            assert_eq!(&bytes[1..4], b"PNG");
            assert_eq!(u32::from_be_bytes(bytes[16..20].try_into().unwrap()), 3000);
        }
        Err(PlotError::Figure(e @ mfnav_figure::FigureError::NoFont(_))) => {
            assert!(e.to_string().contains("font"), "{e}");
            eprintln!("no system font here: {e}");
        }
        Err(e) => panic!("{e}"),
    }

    let c = mfnav_sim::course::test_loop_course(Default::default()).unwrap();
    let on = r.runs.on.as_ref().unwrap().first_trial().unwrap();
    let map_path = temp("map.svg");
    plot_map(&c.grid, &c.waypoints, &[("on", on)], &map_path).unwrap();
    let svg = std::fs::read_to_string(&map_path).unwrap();
    assert!(svg.contains("walls") && svg.contains("on: true path"));
    assert!(svg.contains("<rect"), "walls are drawn as rectangles");
    assert!(
        svg.len() < 2_000_000,
        "walls are merged, not one rectangle per cell"
    );
}

#[test]
fn command_line_options_build_the_spec() {
    let deploy = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy");
    let args = ExperimentArgs {
        trials: 3,
        map: Some(deploy.join("worlds/test-loop/map.yaml")),
        waypoints: Some(deploy.join("worlds/test-loop/waypoints.yaml")),
        start: Some("0,0,1.25".to_owned()),
        noise: Some("ideal".to_owned()),
        noise_profiles: deploy.join("noise-profiles.toml"),
        localization: Some(LocalizationArg::LidarMap),
        time_limit: 42.0,
        ..ExperimentArgs::default()
    };
    let spec = spec_from_args(&args).unwrap();
    assert_eq!(spec.trials, 3);
    assert_eq!(spec.modes, [false, true]);
    assert_eq!(spec.waypoints.waypoints.len(), 4);
    assert_eq!(spec.start, Pose2::new(0.0, 0.0, 1.25));
    assert_eq!(
        spec.config.sim.noise,
        mfnav_sim::NoiseProfiles::load(deploy.join("noise-profiles.toml"))
            .unwrap()
            .get("ideal")
            .unwrap()
    );
    assert_eq!(spec.config.estimator.mode, mfnav_estimation::Mode::LidarMap);
    assert_eq!(spec.config.time_limit_s, 42.0);

    let default = spec_from_args(&ExperimentArgs::default()).unwrap();
    assert_eq!(default.waypoints.waypoints.len(), 10, "the paper's course");
    assert_eq!(default.trials, 10);

    let bad = ExperimentArgs {
        noise: Some("no-such-profile".to_owned()),
        noise_profiles: deploy.join("noise-profiles.toml"),
        ..ExperimentArgs::default()
    };
    assert!(
        matches!(spec_from_args(&bad), Err(CliError::Input(m)) if m.contains("no-such-profile"))
    );
    assert!(parse_start("1,2").is_err());
    assert!(parse_start("1,x,3").is_err());
    assert_eq!(
        parse_start("-1, 2.5, 0").unwrap(),
        Pose2::new(-1.0, 2.5, 0.0)
    );
}

#[test]
fn a_course_without_waypoints_is_an_error_before_any_trial_runs() {
    let mut spec = mfnav_experiment::ExperimentSpec::paper(1);
    spec.waypoints.waypoints.clear();
    let calls = std::sync::atomic::AtomicUsize::new(0);
    let r = mfnav_experiment::run_experiment(&spec, |_, _| {
        calls.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    });
    assert!(
        matches!(
            r,
            Err(mfnav_experiment::ExperimentError::Trial(
                mfnav_trial::TrialError::NoWaypoints
            ))
        ),
        "{r:?}"
    );
    assert_eq!(calls.load(std::sync::atomic::Ordering::SeqCst), 0);
}
