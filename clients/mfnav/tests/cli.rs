//! Command-line conventions of `mfnav`, on the built binary.

use std::os::unix::process::ExitStatusExt;
use std::process::{Command, Stdio};

const MFNAV: &str = env!("CARGO_BIN_EXE_mfnav");

/// `mfnav types --json | head -1`: the reader is gone before the command
/// writes (its end of the pipe is closed first, so the failing write is
/// certain). The command must end quietly (SIGPIPE, as `cat` does), not
/// panic with "Broken pipe".
#[test]
fn output_into_a_closed_pipe_ends_quietly() {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = Command::new(MFNAV)
        .args(["types", "--json"])
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .expect("mfnav runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(
        out.status.signal(),
        Some(libc::SIGPIPE),
        "{:?}: {stderr}",
        out.status
    );
}

/// Every sibling binary answers `--version` with its name and version.
#[test]
fn every_binary_answers_version() {
    for name in [
        "mfnav",
        "mfnav-estimator",
        "mfnav-navigator",
        "mfnav-sim-driver",
        "mfnav-replay-driver",
        "mfnav-bench-endpoint",
        "mfnav-loopback-listener",
        "mfnav-loopback-talker",
    ] {
        let bin = if name == "mfnav" {
            std::path::PathBuf::from(MFNAV)
        } else {
            mfnav_testkit::workspace_binary(name)
        };
        let out = Command::new(&bin).arg("--version").output().expect("runs");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{name}: {out:?}");
        assert!(
            text.contains(env!("CARGO_PKG_VERSION")),
            "{name} --version: {text}"
        );
    }
}

