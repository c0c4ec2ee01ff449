//! The scenarios of the campaign, one function each.

use crate::observe::{Event, Watch};
use crate::procs;
use crate::{Env, Row};
use anyhow::{Context, bail};
use mfnav_plumbing::{ChildProcess, SpawnOptions};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// A scenario: its name and what runs it.
pub type Scenario = (&'static str, fn(&Env) -> anyhow::Result<Row>);

/// Every scenario, in order.
pub const ALL: [Scenario; 16] = [
    ("stale-pose-realtime", stale_pose_realtime),
    ("launcher-sigkill", launcher_sigkill),
    ("estimator-sigkill-lockstep", |e| {
        process_sigkill(e, "mfnav-estimator", "lockstep")
    }),
    ("estimator-sigkill-realtime", |e| {
        process_sigkill(e, "mfnav-estimator", "realtime")
    }),
    ("navigator-sigkill-lockstep", |e| {
        process_sigkill(e, "mfnav-navigator", "lockstep")
    }),
    ("navigator-sigkill-realtime", |e| {
        process_sigkill(e, "mfnav-navigator", "realtime")
    }),
    ("far-future-stamp", far_future_stamp),
    ("second-launcher", second_launcher),
    ("start-up-failure", start_up_failure),
    ("check-cpus-and-run-bits", check_cpus_and_run_bits),
    ("huge-pgm", huge_pgm),
    ("replay-count-zero", replay_count_zero),
    ("carmen-backwards-stamp", carmen_backwards_stamp),
    ("bad-waypoints", bad_waypoints),
    ("odometry-jump", odometry_jump),
    ("echo-without-stack", echo_without_stack),
];

/// A row under construction.
fn row(fault: &str, expected: &str) -> Row {
    Row {
        name: "",
        fault: fault.to_string(),
        expected: expected.to_string(),
        observed: String::new(),
        pass: false,
        recovered_in_s: None,
        wall_s: 0.0,
    }
}

/// `mfnav up DESCRIPTOR --namespace NS --json R` started as a child
/// (stderr to a file); returns it with the report and stderr paths.
fn spawn_up(
    env: &Env,
    descriptor: &Path,
    ns: &str,
    extra: &[&str],
) -> anyhow::Result<(ChildProcess, PathBuf, PathBuf)> {
    let report = env.work(&format!("{ns}.json"));
    let stderr = env.work(&format!("{ns}.log"));
    let mut cmd = Command::new(env.bin("mfnav"));
    cmd.arg("up")
        .arg(descriptor)
        .args(["--namespace", ns, "--quiet", "--json"])
        .arg(&report)
        .args(extra)
        .env("RUST_LOG", "info");
    // Its table goes to the captured stdout, its log to the file.
    let options = SpawnOptions {
        stderr_to: Some(stderr.clone()),
        capture_stdout: true,
        ..SpawnOptions::default()
    };
    let child = ChildProcess::spawn("mfnav up", cmd, &options).context("starting mfnav up")?;
    Ok((child, report, stderr))
}

fn read_report(path: &Path) -> anyhow::Result<serde_json::Value> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("no report at {}", path.display()))?;
    Ok(serde_json::from_str(&text)?)
}

/// "finished, 10 of 10 waypoints, restarts {...}" from a report.
fn summary(report: &serde_json::Value) -> String {
    format!(
        "{}, {} of {} waypoints, restarts {}",
        report["reason"].as_str().unwrap_or("?"),
        report["waypoints_reached"],
        report["waypoint_count"],
        report["restarts"]
    )
}

/// Waits for a child to end, SIGKILL after `timeout`.
fn wait_end(child: &mut ChildProcess, timeout: Duration) -> Option<std::process::ExitStatus> {
    match child.wait_timeout(timeout) {
        Some(s) => Some(s),
        None => {
            child.terminate(Duration::from_secs(5));
            None
        }
    }
}

/// The last line of a file that contains `needle`.
fn log_line(path: &Path, needle: &str) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    text.lines()
        .rev()
        .find(|l| l.contains(needle))
        .map(str::to_string)
}

/// A `key=value` number from a log line (tracing's field format).
fn field(line: &str, key: &str) -> Option<u64> {
    let start = line.find(&format!("{key}="))? + key.len() + 1;
    let v: String = line[start..]
        .chars()
        .skip_while(|c| !c.is_ascii_digit())
        .take_while(|c| c.is_ascii_digit())
        .collect();
    v.parse().ok()
}

