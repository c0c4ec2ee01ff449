//! The launcher: starts the processes of a descriptor in dependency order,
//! waits for each one's services, supervises them (restart per policy),
//! forwards SIGINT/SIGTERM, shuts down in reverse order, and reports.

use super::descriptor::{self, ClockMode, Descriptor, ProcessSpec, RestartPolicy};
use super::monitor::RunMonitor;
use anyhow::{Context, bail};
use ipc_types::{GroundTruth, NavState, NavStatus, PoseEstimate, Topic, WaypointStates};
use mfnav_plumbing::{Control, LoopEvent, LoopExit, Stack, WaitLoop};
use serde::Serialize;
use std::collections::BTreeMap;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, ExitStatus};
use std::time::{Duration, Instant};

/// Arguments of `mfnav up`.
#[derive(clap::Args, Debug)]
pub struct UpArgs {
    /// Deploy descriptor (default: deploy/fmt-course.toml, the paper's course).
    descriptor: Option<PathBuf>,
    /// Mutual feedback on or off (overrides the descriptor).
    #[arg(long, value_parser = ["on", "off"])]
    feedback: Option<String>,
    /// Seed of the run (overrides the descriptor).
    #[arg(long)]
    seed: Option<u64>,
    /// Clock mode (overrides the descriptor).
    #[arg(long, value_enum)]
    mode: Option<ClockMode>,
    /// Namespace (overrides the descriptor), so stacks can run side by side.
    #[arg(long)]
    namespace: Option<String>,
    /// Write the run's report as JSON here.
    #[arg(long)]
    report: Option<PathBuf>,
    /// No progress lines, only the final table.
    #[arg(long)]
    quiet: bool,
    /// Only validate the descriptor and exit.
    #[arg(long)]
    check: bool,
}

impl UpArgs {
    /// True with `--quiet`.
    pub fn quiet(&self) -> bool {
        self.quiet
    }
}

/// The run's report (`--report`).
#[derive(Debug, Serialize)]
pub struct Report {
    /// The descriptor that was run.
    pub descriptor: String,
    /// The namespace.
    pub namespace: String,
    /// lockstep or realtime.
    pub mode: &'static str,
    /// Mutual feedback on?
    pub feedback: bool,
    /// The seed.
    pub seed: u64,
    /// True when the last waypoint was reached.
    pub finished: bool,
    /// Why the run ended: finished, collision, failed, time_limit,
    /// interrupted, or `process_failed: <name> ...`.
    pub reason: String,
    /// Waypoints reached.
    pub waypoints_reached: usize,
    /// Waypoints of the course.
    pub waypoint_count: u32,
    /// Simulated (or log) time at the end, seconds.
    pub sim_time_s: f64,
    /// Wall-clock time of the run, seconds.
    pub wall_time_s: f64,
    /// Errors at each reached waypoint (where ground truth is known).
    pub waypoints: Vec<super::monitor::WaypointError>,
    /// Mean localisation error over the reached waypoints, metres.
    pub loc_error_mean_m: Option<f64>,
    /// Mean waypoint error over the reached waypoints, metres.
    pub wp_error_mean_m: Option<f64>,
    /// The last true pose `[x, y, yaw]`, where known.
    pub final_truth: Option<[f64; 3]>,
    /// The last believed pose `[x, y, yaw]`.
    pub final_believed: Option<[f64; 3]>,
    /// Restarts per process.
    pub restarts: BTreeMap<String, u32>,
}

/// A running (or restarting) process of the stack.
struct Managed {
    spec: ProcessSpec,
    quiet: bool,
    command: Vec<String>,
    child: Option<Child>,
    restarts: u32,
    restart_at: Option<Instant>,
    exit: Option<ExitStatus>,
}

fn describe_exit(s: ExitStatus) -> String {
    match (s.code(), s.signal()) {
        (Some(c), _) => format!("exited with code {c}"),
        (None, Some(sig)) => format!("was killed by signal {sig}"),
        _ => "ended".to_string(),
    }
}