/// Output paths are checked before the work: with a folder that does not
/// exist, `experiment` fails at once (before any trial; here even before the
/// course would load), naming the path, for each output option; so is a
/// figure format that does not exist.
#[test]
fn an_unwritable_output_fails_before_the_work_starts() {
    let bad = "/nonexistent-mfnav-folder/r.json";
    for args in [
        vec!["experiment", "--trials", "50", "--json", bad],
        vec!["experiment", "--trials", "50", "--markdown", bad],
        vec!["experiment", "--trials", "50", "--plot", bad],
        // The log does not exist either: the output is checked first.
        vec![
            "eval-log",
            "--log",
            "/no/such.bag",
            "--map",
            "/no/m.yaml",
            "--relations",
            "/no/r",
            "--json",
            bad,
        ],
        vec!["eval-suite", "--json", bad],
        // A figure format that does not exist, in a folder that does.
        vec![
            "experiment",
            "--trials",
            "50",
            "--plot",
            "/tmp/mfnav-figure.pdf",
        ],
        vec!["bench", "--plot", "/tmp/mfnav-bench.pdf"],
    ] {
        let t = std::time::Instant::now();
        let out = Command::new(MFNAV)
            .args(&args)
            .output()
            .expect("mfnav runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}");
        let named = args.last().unwrap();
        assert!(stderr.contains(named), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        // Not a timing assertion: 50 trials would take minutes, so an
        // answer before any ran is what this tells apart.
        eprintln!("{args:?}: refused in {:?}", t.elapsed());
        assert!(out.stdout.is_empty(), "{args:?}: printed before refusing");
    }
}

/// `--json -` writes the JSON alone on standard output.
#[test]
fn a_dash_output_is_standard_output() {
    let out = Command::new(MFNAV)
        .args([
            "experiment",
            "--trials",
            "1",
            "--feedback",
            "on",
            "--quiet",
            "--json",
            "-",
        ])
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .expect("mfnav runs");
    assert!(out.status.success(), "{out:?}");
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("standard output is the JSON alone");
    assert_eq!(v["trials"], 1, "{v}");
    assert!(
        !std::path::Path::new("-").exists(),
        "a file named `-` was written"
    );
}

/// `mfnav list` and `mfnav info` as separate processes, against odometry
/// and a topic of one's own that this test publishes over real shared
/// memory (100 Hz for as long as the commands run).
#[test]
fn list_and_info_show_type_ports_and_rate() {
    use ipc_types::{Odometry, Topic};
    use std::sync::atomic::{AtomicBool, Ordering};
    let ns = mfnav_testkit::unique_namespace("cli-list");
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let publisher = {
        let (ns, stop) = (ns.clone(), stop.clone());
        std::thread::spawn(move || {
            let stack = mfnav_plumbing::Stack::open(&ns, "test-publisher").unwrap();
            let odom = stack.publisher::<Odometry>().unwrap();
            let own = stack
                .publisher_on::<Odometry>(&format!("{ns}/wheel_odom"), Topic::Scan)
                .unwrap();
            let mut k = 0u64;
            while !stop.load(Ordering::SeqCst) {
                k += 1;
                for p in [&odom, &own] {
                    p.publish_with(|m| m.header.stamp_ns = k * 10_000_000)
                        .unwrap();
                }
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
        })
    };
    std::thread::sleep(std::time::Duration::from_millis(300));
    let run = |args: &[&str]| {
        let out = Command::new(MFNAV)
            .args(args)
            .args(["--namespace", &ns])
            .output()
            .expect("mfnav runs");
        (
            out.status,
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (status, listed, err) = run(&["list", "--json", "--window-s", "1"]);
    let (info_status, info, _) = run(&["info", "wheel_odom", "--window-s", "0.5"]);
    let (missing_status, _, missing) = run(&["info", "nope", "--window-s", "0"]);
    stop.store(true, Ordering::SeqCst);
    publisher.join().unwrap();

    assert!(status.success(), "{err}");
    let rows: Vec<serde_json::Value> = listed
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let topics: Vec<&str> = rows.iter().map(|r| r["topic"].as_str().unwrap()).collect();
    assert_eq!(topics, ["odom", "wheel_odom"], "{listed}");
    for r in &rows {
        assert_eq!(r["type"], "mfnav::Odometry.v1", "{r}");
        assert_eq!(r["publishers"], 1, "{r}");
        assert_eq!(r["subscribers"], 0, "{r}");
        // About 100 Hz; a lost or doubled count would be far off.
        let hz = r["rate_hz"].as_f64().expect("a measured rate");
        assert!((30.0..200.0).contains(&hz), "{r}");
    }
    assert!(info_status.success());
    assert!(
        info.contains(&format!("service:      {ns}/wheel_odom"))
            && info.contains("mfnav::Odometry.v1")
            && info.contains("publishers:   1 (at most 2)"),
        "{info}"
    );
    assert!(!missing_status.success());
    assert!(
        missing.contains("no service") && missing.contains("wheel_odom"),
        "{missing}"
    );
}

/// One spelling per concept, in every command's `--help`: a duration says
/// its unit (`-s` or `-ms`), a result file is `-o/--output`, `--json`,
/// `--markdown`, `--plot` or `--<what>-out`, never `--out` or `--report`
/// (those stay as hidden aliases of the old spellings).
#[test]
fn flags_spell_units_and_outputs_one_way() {
    let subcommands: &[&[&str]] = &[
        &["up"],
        &["experiment"],
        &["bench"],
        &["record"],
        &["replay"],
        &["view"],
        &["eval-log"],
        &["eval-suite"],
        &["faults"],
        &["echo"],
        &["hz"],
        &["list"],
        &["info"],
        &["map", "build"],
        &["course-gen"],
    ];
    let duration_words = [
        "timeout",
        "duration",
        "window",
        "time-limit",
        "deadline",
        "linger",
        "interval",
        "delay",
        "idle",
        "resend",
        "seconds",
    ];
    let mut bad = Vec::new();
    for sub in subcommands {
        let out = Command::new(MFNAV)
            .args(*sub)
            .arg("--help")
            .output()
            .expect("mfnav runs");
        let help = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{sub:?} --help");
        let flags = help
            .split_whitespace()
            .filter(|w| w.starts_with("--"))
            .map(|w| w.trim_end_matches([',', '.']).to_string());
        for flag in flags {
            let name = &flag[2..];
            if duration_words.iter().any(|w| name.contains(w))
                && !(name.ends_with("-s") || name.ends_with("-ms"))
            {
                bad.push(format!("{sub:?} {flag}: a duration without its unit"));
            }
            if name == "out" || name == "report" {
                bad.push(format!("{sub:?} {flag}: an output spelled the old way"));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
    // The old spellings still work.
    let old = Command::new(MFNAV)
        .args(["hz", "scan", "--window", "0.1", "--count", "0", "--help"])
        .output()
        .unwrap();
    assert!(old.status.success());
}

/// The README's exit-code table lists every run outcome with its code and
/// report name, so a new outcome cannot go undocumented.
#[test]
fn the_readme_documents_every_exit_code() {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md"))
        .expect("the README");
    for e in ipc_types::RunExit::ALL {
        let code = e.code();
        let row = readme
            .lines()
            .find(|l| l.starts_with(&format!("| {code} |")))
            .unwrap_or_else(|| panic!("no row for exit code {code} in the README"));
        assert!(
            code <= 2 || row.contains(&format!("`{}`", e.as_str())),
            "exit code {code}: the row does not name `{}`: {row}",
            e.as_str()
        );
    }
}

/// Logs into a pipe or a file are plain text: no ANSI colour codes when
/// stderr is not a terminal (here: a pipe), whatever the log says.
#[test]
fn no_colour_codes_when_stderr_is_not_a_terminal() {
    let ns = mfnav_testkit::unique_namespace("cli-colour");
    let out_file = std::env::temp_dir().join(format!("{ns}.mcap"));
    let out = Command::new(MFNAV)
        .args(["record", "--namespace", &ns, "--duration-s", "0.2", "-o"])
        .arg(&out_file)
        .env_remove("NO_COLOR")
        .env("RUST_LOG", "info")
        .output()
        .expect("mfnav runs");
    let _ = std::fs::remove_file(&out_file);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("INFO"),
        "the test needs a log line: {stderr}"
    );
    assert!(
        !stderr.contains('\u{1b}'),
        "colour codes in a pipe: {stderr:?}"
    );
}

/// `mfnav course-gen` writes the shipped test loop byte for byte, and
/// refuses a seed without the recesses it places.
#[test]
fn course_gen_writes_the_shipped_world() {
    let dir = std::env::temp_dir().join(format!("mfnav-course-gen-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(MFNAV)
        .args(["course-gen", "--course", "test-loop"])
        .arg(&dir)
        .output()
        .expect("mfnav runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let shipped =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/worlds/test-loop");
    for f in ["map.yaml", "map.pgm", "waypoints.yaml"] {
        assert_eq!(
            std::fs::read(dir.join(f)).unwrap(),
            std::fs::read(shipped.join(f)).unwrap(),
            "{f}"
        );
    }
    let bad = Command::new(MFNAV)
        .args(["course-gen", "--course", "test-loop", "--seed", "3"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--features on"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `mfnav course-gen --course oblique-loop`: the files load as a map and a
/// waypoint list whose corners carry both walls' directions, the printed
/// start pose is in free space, and another seed gives another world.
#[test]
fn course_gen_writes_an_oblique_loop_that_loads() {
    let base = std::env::temp_dir().join(format!("mfnav-oblique-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let gen_world = |seed: &str| {
        let dir = base.join(seed);
        let out = Command::new(MFNAV)
            .args(["course-gen", "--course", "oblique-loop", "--seed", seed])
            .arg(&dir)
            .output()
            .expect("mfnav runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        (dir, String::from_utf8_lossy(&out.stdout).to_string())
    };
    let (dir, printed) = gen_world("1");
    let map = mfnav_world::load_map(dir.join("map.yaml")).unwrap();
    let wps = mfnav_world::load_waypoints(dir.join("waypoints.yaml"), Some(&map)).unwrap();
    let corners = wps
        .waypoints
        .iter()
        .filter(|w| w.corner_yaws.is_some())
        .count();
    assert_eq!(
        corners, 5,
        "a corner waypoint at each of the five inner turns"
    );
    let start = printed
        .split("start (")
        .nth(1)
        .and_then(|r| r.split(')').next())
        .expect("the start pose is printed");
    let xy: Vec<f64> = start
        .split(',')
        .take(2)
        .map(|v| v.trim().parse().unwrap())
        .collect();
    assert!(
        map.is_free(mfnav_geom::Point2::new(xy[0], xy[1])),
        "{start}"
    );
    let (other, _) = gen_world("2");
    assert_ne!(
        std::fs::read(dir.join("waypoints.yaml")).unwrap(),
        std::fs::read(other.join("waypoints.yaml")).unwrap()
    );
    let bad = Command::new(MFNAV)
        .args(["course-gen", "--course", "oblique-loop", "--features", "on"])
        .arg(base.join("bad"))
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let _ = std::fs::remove_dir_all(&base);
}