fn stale_pose_realtime(env: &Env) -> anyhow::Result<Row> {
    let mut r = row(
        "SIGSTOP of the estimator for 7 s, realtime, robot at speed",
        "zero cmd_vel within 75 ms (3 scan periods) of the last pose; the robot stops (< 1 m on the stale pose); poses resume after SIGCONT",
    );
    let ns = env.namespace("stop");
    let (mut up, _, _) = spawn_up(env, &env.deploy("fmt-course-realtime.toml"), &ns, &[])?;
    let est = procs::wait_for_child(up.pid(), "mfnav-estimator", Duration::from_secs(30))
        .context("the estimator did not start")?;
    let watch = Watch::open(&ns)?;
    // Drive until the robot is at speed, then freeze the estimator.
    let mut truth = None;
    watch
        .until(Duration::from_secs(60), |e| match e {
            Event::Truth(t) => {
                truth = Some(t);
                (t.header.stamp_ns > 8_000_000_000 && t.linear > 0.8).then_some(())
            }
            _ => None,
        })
        .context("the robot never reached speed")?;
    procs::signal(est, libc::SIGSTOP);
    let stopped_at = Instant::now();
    let mut last_pose: Option<Instant> = None;
    let mut first_stop: Option<Instant> = None;
    let mut at_last_pose = truth.map(|t| (t.pose.x, t.pose.y));
    let mut latest = at_last_pose;
    watch.until(Duration::from_secs(7), |e| {
        match e {
            Event::Pose(at, _) => {
                last_pose = Some(at);
                at_last_pose = latest;
            }
            Event::Cmd(at, c) if c.linear == 0.0 && c.angular == 0.0 && first_stop.is_none() => {
                first_stop = Some(at);
            }
            Event::Truth(t) => latest = Some((t.pose.x, t.pose.y)),
            _ => {}
        }
        None::<()>
    });
    let last_pose = last_pose.unwrap_or(stopped_at);
    procs::signal(est, libc::SIGCONT);
    let cont_at = Instant::now();
    let resumed = watch.until(Duration::from_secs(10), |e| match e {
        Event::Pose(at, _) => Some(at),
        _ => None,
    });
    let drove = match (at_last_pose, latest) {
        (Some(a), Some(b)) => (a.0 - b.0).hypot(a.1 - b.1),
        _ => f64::NAN,
    };
    let gap_ms = first_stop.map(|s| s.saturating_duration_since(last_pose).as_secs_f64() * 1e3);
    r.recovered_in_s = resumed.map(|at| at.duration_since(cont_at).as_secs_f64());
    r.observed = format!(
        "first zero command {} after the last pose; drove {drove:.2} m on the stale pose; poses {}",
        gap_ms.map_or("never".to_string(), |g| format!("{g:.0} ms")),
        if resumed.is_some() {
            "resumed"
        } else {
            "did not resume"
        }
    );
    r.pass = gap_ms.is_some_and(|g| g <= 75.0) && drove < 1.0 && resumed.is_some();
    up.terminate(Duration::from_secs(10));
    Ok(r)
}

fn launcher_sigkill(env: &Env) -> anyhow::Result<Row> {
    let mut r = row(
        "SIGKILL of `mfnav up` during a run, then `mfnav up` again in the namespace",
        "no process of the stack alive 1 s later; the next run finishes honestly (10 of 10)",
    );
    let ns = env.namespace("kill");
    let fmt = env.deploy("fmt-course.toml");
    let (mut up, _, _) = spawn_up(env, &fmt, &ns, &[])?;
    procs::wait_for_child(up.pid(), "mfnav-sim-driver", Duration::from_secs(30))
        .context("the simulator did not start")?;
    std::thread::sleep(Duration::from_millis(1500));
    let before = procs::processes_in(&ns).len();
    up.signal(libc::SIGKILL);
    up.wait_timeout(Duration::from_secs(5));
    std::thread::sleep(Duration::from_secs(1));
    let alive = procs::processes_in(&ns);
    let (mut again, report, _) = spawn_up(env, &fmt, &ns, &[])?;
    let status = wait_end(&mut again, Duration::from_secs(120));
    let report = read_report(&report)?;
    r.observed = format!(
        "{} of {before} processes alive 1 s after the kill; next run: exit {:?}, {}",
        alive.len(),
        status.and_then(|s| s.code()),
        summary(&report)
    );
    r.pass = alive.is_empty()
        && status.is_some_and(|s| s.success())
        && report["finished"] == true
        && report["waypoints_reached"] == 10;
    Ok(r)
}