fn spawn(m: &Managed) -> anyhow::Result<Child> {
    let mut cmd = Command::new(&m.command[0]);
    cmd.args(&m.command[1..]);
    if m.quiet && std::env::var_os("RUST_LOG").is_none() {
        cmd.env("RUST_LOG", "warn");
    }
    let cpus = m.spec.cpus.clone();
    if !cpus.is_empty() {
        // SAFETY: only async-signal-safe calls between fork and exec.
        unsafe {
            cmd.pre_exec(move || {
                let mut set: libc::cpu_set_t = std::mem::zeroed();
                for &c in &cpus {
                    libc::CPU_SET(c, &mut set);
                }
                if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
    }
    cmd.spawn()
        .with_context(|| format!("cannot start {} ({})", m.spec.name, m.command[0]))
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: kill(2) on our own child.
    unsafe {
        libc::kill(child.id() as libc::pid_t, sig);
    }
}

/// Finds the descriptor: the given path, else deploy/fmt-course.toml from the
/// working directory or from the repository the binary was built in.
fn find_descriptor(given: Option<PathBuf>) -> anyhow::Result<PathBuf> {
    if let Some(p) = given {
        return Ok(p);
    }
    let candidates = [
        PathBuf::from("deploy/fmt-course.toml"),
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../deploy/fmt-course.toml"),
    ];
    candidates.into_iter().find(|p| p.is_file()).context(
        "no descriptor given and deploy/fmt-course.toml not found; pass one: mfnav up DESCRIPTOR",
    )
}

fn substitute(arg: &str, d: &Descriptor, base: &Path, ns: &str) -> String {
    let mut s = arg.to_string();
    if let Some(w) = &d.world {
        s = s
            .replace("{map}", &base.join(&w.map).display().to_string())
            .replace(
                "{waypoints}",
                &base.join(&w.waypoints).display().to_string(),
            )
            .replace(
                "{start}",
                &format!("{},{},{}", w.start[0], w.start[1], w.start[2]),
            );
    }
    s.replace("{seed}", &d.seed.to_string())
        .replace("{feedback}", if d.feedback { "on" } else { "off" })
        .replace("{mode}", d.clock.as_str())
        .replace("{namespace}", ns)
}

/// True when every topic in `topics` has at least one publisher.
fn topics_published(stack: &Stack, topics: &[String]) -> anyhow::Result<bool> {
    for t in topics {
        let topic = Topic::parse(t).with_context(|| format!("unknown topic {t}"))?;
        if publisher_count(stack, topic)? == 0 {
            return Ok(false);
        }
    }
    Ok(true)
}

fn publisher_count(stack: &Stack, topic: Topic) -> anyhow::Result<usize> {
    use ipc_types::*;
    Ok(match topic {
        Topic::Scan => stack.subscriber::<LaserScan>()?.publisher_count(),
        Topic::Odom => stack.subscriber::<Odometry>()?.publisher_count(),
        Topic::Gnss => stack.subscriber::<GnssFix>()?.publisher_count(),
        Topic::Pose => stack.subscriber::<PoseEstimate>()?.publisher_count(),
        Topic::Waypoints => stack.subscriber::<WaypointStates>()?.publisher_count(),
        Topic::Particles => stack.subscriber::<ParticleCloud>()?.publisher_count(),
        Topic::CmdVel => stack.subscriber::<VelocityCommand>()?.publisher_count(),
        Topic::NavStatus => stack.subscriber::<NavStatus>()?.publisher_count(),
        Topic::GroundTruth => stack.subscriber::<GroundTruth>()?.publisher_count(),
    })
}

/// Arguments that let a restarted estimator continue where its predecessor
/// was: the last pose and active waypoint the launcher observed. Earlier
/// resume arguments are replaced.
fn resume_args(m: &mut Managed, monitor: &RunMonitor) -> Vec<String> {
    if let Some(i) = m.command.iter().position(|a| a == "--resume-pose") {
        m.command.truncate(i);
    }
    match (
        m.spec.publishes.iter().any(|t| t == "pose"),
        monitor.believed,
    ) {
        (true, Some(p)) => vec![
            "--resume-pose".into(),
            format!("{},{},{}", p.x, p.y, p.yaw),
            "--resume-waypoint".into(),
            monitor.active().to_string(),
        ],
        _ => Vec::new(),
    }
}

/// Runs `mfnav up`.
pub fn run(args: UpArgs) -> anyhow::Result<ExitCode> {
    let path = find_descriptor(args.descriptor)?;
    let mut d = descriptor::load(&path)?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let bin_dir = std::env::current_exe()?
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    if let Some(f) = &args.feedback {
        d.feedback = f == "on";
    }
    if let Some(s) = args.seed {
        d.seed = s;
    }
    if let Some(m) = args.mode {
        d.clock = m;
    }
    if let Some(ns) = &args.namespace {
        d.namespace = ns.clone();
    }
    let problems = descriptor::validate(&d, &base, &bin_dir);
    if !problems.is_empty() {
        return Err(descriptor::DescriptorError::Invalid {
            path: path.display().to_string(),
            problems,
        }
        .into());
    }
    if args.check {
        println!("{}: valid", path.display());
        return Ok(ExitCode::SUCCESS);
    }
    let ns = d.namespace.clone();

    // Joining the stack first removes what dead nodes of an earlier run left.
    let stack = Stack::open(&ns, "launcher")?;
    let truths = stack.subscriber::<GroundTruth>()?;
    let poses = stack.subscriber::<PoseEstimate>()?;
    let wps = stack.subscriber::<WaypointStates>()?;
    let status = stack.subscriber::<NavStatus>()?;

    let mut procs: Vec<Managed> = d
        .processes
        .iter()
        .map(|p| {
            let binary = descriptor::resolve_binary(&p.binary, &bin_dir).expect("validated");
            let mut command = vec![
                binary.display().to_string(),
                "--namespace".into(),
                ns.clone(),
            ];
            if let Some(c) = &p.config {
                command.push("--config".into());
                command.push(base.join(c).display().to_string());
            }
            command.extend(p.args.iter().map(|a| substitute(a, &d, &base, &ns)));
            Managed {
                spec: p.clone(),
                quiet: args.quiet,
                command,
                child: None,
                restarts: 0,
                restart_at: None,
                exit: None,
            }
        })
        .collect();
    let order = descriptor::start_order(&d);
    let started_at = Instant::now();

    let mut failure: Option<String> = None;
    for &i in &order {
        let child = spawn(&procs[i])?;
        tracing::info!(process = %procs[i].spec.name, pid = child.id(), "started");
        procs[i].child = Some(child);
        if procs[i].spec.ends_run {
            continue;
        }
        // Wait for its services (bounded), watching that it stays alive.
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            if topics_published(&stack, &procs[i].spec.publishes)? {
                break;
            }
            if let Some(s) = procs[i]
                .child
                .as_mut()
                .and_then(|c| c.try_wait().ok().flatten())
            {
                failure = Some(format!(
                    "{} {} during start-up",
                    procs[i].spec.name,
                    describe_exit(s)
                ));
                break;
            }
            if Instant::now() > deadline {
                failure = Some(format!(
                    "{} did not open its services within 30 s",
                    procs[i].spec.name
                ));
                break;
            }
            // The launcher, not a stack process, polls here: start-up only.
            std::thread::sleep(Duration::from_millis(5));
        }
        if failure.is_some() {
            break;
        }
    }

    let mut monitor = RunMonitor::default();
    let mut outcome: Option<(bool, String)> = None;
    let mut last_progress = Instant::now();
    let mut last_ticks = 0u64;
    if failure.is_none() {
        let mut waits = WaitLoop::new();
        let truth_in = waits.input(truths.listener(), None);
        let pose_in = waits.input(poses.listener(), None);
        let wp_in = waits.input(wps.listener(), None);
        let status_in = waits.input(status.listener(), None);
        let tick = waits.timer(Duration::from_millis(50));
        let exit = waits.run(|event| {
            let drained: anyhow::Result<()> = (|| {
                match event {
                    LoopEvent::Ready(i) if i == truth_in => {
                        truths.drain(|m| monitor.on_truth(m))?;
                    }
                    LoopEvent::Ready(i) if i == wp_in || i == pose_in => {
                        // Waypoints are published before the pose of a cycle.
                        wps.drain(|m| monitor.on_waypoints(m))?;
                        poses.drain(|m| monitor.on_pose(m))?;
                        truths.drain(|m| monitor.on_truth(m))?;
                    }
                    LoopEvent::Ready(i) if i == status_in => {
                        status.drain(|m| monitor.on_status(m))?;
                    }
                    _ => {}
                }
                Ok(())
            })();
            if let Err(e) = drained {
                failure = Some(format!("observing the stack failed: {e}"));
                return Control::Stop;
            }
            if event != LoopEvent::Timer(tick) {
                return Control::Continue;
            }
            // Supervision.
            for m in procs.iter_mut() {
                if let Some(at) = m.restart_at {
                    if Instant::now() >= at {
                        m.restart_at = None;
                        let resume = resume_args(m, &monitor);
                        m.command.extend(resume);
                        match spawn(m) {
                            Ok(c) => {
                                tracing::warn!(process = %m.spec.name, pid = c.id(), restart = m.restarts, "restarted");
                                m.child = Some(c);
                            }
                            Err(e) => {
                                failure = Some(format!("{e:#}"));
                                return Control::Stop;
                            }
                        }
                    }
                    continue;
                }
                let Some(child) = m.child.as_mut() else { continue };
                let Ok(Some(s)) = child.try_wait() else { continue };
                m.child = None;
                m.exit = Some(s);
                if m.spec.ends_run {
                    outcome = Some(match s.code() {
                        Some(0) => (true, "finished".to_string()),
                        Some(3) => (false, "collision".to_string()),
                        Some(4) => (false, "failed".to_string()),
                        Some(5) => (false, "time_limit".to_string()),
                        _ => (false, format!("process_failed: {} {}", m.spec.name, describe_exit(s))),
                    });
                    return Control::Stop;
                }
                let crashed = !s.success();
                if crashed && m.spec.restart.policy == RestartPolicy::OnFailure && m.restarts < m.spec.restart.max_restarts {
                    let backoff = m.spec.restart.backoff_ms.saturating_mul(1 << m.restarts.min(10));
                    m.restarts += 1;
                    tracing::warn!(
                        process = %m.spec.name,
                        "{}; restarting in {backoff} ms ({} of {})",
                        describe_exit(s),
                        m.restarts,
                        m.spec.restart.max_restarts
                    );
                    m.restart_at = Some(Instant::now() + Duration::from_millis(backoff));
                } else {
                    let why = if crashed && m.spec.restart.policy == RestartPolicy::OnFailure {
                        format!("gave up after {} restarts", m.restarts)
                    } else {
                        "restart policy: never".to_string()
                    };
                    tracing::error!(process = %m.spec.name, "{}; {why}", describe_exit(s));
                    outcome = Some((false, format!("process_failed: {} {}; {why}", m.spec.name, describe_exit(s))));
                    return Control::Stop;
                }
            }
            if !args.quiet && last_progress.elapsed() >= Duration::from_secs(1) {
                let dt = last_progress.elapsed().as_secs_f64();
                let rate = (monitor.ticks - last_ticks) as f64 / dt;
                last_ticks = monitor.ticks;
                last_progress = Instant::now();
                let dist = monitor.status.map(|s| s.distance_to_waypoint).unwrap_or(f64::NAN);
                let state = monitor
                    .status
                    .and_then(|s| NavState::from_code(s.state))
                    .map(|s| format!("{s:?}"))
                    .unwrap_or_else(|| "-".into());
                eprintln!(
                    "[{:>6.1} s sim] waypoint {}/{} {:<8} distance {:>5.2} m  pose error {}  {:>6.0} ticks/s",
                    monitor.sim_time_ns as f64 * 1e-9,
                    (monitor.active() + 1).min(monitor.waypoint_count.max(1)),
                    monitor.waypoint_count,
                    state,
                    dist,
                    monitor.pose_error().map_or("-".to_string(), |e| format!("{e:.2} m")),
                    rate
                );
            }
            Control::Continue
        });
        match exit {
            Ok(LoopExit::Interrupted) | Ok(LoopExit::Terminated) => {
                outcome = Some((false, "interrupted".to_string()));
            }
            Ok(LoopExit::Stopped) => {}
            Err(e) => failure = Some(format!("launcher wait loop: {e}")),
        }
        // Whatever is still queued (the last cycle) counts.
        let _ = wps.drain(|m| monitor.on_waypoints(m));
        let _ = poses.drain(|m| monitor.on_pose(m));
        let _ = truths.drain(|m| monitor.on_truth(m));
    }

    // Shut down in reverse start order.
    for &i in order.iter().rev() {
        let m = &mut procs[i];
        if let Some(mut child) = m.child.take() {
            signal(&child, libc::SIGTERM);
            let end = Instant::now() + Duration::from_secs(5);
            let status = loop {
                if let Ok(Some(s)) = child.try_wait() {
                    break Some(s);
                }
                if Instant::now() > end {
                    tracing::warn!(process = %m.spec.name, "ignored SIGTERM for 5 s; killing it");
                    signal(&child, libc::SIGKILL);
                    break child.wait().ok();
                }
                std::thread::sleep(Duration::from_millis(5));
            };
            if let Some(s) = status
                && !s.success()
            {
                tracing::warn!(process = %m.spec.name, "{} on shutdown", describe_exit(s));
            }
        }
    }
    drop((truths, poses, wps, status));

    let (finished, reason) = match (failure, outcome) {
        (Some(f), _) => (false, f),
        (None, Some(o)) => o,
        (None, None) => (false, "unknown".to_string()),
    };
    let mean = |f: fn(&super::monitor::WaypointError) -> f64| {
        (!monitor.reached.is_empty())
            .then(|| monitor.reached.iter().map(f).sum::<f64>() / monitor.reached.len() as f64)
    };
    let report = Report {
        descriptor: path.display().to_string(),
        namespace: ns,
        mode: d.clock.as_str(),
        feedback: d.feedback,
        seed: d.seed,
        finished,
        reason,
        waypoints_reached: monitor.reached.len(),
        waypoint_count: monitor.waypoint_count,
        sim_time_s: monitor.sim_time_ns as f64 * 1e-9,
        wall_time_s: started_at.elapsed().as_secs_f64(),
        loc_error_mean_m: mean(|w| w.loc_error_m),
        wp_error_mean_m: mean(|w| w.wp_error_m),
        waypoints: monitor.reached.clone(),
        final_truth: monitor.truth.map(|p| [p.x, p.y, p.yaw]),
        final_believed: monitor.believed.map(|p| [p.x, p.y, p.yaw]),
        restarts: procs
            .iter()
            .map(|m| (m.spec.name.clone(), m.restarts))
            .collect(),
    };
    print_table(&report);
    if let Some(p) = &args.report {
        std::fs::write(p, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("writing the report {}", p.display()))?;
    }
    if report.finished {
        Ok(ExitCode::SUCCESS)
    } else {
        if report.reason.starts_with("process_failed") || report.reason == "unknown" {
            bail!("the run did not finish: {}", report.reason);
        }
        eprintln!("the run did not finish: {}", report.reason);
        Ok(ExitCode::from(1))
    }
}

fn print_table(r: &Report) {
    println!(
        "\n{} ({} mode, feedback {}, seed {}): {} — {} of {} waypoints, {:.1} s simulated in {:.1} s",
        r.descriptor,
        r.mode,
        if r.feedback { "on" } else { "off" },
        r.seed,
        r.reason,
        r.waypoints_reached,
        r.waypoint_count,
        r.sim_time_s,
        r.wall_time_s
    );
    if r.waypoints.is_empty() {
        return;
    }
    println!("  waypoint   sim time   localisation error   waypoint error");
    for w in &r.waypoints {
        println!(
            "  {:>8}   {:>7.1} s   {:>16.3} m   {:>12.3} m",
            w.index, w.sim_time_s, w.loc_error_m, w.wp_error_m
        );
    }
    if let (Some(l), Some(w)) = (r.loc_error_mean_m, r.wp_error_mean_m) {
        println!(
            "  {:>8}   {:>9}   {:>16.3} m   {:>12.3} m",
            "mean", "", l, w
        );
    }
}