fn process_sigkill(env: &Env, binary: &'static str, mode: &str) -> anyhow::Result<Row> {
    let who = binary.trim_start_matches("mfnav-");
    let mut r = row(
        &format!("SIGKILL of the {who} on the paper's course, {mode}"),
        "restarted (resumed where it was), the course finishes",
    );
    let ns = env.namespace(&format!("{who}-{mode}"));
    let (mut up, report, _) =
        spawn_up(env, &env.deploy("fmt-course.toml"), &ns, &["--mode", mode])?;
    let pid = procs::wait_for_child(up.pid(), binary, Duration::from_secs(30))
        .with_context(|| format!("the {who} did not start"))?;
    let watch = Watch::open(&ns)?;
    // Kill it where the course runs at negative x (the resume pose then
    // starts with a minus sign).
    watch
        .until(Duration::from_secs(240), |e| match e {
            Event::Pose(_, p) => (p.pose.x < -5.0).then_some(()),
            _ => None,
        })
        .context("the robot never reached x < -5 m")?;
    procs::signal(pid, libc::SIGKILL);
    let killed_at = Instant::now();
    let resumed = watch.until(Duration::from_secs(30), |e| match e {
        Event::Cmd(at, c) if at > killed_at + Duration::from_millis(50) && c.linear != 0.0 => {
            Some(at)
        }
        _ => None,
    });
    let status = wait_end(&mut up, Duration::from_secs(300));
    let report = read_report(&report)?;
    r.recovered_in_s = resumed.map(|at| at.duration_since(killed_at).as_secs_f64());
    r.observed = format!(
        "exit {:?}: {}",
        status.and_then(|s| s.code()),
        summary(&report)
    );
    r.pass = status.is_some_and(|s| s.success())
        && report["finished"] == true
        && report["restarts"][who] == 1;
    Ok(r)
}

/// Publishes one odometry sample and one scan into `ns`, made by `make`
/// from the newest pose and ground truth, from this process (a second
/// publisher on those services, as a faulty driver would be).
fn inject(
    env: &Env,
    ns: &str,
    make: impl FnOnce(&ipc_types::GroundTruth, &mut ipc_types::Odometry, &mut ipc_types::LaserScan),
) -> anyhow::Result<()> {
    let _ = env;
    let stack = mfnav_plumbing::Stack::open(ns, "faults-inject")?;
    let odom = stack.publisher::<ipc_types::Odometry>()?;
    let scan = stack.publisher::<ipc_types::LaserScan>()?;
    let watch = Watch::open(ns)?;
    let truth = watch
        .until(Duration::from_secs(30), |e| match e {
            Event::Truth(t) if t.header.stamp_ns > 3_000_000_000 => Some(t),
            _ => None,
        })
        .context("no ground truth")?;
    let mut o = ipc_types::Odometry::default();
    let mut s: Box<ipc_types::LaserScan> = bytemuck::allocation::zeroed_box();
    s.range_max = 30.0;
    s.range_min = 0.1;
    s.angle_increment = 0.01;
    s.beam_count = 3;
    s.ranges[..3].copy_from_slice(&[1.0, 1.0, 1.0]);
    make(&truth, &mut o, &mut s);
    odom.publish(&o)?;
    scan.publish(&s)?;
    // Keep the publishers a moment: their samples go when they go.
    std::thread::sleep(Duration::from_millis(300));
    Ok(())
}

/// Runs a realtime stack on the paper's course, injects with `make`, and
/// watches the poses for 3 s after it; returns the poses' stamps then, and
/// the estimator's exit line.
fn injection_run(
    env: &Env,
    tag: &str,
    make: impl FnOnce(&ipc_types::GroundTruth, &mut ipc_types::Odometry, &mut ipc_types::LaserScan),
) -> anyhow::Result<(Vec<u64>, PathBuf)> {
    let ns = env.namespace(tag);
    let (mut up, _, log) = spawn_up(env, &env.deploy("fmt-course-realtime.toml"), &ns, &[])?;
    procs::wait_for_child(up.pid(), "mfnav-sim-driver", Duration::from_secs(30))
        .context("the simulator did not start")?;
    inject(env, &ns, make)?;
    let watch = Watch::open(&ns)?;
    let mut stamps = Vec::new();
    let until = Instant::now() + Duration::from_secs(3);
    watch.until(Duration::from_secs(4), |e| {
        match e {
            Event::Pose(_, p) => stamps.push(p.header.stamp_ns),
            Event::Tick(at) if at > until => return Some(()),
            _ => {}
        }
        None
    });
    up.signal(libc::SIGTERM);
    wait_end(&mut up, Duration::from_secs(20));
    Ok((stamps, log))
}

fn far_future_stamp(env: &Env) -> anyhow::Result<Row> {
    let mut r = row(
        "one odometry sample and one scan stamped 2^64 - 1 s from a second publisher, realtime",
        "both rejected, counted and warned about; no pose with that stamp; poses go on",
    );
    let far = u64::MAX - 1_000_000_000;
    let (stamps, log) = injection_run(env, "future", |t, o, s| {
        o.header.stamp_ns = far;
        o.pose = t.pose;
        s.header.stamp_ns = far;
    })?;
    let frozen = stamps.windows(2).filter(|w| w[1] <= w[0]).count();
    let warned = log_line(&log, "implausibly far").is_some();
    let exit = log_line(&log, "estimator stopping").unwrap_or_default();
    let counted = field(&exit, "stamps_implausible").unwrap_or(0);
    r.observed = format!(
        "{} poses in 3 s after it, {} not newer than the one before, {} with the bad stamp; warned: {warned}; counted: {counted}",
        stamps.len(),
        frozen,
        stamps.iter().filter(|&&s| s == far).count()
    );
    r.pass = stamps.len() > 60 && frozen == 0 && !stamps.contains(&far) && warned && counted >= 2;
    Ok(r)
}

fn odometry_jump(env: &Env) -> anyhow::Result<Row> {
    let mut r = row(
        "an odometry sample 1 km from the last, then one stamped 10 s in the past, realtime",
        "neither integrated; both warned about and in the estimator's exit counters; poses go on",
    );
    let ns = env.namespace("jump");
    let (mut up, _, log) = spawn_up(env, &env.deploy("fmt-course-realtime.toml"), &ns, &[])?;
    procs::wait_for_child(up.pid(), "mfnav-sim-driver", Duration::from_secs(30))
        .context("the simulator did not start")?;
    inject(env, &ns, |t, o, s| {
        o.header.stamp_ns = t.header.stamp_ns + 1_000_000;
        o.pose = t.pose;
        o.pose.x += 1000.0;
        s.header.stamp_ns = 1;
    })?;
    // Warnings are rate-limited to one a second: let the first one pass.
    std::thread::sleep(Duration::from_millis(1200));
    inject(env, &ns, |t, o, s| {
        o.header.stamp_ns = t.header.stamp_ns.saturating_sub(10_000_000_000);
        o.pose = t.pose;
        s.header.stamp_ns = 1;
    })?;
    let watch = Watch::open(&ns)?;
    let poses = watch
        .until(Duration::from_secs(5), |e| match e {
            Event::Pose(_, p) => Some(p),
            _ => None,
        })
        .is_some();
    up.signal(libc::SIGTERM);
    wait_end(&mut up, Duration::from_secs(20));
    let exit = log_line(&log, "estimator stopping").unwrap_or_default();
    let kidnaps = field(&exit, "kidnaps").unwrap_or(0);
    let rejected = field(&exit, "odom_rejected").unwrap_or(0);
    let warned_jump = log_line(&log, "jumped farther").is_some();
    let warned_back = log_line(&log, "older than the last").is_some();
    r.observed = format!(
        "exit counters: kidnaps {kidnaps}, odom_rejected {rejected}; warned: jump {warned_jump}, backwards {warned_back}; poses after: {poses}"
    );
    r.pass = kidnaps >= 1 && rejected >= 1 && warned_jump && warned_back && poses;
    Ok(r)
}

fn second_launcher(env: &Env) -> anyhow::Result<Row> {
    let mut r = row(
        "a second `mfnav up` in the namespace of a running one",
        "refused at once, naming the running launcher; the first run finishes untouched",
    );
    let ns = env.namespace("two");
    let fmt = env.deploy("fmt-course.toml");
    let (mut first, report, _) = spawn_up(env, &fmt, &ns, &[])?;
    procs::wait_for_child(first.pid(), "mfnav-sim-driver", Duration::from_secs(30))
        .context("the first run did not start")?;
    let t = Instant::now();
    let second = Command::new(env.bin("mfnav"))
        .args(["up"])
        .arg(&fmt)
        .args(["--namespace", &ns, "--quiet"])
        .output()?;
    let refused_in = t.elapsed().as_secs_f64();
    let msg = String::from_utf8_lossy(&second.stderr);
    let names = msg.contains(&format!("process {}", first.pid()));
    let status = wait_end(&mut first, Duration::from_secs(120));
    let report = read_report(&report)?;
    r.observed = format!(
        "second: exit {:?} after {refused_in:.1} s, names pid {}: {names}; first: {}",
        second.status.code(),
        first.pid(),
        summary(&report)
    );
    r.pass = !second.status.success()
        && names
        && status.is_some_and(|s| s.success())
        && report["waypoints_reached"] == 10;
    Ok(r)
}

/// A copy of the paper's descriptor in the work folder with `edit` applied
/// (paths made absolute so it works from there).
fn edited_descriptor(
    env: &Env,
    name: &str,
    edit: impl Fn(String) -> String,
) -> anyhow::Result<PathBuf> {
    let text = std::fs::read_to_string(env.deploy("fmt-course.toml"))?;
    let deploy = env.options.deploy_dir.display().to_string();
    let text = text
        .replace("\"worlds/", &format!("\"{deploy}/worlds/"))
        .replace("\"config/", &format!("\"{deploy}/config/"));
    let path = env.work(name);
    std::fs::write(&path, edit(text))?;
    Ok(path)
}

fn start_up_failure(env: &Env) -> anyhow::Result<Row> {
    let mut r = row(
        "the estimator fails during start-up (a waypoint file it refuses), the navigator already runs",
        "`mfnav up` fails naming the estimator; nothing of the stack is left running",
    );
    let bad = env.work("wall-waypoints.yaml");
    std::fs::write(
        &bad,
        "frame: map\nswitch_radius: 0.25\nwaypoints:\n  - {x: 0.0, y: 4.0}\n  - {x: 50.0, y: 50.0}\n",
    )?;
    let descriptor = edited_descriptor(env, "start-failure.toml", |t| {
        t.replace(
            "\"--waypoints\", \"{waypoints}\"",
            &format!("\"--waypoints\", \"{}\"", bad.display()),
        )
    })?;
    let ns = env.namespace("startfail");
    let out = Command::new(env.bin("mfnav"))
        .arg("up")
        .arg(&descriptor)
        .args(["--namespace", &ns, "--quiet"])
        .output()?;
    std::thread::sleep(Duration::from_millis(200));
    let left = procs::processes_in(&ns);
    let msg = String::from_utf8_lossy(&out.stderr);
    let named = msg.contains("estimator") && msg.contains("start-up");
    r.observed = format!(
        "exit {:?}, message names the estimator: {named}, processes left: {}",
        out.status.code(),
        left.len()
    );
    r.pass = !out.status.success() && named && left.is_empty();
    Ok(r)
}

fn check_cpus_and_run_bits(env: &Env) -> anyhow::Result<Row> {
    let mut r = row(
        "descriptors with `cpus = [99]`, with a binary without its run bit",
        "`mfnav up --check` calls both invalid, naming the CPU and the binary",
    );
    let cpus = edited_descriptor(env, "cpus.toml", |t| {
        t.replacen("cpus = [1]", "cpus = [99]", 1)
    })?;
    let copy = env.work("mfnav-navigator-no-run-bit");
    std::fs::copy(env.bin("mfnav-navigator"), &copy)?;
    std::fs::set_permissions(&copy, std::os::unix::fs::PermissionsExt::from_mode(0o644))?;
    let runbit = edited_descriptor(env, "runbit.toml", |t| {
        t.replace(
            "binary = \"mfnav-navigator\"",
            &format!("binary = \"{}\"", copy.display()),
        )
    })?;
    let check = |d: &Path| -> anyhow::Result<(bool, String)> {
        let out = Command::new(env.bin("mfnav"))
            .arg("up")
            .arg(d)
            .arg("--check")
            .output()?;
        Ok((
            out.status.success(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        ))
    };
    let (ok1, m1) = check(&cpus)?;
    let (ok2, m2) = check(&runbit)?;
    let named1 = m1.contains("cpu 99");
    let named2 = m2.contains("not executable");
    r.observed = format!(
        "cpus: valid {ok1}, names cpu 99: {named1}; run bit: valid {ok2}, says not executable: {named2}"
    );
    r.pass = !ok1 && !ok2 && named1 && named2;
    Ok(r)
}

fn huge_pgm(env: &Env) -> anyhow::Result<Row> {
    let mut r = row(
        "a map whose PGM header announces 4000000 x 4000000 pixels",
        "a clear error naming the image, no abort, nothing allocated",
    );
    let pgm = env.work("huge.pgm");
    std::fs::write(&pgm, b"P5\n4000000 4000000\n255\n\x00\x00\x00\x00")?;
    let yaml = env.work("huge.yaml");
    std::fs::write(
        &yaml,
        "image: huge.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    )?;
    let wps = env.work("huge-waypoints.yaml");
    std::fs::write(&wps, "frame: map\nwaypoints:\n  - {x: 1.0, y: 1.0}\n")?;
    let out = Command::new(env.bin("mfnav-estimator"))
        .args(["--check", "--start", "0,0,0", "--map"])
        .arg(&yaml)
        .arg("--waypoints")
        .arg(&wps)
        .output()?;
    let msg = String::from_utf8_lossy(&out.stderr);
    let named = msg.contains("huge.pgm") && msg.contains("larger than");
    r.observed = format!(
        "exit {:?}, names the image and the limit: {named}",
        out.status.code()
    );
    r.pass = out.status.code() == Some(1) && named;
    Ok(r)
}

fn replay_count_zero(env: &Env) -> anyhow::Result<Row> {
    let mut r = row(
        "`mfnav-replay-driver --count 0`, `mfnav eval-log --count 0`",
        "each exits with an error saying the window is empty (no panic, no NaN)",
    );
    let Some(radish) = env.options.radish_dir.clone() else {
        r.observed = "skipped: no Radish logs".into();
        r.pass = true;
        return Ok(r);
    };
    let drv = Command::new(env.bin("mfnav-replay-driver"))
        .args([
            "--namespace",
            &env.namespace("zero"),
            "--count",
            "0",
            "--log",
        ])
        .arg(radish.join("mit-csail.clf"))
        .output()?;
    let m1 = String::from_utf8_lossy(&drv.stderr);
    let ev = Command::new(env.bin("mfnav"))
        .args(["eval-log", "--count", "0", "--feedback-seeds", "0"])
        .args(["--start-index", "61", "--start=0,0,0", "--log"])
        .arg(radish.join("mit-csail.bag"))
        .arg("--map")
        .arg(env.deploy("worlds/fmt-course/map.yaml"))
        .arg("--relations")
        .arg(radish.join("mit-csail.relations"))
        .output()?;
    let m2 = String::from_utf8_lossy(&ev.stderr);
    let said = |m: &str| m.contains("0 scans") || m.contains("window");
    r.observed = format!(
        "driver: exit {:?}, says why: {}; eval-log: exit {:?}, says why: {}",
        drv.status.code(),
        said(&m1),
        ev.status.code(),
        said(&m2)
    );
    r.pass = drv.status.code() == Some(1) && ev.status.code() == Some(1) && said(&m1) && said(&m2);
    Ok(r)
}

fn carmen_backwards_stamp(env: &Env) -> anyhow::Result<Row> {
    let mut r = row(
        "a CARMEN log with one timestamp set 10 s back, accelerated replay",
        "the line is skipped with a warning naming it; the replay runs to its end",
    );
    let Some(radish) = env.options.radish_dir.clone() else {
        r.observed = "skipped: no Radish logs".into();
        r.pass = true;
        return Ok(r);
    };
    let text = std::fs::read_to_string(radish.join("mit-csail.clf"))?;
    let mut lines: Vec<String> = text.lines().take(200).map(str::to_string).collect();
    let mut f: Vec<String> = lines[100].split(' ').map(str::to_string).collect();
    let n = f.len();
    let t: f64 = f[n - 3].parse()?;
    f[n - 3] = format!("{:.6}", t - 10.0);
    lines[100] = f.join(" ");
    let log = env.work("backwards.clf");
    std::fs::write(&log, lines.join("\n"))?;
    let t0 = Instant::now();
    let out = Command::new(env.bin("mfnav-replay-driver"))
        .args([
            "--namespace",
            &env.namespace("back"),
            "--mode",
            "accelerated",
            "--speed",
            "50",
        ])
        .args(["--wait-for-subscribers", "0", "--log"])
        .arg(&log)
        .env("RUST_LOG", "warn")
        .output()?;
    let took = t0.elapsed().as_secs_f64();
    let msg = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let named = msg.contains("line 101") && msg.contains("goes back in time");
    r.observed = format!(
        "exit {:?} after {took:.1} s, warning names line 101: {named}, {}",
        out.status.code(),
        stdout.trim()
    );
    r.pass = out.status.success() && named && stdout.starts_with("replay done");
    Ok(r)
}

fn bad_waypoints(env: &Env) -> anyhow::Result<Row> {
    let mut r = row(
        "waypoint files with a waypoint inside a wall, one outside the map, a duplicated line",
        "wall and outside: load errors naming the waypoint; duplicate: a warning naming it",
    );
    let map = env.deploy("worlds/fmt-course/map.yaml");
    let run = |name: &str, body: &str| -> anyhow::Result<(Option<i32>, String)> {
        let p = env.work(name);
        std::fs::write(
            &p,
            format!("frame: map\nswitch_radius: 0.25\nwaypoints:\n{body}"),
        )?;
        let out = Command::new(env.bin("mfnav-estimator"))
            .args(["--check", "--start", "0,0,1.57", "--map"])
            .arg(&map)
            .arg("--waypoints")
            .arg(&p)
            .env("RUST_LOG", "warn")
            .output()?;
        Ok((
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        ))
    };
    // The paper course's first waypoint is at (0, 8.56) in a corridor whose
    // walls are 1 m away; x = 1.02 is in the wall.
    let (c1, m1) = run(
        "in-wall.yaml",
        "  - {x: 0.0, y: 4.0}\n  - {x: 1.02, y: 4.0}\n",
    )?;
    let (c2, m2) = run(
        "outside.yaml",
        "  - {x: 0.0, y: 4.0}\n  - {x: 900.0, y: 4.0}\n",
    )?;
    let (c3, m3) = run(
        "duplicate.yaml",
        "  - {x: 0.0, y: 4.0}\n  - {x: 0.0, y: 4.0}\n",
    )?;
    let wall = c1 == Some(1) && m1.contains("waypoint 2") && m1.contains("inside a wall");
    let outside = c2 == Some(1) && m2.contains("waypoint 2") && m2.contains("outside the map");
    let dup = c3 == Some(0) && m3.contains("waypoint 2 is within the switching radius");
    r.observed = format!("wall: {wall}, outside: {outside}, duplicate warned: {dup}");
    r.pass = wall && outside && dup;
    Ok(r)
}

fn echo_without_stack(env: &Env) -> anyhow::Result<Row> {
    let mut r = row(
        "`mfnav echo pose` with no stack running",
        "says within a second that it waits for a publisher on <namespace>/pose; SIGINT ends it cleanly",
    );
    let ns = env.namespace("echo");
    let log = env.work("echo.log");
    let mut cmd = Command::new(env.bin("mfnav"));
    cmd.args(["echo", "pose", "--namespace", &ns]);
    let options = SpawnOptions {
        stderr_to: Some(log.clone()),
        ..SpawnOptions::default()
    };
    let mut echo = ChildProcess::spawn("mfnav echo", cmd, &options)?;
    let needle = format!("waiting for a publisher on {ns}/pose");
    let t = Instant::now();
    let mut said = None;
    while t.elapsed() < Duration::from_secs(5) {
        if std::fs::read_to_string(&log).is_ok_and(|s| s.contains(&needle)) {
            said = Some(t.elapsed().as_secs_f64());
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    echo.signal(libc::SIGINT);
    let status = echo.wait_timeout(Duration::from_secs(5));
    r.observed = format!(
        "said so after {}; exit after SIGINT: {:?}",
        said.map_or("never".to_string(), |s| format!("{s:.2} s")),
        status.and_then(|s| s.code())
    );
    r.pass = said.is_some_and(|s| s < 1.0) && status.is_some_and(|s| s.success());
    if r.pass {
        return Ok(r);
    }
    if status.is_none() {
        bail!("mfnav echo did not end on SIGINT");
    }
    Ok(r)
}
