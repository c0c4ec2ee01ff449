//! The launcher: starts the processes of a descriptor in dependency order,
//! all or nothing; supervises them (restart per policy, with the arguments
//! that let a restarted estimator resume); forwards SIGINT/SIGTERM; shuts
//! down in reverse order; reports. Every child is started so that it dies
//! with the launcher, whatever kills it, and a namespace is run by one
//! launcher at a time.

use super::managed::{Check, Managed};
use super::monitor::RunMonitor;
use super::report::{Report, RunFacts};
use super::shipped;
use anyhow::{Context, bail};
use ipc_types::{GroundTruth, NavState, NavStatus, PoseEstimate, RunExit, Topic, WaypointStates};
use mfnav_deploy::{self as descriptor, ClockMode, Descriptor};
use mfnav_plumbing::{Control, LoopEvent, LoopExit, Stack, Subscriber, WaitLoop, describe_exit};
use std::path::{Path, PathBuf};
use std::process::{ExitCode, ExitStatus};
use std::time::{Duration, Instant};

/// Arguments of `mfnav up`.
#[derive(clap::Args, Debug)]
pub struct UpArgs {
    /// Deploy descriptor: a file, or the name of a shipped one
    /// (`fmt-course-realtime`, `urg-sim`, ...). Default: deploy/fmt-course.toml
    /// of the working directory, else the shipped fmt-course (the paper's
    /// course), which an installed `mfnav` carries.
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
    /// Write the run's report as JSON here (`--report` is the old name).
    #[arg(long = "json", alias = "report", value_name = "PATH")]
    report: Option<PathBuf>,
    /// No progress lines, only the final table.
    #[arg(long)]
    quiet: bool,
    /// Only check the descriptor (files, binaries, CPUs, and every process's
    /// arguments, maps and waypoints) and exit.
    #[arg(long)]
    check: bool,
    /// Also serve a live Foxglove view of the stack (`mfnav view`) on this
    /// port (default 8765), with the descriptor's map and waypoints.
    #[arg(long, value_name = "PORT", num_args = 0..=1, default_missing_value = "8765")]
    view: Option<u16>,
    /// Also record every topic of the run into this MCAP file (`mfnav
    /// record`, with the world's map and waypoints, and the seed, mode,
    /// feedback and descriptor in its metadata).
    #[arg(long, value_name = "PATH")]
    record: Option<PathBuf>,
}

impl UpArgs {
    /// True with `--quiet`.
    pub fn quiet(&self) -> bool {
        self.quiet
    }
}

/// A descriptor with the command line's overrides, validated, and the
/// command line of every process.
struct Plan {
    path: PathBuf,
    descriptor: Descriptor,
    /// Process indices in start order.
    order: Vec<usize>,
    procs: Vec<Managed>,
}

/// Finds the descriptor: the given file; a shipped descriptor by name when
/// no such file exists; with none given, deploy/fmt-course.toml of the
/// working directory, else the shipped one. Shipped descriptors (and the
/// worlds and configuration they name) are written out by
/// [`shipped::materialise`]; the build tree is never looked at, so an
/// installed binary behaves the same wherever its sources went.
fn find_descriptor(given: Option<PathBuf>) -> anyhow::Result<PathBuf> {
    let shipped_file = |name: &str| -> anyhow::Result<Option<PathBuf>> {
        match shipped::descriptor(name) {
            Some(file) => Ok(Some(shipped::materialise()?.join(file))),
            None => Ok(None),
        }
    };
    match given {
        Some(p) if p.exists() => Ok(p),
        Some(p) => {
            let name = p.to_string_lossy();
            shipped_file(&name)?.with_context(|| {
                let names: Vec<&str> = shipped::descriptors().collect();
                format!(
                    "{}: no such file, and not a shipped descriptor ({})",
                    p.display(),
                    names.join(", ")
                )
            })
        }
        None => {
            let local = PathBuf::from("deploy/fmt-course.toml");
            if local.is_file() {
                return Ok(local);
            }
            Ok(shipped_file("fmt-course")?.expect("fmt-course is shipped"))
        }
    }
}

/// The subcommand of `mfnav` that runs one of the stack's processes
/// (hidden; `mfnav up` uses it when the process's own binary is not beside
/// `mfnav`, as after `cargo install --path clients/mfnav`).
pub const RUN_PROCESS: &str = "run-process";

/// The processes `mfnav` carries: those of the default descriptor.
pub const BUILTIN_PROCESSES: &[&str] = &[
    "mfnav-estimator",
    "mfnav-navigator",
    "mfnav-sim-driver",
    VIEW_PROCESS,
    RECORD_PROCESS,
    BRIDGE_PROCESS,
];

/// The live view, as a process of a stack (`mfnav up --view`).
const VIEW_PROCESS: &str = "mfnav-view";
/// The recorder, as a process of a stack (`mfnav up --record`).
const RECORD_PROCESS: &str = "mfnav-record";
/// The Zenoh bridge, as a process of a stack (a descriptor's
/// `binary = "mfnav-bridge"`).
const BRIDGE_PROCESS: &str = "mfnav-bridge";

/// A process that only watches the stack (the view, the recorder): it
/// subscribes to every topic the stack publishes, so it starts before the
/// publishers (and [`start_one`] waits for its subscriptions), and it never
/// ends the run.
fn observer_process(
    d: &Descriptor,
    name: &str,
    binary: &str,
    args: Vec<String>,
    restart: descriptor::RestartPolicy,
) -> descriptor::ProcessSpec {
    let mut subscribes: Vec<String> = Vec::new();
    for t in d
        .processes
        .iter()
        .flat_map(|p| p.publishes.iter())
        .chain(d.external.iter())
    {
        if !subscribes.contains(t) {
            subscribes.push(t.clone());
        }
    }
    descriptor::ProcessSpec {
        name: name.into(),
        binary: binary.into(),
        args,
        config: None,
        cpus: Vec::new(),
        restart: descriptor::Restart {
            policy: restart,
            ..Default::default()
        },
        publishes: Vec::new(),
        subscribes,
        ends_run: false,
        wake: Default::default(),
    }
}

/// `--map {map} --waypoints {waypoints}` when the descriptor has a world.
fn world_args(d: &Descriptor) -> Vec<String> {
    if d.world.is_some() {
        ["--map", "{map}", "--waypoints", "{waypoints}"]
            .map(String::from)
            .to_vec()
    } else {
        Vec::new()
    }
}

/// The process `mfnav up --view` adds: `mfnav view` on `port`; restarted
/// if it fails.
fn view_process(d: &Descriptor, port: u16) -> descriptor::ProcessSpec {
    let mut args = vec!["--port".to_string(), port.to_string()];
    args.extend(world_args(d));
    observer_process(
        d,
        "view",
        VIEW_PROCESS,
        args,
        descriptor::RestartPolicy::OnFailure,
    )
}

/// The process `mfnav up --record` adds: `mfnav record -o path`, with the
/// run's settings in the file's metadata; not restarted (a second start
/// would overwrite the file).
fn record_process(d: &Descriptor, descriptor_path: &Path, out: &Path) -> descriptor::ProcessSpec {
    let mut args = vec!["-o".to_string(), out.display().to_string()];
    args.extend(world_args(d));
    for (k, v) in [
        ("descriptor", descriptor_path.display().to_string()),
        ("seed", "{seed}".to_string()),
        ("mode", "{mode}".to_string()),
        ("feedback", "{feedback}".to_string()),
        ("mfnav", env!("CARGO_PKG_VERSION").to_string()),
    ] {
        args.push("--meta".into());
        args.push(format!("{k}={v}"));
    }
    observer_process(
        d,
        "recorder",
        RECORD_PROCESS,
        args,
        descriptor::RestartPolicy::Never,
    )
}

/// Runs built-in process `name` with `args` (its own arguments, without
/// the program name).
pub fn run_builtin(name: &str, args: Vec<std::ffi::OsString>) -> anyhow::Result<ExitCode> {
    let argv = std::iter::once(std::ffi::OsString::from(name)).chain(args);
    match name {
        "mfnav-estimator" => mfnav_estimator::run_from(argv),
        "mfnav-navigator" => mfnav_navigator::run_from(argv),
        "mfnav-sim-driver" => mfnav_drivers::sim_driver::run_from(argv),
        VIEW_PROCESS => mfnav_view::run_from(argv),
        RECORD_PROCESS => mfnav_recorder::run_from(argv),
        BRIDGE_PROCESS => mfnav_bridge::run_from(argv),
        other => anyhow::bail!(
            "{other}: not a process mfnav carries ({})",
            BUILTIN_PROCESSES.join(", ")
        ),
    }
}

impl Plan {
    fn new(args: &UpArgs) -> anyhow::Result<Self> {
        let path = find_descriptor(args.descriptor.clone())?;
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
        if let Some(port) = args.view {
            d.processes.push(view_process(&d, port));
        }
        if let Some(out) = &args.record {
            d.processes.push(record_process(&d, &path, out));
        }
        let exe = std::env::current_exe()?;
        let programs = descriptor::Programs {
            bin_dir: &bin_dir,
            multi_call: Some(descriptor::MultiCall {
                exe: &exe,
                subcommand: RUN_PROCESS,
                processes: BUILTIN_PROCESSES,
            }),
        };
        let problems = descriptor::validate_with(&d, &base, &programs);
        if !problems.is_empty() {
            return Err(descriptor::DescriptorError::Invalid {
                path: path.display().to_string(),
                problems,
            }
            .into());
        }
        let procs = d
            .processes
            .iter()
            .map(|p| {
                Managed::new(
                    p.clone(),
                    descriptor::command_line_with(&d, p, &base, &programs),
                    args.quiet,
                )
            })
            .collect();
        Ok(Self {
            order: descriptor::start_order(&d),
            path,
            descriptor: d,
            procs,
        })
    }

    /// Runs every process with `--check` (it parses its arguments and loads
    /// its files, then exits); every failure is reported.
    fn check_processes(&self) -> anyhow::Result<()> {
        let mut problems = Vec::new();
        for m in &self.procs {
            let out = std::process::Command::new(&m.command[0])
                .args(&m.command[1..])
                .arg("--check")
                .env("RUST_LOG", "error")
                .output()
                .with_context(|| format!("cannot run {} ({})", m.spec.name, m.command[0]))?;
            if !out.status.success() {
                let stderr = String::from_utf8_lossy(&out.stderr);
                problems.push(format!(
                    "process {:?}: {}: {}",
                    m.spec.name,
                    describe_exit(out.status),
                    stderr.trim()
                ));
            }
        }
        if problems.is_empty() {
            Ok(())
        } else {
            Err(descriptor::DescriptorError::Invalid {
                path: self.path.display().to_string(),
                problems,
            }
            .into())
        }
    }
}

/// The topics the launcher watches.
struct Observer {
    truths: Subscriber<GroundTruth>,
    poses: Subscriber<PoseEstimate>,
    waypoints: Subscriber<WaypointStates>,
    status: Subscriber<NavStatus>,
}

impl Observer {
    fn open(stack: &Stack) -> anyhow::Result<Self> {
        Ok(Self {
            truths: stack.subscriber()?,
            poses: stack.subscriber()?,
            waypoints: stack.subscriber()?,
            status: stack.subscriber()?,
        })
    }

    /// Everything queued, in the order the estimator publishes it
    /// (waypoints before the pose of a cycle).
    fn drain(&self, monitor: &mut RunMonitor) -> anyhow::Result<()> {
        self.truths.drain(|m| monitor.on_truth(m))?;
        self.waypoints.drain(|m| monitor.on_waypoints(m))?;
        self.poses.drain(|m| monitor.on_pose(m))?;
        self.truths.drain(|m| monitor.on_truth(m))?;
        self.status.drain(|m| monitor.on_status(m))?;
        Ok(())
    }
}

/// Runs `mfnav up`.
pub fn run(args: UpArgs) -> anyhow::Result<ExitCode> {
    // The report's path is checked before the stack starts; `-` is stdout.
    mfnav_output::check_all([&args.report])?;
    let mut plan = Plan::new(&args)?;
    if args.check {
        plan.check_processes()?;
        println!("{}: valid", plan.path.display());
        return Ok(ExitCode::SUCCESS);
    }
    let ns = plan.descriptor.namespace.clone();
    // Joining the stack first removes what dead nodes of an earlier run
    // left; a live launcher in the namespace refuses this one.
    let stack = Stack::open_exclusive(&ns, "mfnav-up")?;
    refuse_running_stack(&stack, &plan)?;
    let observer = Observer::open(&stack)?;
    let started_at = Instant::now();
    let mut monitor = RunMonitor::default();

    let (finished, reason) = match start_all(&mut plan, &stack) {
        Err(failure) => (false, failure),
        Ok(()) => supervise(&mut plan, &observer, &mut monitor, args.quiet),
    };
    // Shut down in reverse start order.
    for &i in plan.order.iter().rev() {
        plan.procs[i].stop(Duration::from_secs(5));
    }
    // Whatever is still queued (the last cycle) counts.
    if let Err(e) = observer.drain(&mut monitor) {
        tracing::warn!("reading the last samples: {e:#}");
    }
    let report = Report::new(RunFacts {
        descriptor: plan.path.display().to_string(),
        namespace: ns,
        mode: plan.descriptor.clock.as_str(),
        feedback: plan.descriptor.feedback,
        seed: plan.descriptor.seed,
        finished,
        reason,
        wall_time_s: started_at.elapsed().as_secs_f64(),
        restarts: plan
            .procs
            .iter()
            .map(|m| (m.spec.name.clone(), m.restarts))
            .collect(),
        monitor: &monitor,
    });
    // With the JSON report on stdout, the table goes to stderr.
    if args.report.as_ref().is_some_and(|p| p.as_os_str() == "-") {
        eprint!("{}", report.table());
    } else {
        print!("{}", report.table());
    }
    if let Some(p) = &args.report {
        mfnav_output::Output::new(p).write(serde_json::to_string_pretty(&report)? + "\n")?;
    }
    if report.finished {
        return Ok(ExitCode::SUCCESS);
    }
    if report.reason.starts_with("process_failed") || report.reason.starts_with("start-up") {
        bail!("the run did not finish: {}", report.reason);
    }
    eprintln!("the run did not finish: {}", report.reason);
    Ok(ExitCode::from(1))
}

/// A stack started by hand (or by a launcher of another user) already
/// publishes what this descriptor's processes would: refuse to start a
/// second one beside it.
fn refuse_running_stack(stack: &Stack, plan: &Plan) -> anyhow::Result<()> {
    for p in &plan.descriptor.processes {
        for t in &p.publishes {
            let topic = Topic::parse(t).with_context(|| format!("unknown topic {t}"))?;
            let n = publisher_count(stack, topic)?;
            if n > 0 {
                bail!(
                    "namespace {:?} already has {n} publisher(s) of {t}, which {} would publish: \
                     another stack runs there; stop it or use another --namespace",
                    plan.descriptor.namespace,
                    p.name
                );
            }
        }
    }
    Ok(())
}

/// A subscriber held open to count a topic's subscribers.
struct SubscriberProbe {
    count: Box<dyn Fn() -> usize>,
}

impl SubscriberProbe {
    fn open(stack: &Stack, topic: Topic) -> anyhow::Result<Self> {
        Ok(ipc_types::with_message_type!(topic, M => {
            let sub = stack.subscriber::<M>()?;
            Self { count: Box::new(move || sub.subscriber_count()) }
        }))
    }

    fn count(&self) -> usize {
        (self.count)()
    }
}

fn publisher_count(stack: &Stack, topic: Topic) -> anyhow::Result<usize> {
    Ok(ipc_types::with_message_type!(topic, M => stack.subscriber::<M>()?.publisher_count()))
}

/// Starts every process in order, each after the previous one's services
/// are up. On any failure, what was started is stopped and the failure is
/// returned.
fn start_all(plan: &mut Plan, stack: &Stack) -> Result<(), String> {
    let order = plan.order.clone();
    for (k, &i) in order.iter().enumerate() {
        let result = start_one(&mut plan.procs[i], stack);
        if let Err(e) = result {
            for &j in order[..=k].iter().rev() {
                plan.procs[j].stop(Duration::from_secs(5));
            }
            return Err(format!("start-up failed, nothing left running: {e:#}"));
        }
    }
    Ok(())
}

/// Starts one process and waits (bounded) for its services, watching that
/// it stays alive.
fn start_one(m: &mut Managed, stack: &Stack) -> anyhow::Result<()> {
    // A process that only watches (publishes nothing) is up once it has
    // subscribed to all it subscribes to: counted on probes opened before
    // it starts, so the count it adds is its own.
    let mut probes = Vec::new();
    if m.spec.publishes.is_empty() {
        for t in &m.spec.subscribes {
            let topic = Topic::parse(t).with_context(|| format!("unknown topic {t}"))?;
            let probe = SubscriberProbe::open(stack, topic)?;
            let before = probe.count();
            probes.push((probe, before));
        }
    }
    let pid = m.spawn(&[])?;
    tracing::info!(process = %m.spec.name, pid, "started");
    if m.spec.ends_run {
        return Ok(());
    }
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let mut all = probes.iter().all(|(p, before)| p.count() > *before);
        for t in &m.spec.publishes {
            let topic = Topic::parse(t).with_context(|| format!("unknown topic {t}"))?;
            all &= publisher_count(stack, topic)? > 0;
        }
        if all {
            return Ok(());
        }
        if let Some(s) = m.exited() {
            bail!("{} {} during start-up", m.spec.name, describe_exit(s));
        }
        if Instant::now() > deadline {
            bail!(
                "{} did not open its services (or subscriptions) within 30 s",
                m.spec.name
            );
        }
        // The launcher, not a stack process, polls here: start-up only.
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Watches the stack until the run ends; returns (finished, reason).
fn supervise(
    plan: &mut Plan,
    observer: &Observer,
    monitor: &mut RunMonitor,
    quiet: bool,
) -> (bool, String) {
    let mut waits = WaitLoop::new();
    for l in [
        observer.truths.listener(),
        observer.poses.listener(),
        observer.waypoints.listener(),
        observer.status.listener(),
    ] {
        waits.input(l, None);
    }
    let tick = waits.timer(Duration::from_millis(50));
    let mut progress = Progress::new(quiet);
    let mut outcome: Option<(bool, String)> = None;
    let exit = waits.run(|event| {
        if let Err(e) = observer.drain(monitor) {
            outcome = Some((false, format!("observing the stack failed: {e:#}")));
            return Control::Stop;
        }
        if event != LoopEvent::Timer(tick) {
            return Control::Continue;
        }
        for m in plan.procs.iter_mut() {
            match m.check(monitor) {
                Ok(Check::Fine | Check::Restarted) => {}
                Ok(Check::Ended(status, why)) => {
                    outcome = Some(run_outcome(&m.spec.name, status, why));
                    return Control::Stop;
                }
                Err(e) => {
                    outcome = Some((false, format!("process_failed: {e:#}")));
                    return Control::Stop;
                }
            }
        }
        progress.print(monitor);
        Control::Continue
    });
    match exit {
        Ok(LoopExit::Interrupted | LoopExit::Terminated) => (false, "interrupted".to_string()),
        Ok(LoopExit::Stopped) => outcome.unwrap_or((false, "unknown".to_string())),
        Err(e) => (false, format!("launcher wait loop: {e}")),
    }
}

/// The run's outcome from the exit of the process that ended it.
fn run_outcome(
    name: &str,
    status: ExitStatus,
    why_not_restarted: Option<String>,
) -> (bool, String) {
    if let Some(why) = why_not_restarted {
        return (
            false,
            format!("process_failed: {name} {}; {why}", describe_exit(status)),
        );
    }
    match status.code().and_then(RunExit::from_code) {
        Some(RunExit::Finished) => (true, RunExit::Finished.as_str().to_string()),
        Some(e @ (RunExit::Collision | RunExit::NavigatorFailed | RunExit::TimeLimit)) => {
            (false, e.as_str().to_string())
        }
        _ => (
            false,
            format!("process_failed: {name} {}", describe_exit(status)),
        ),
    }
}

/// The once-a-second progress line.
struct Progress {
    quiet: bool,
    last: Instant,
    last_ticks: u64,
}

impl Progress {
    fn new(quiet: bool) -> Self {
        Self {
            quiet,
            last: Instant::now(),
            last_ticks: 0,
        }
    }

    fn print(&mut self, monitor: &RunMonitor) {
        if self.quiet || self.last.elapsed() < Duration::from_secs(1) {
            return;
        }
        let dt = self.last.elapsed().as_secs_f64();
        let rate = (monitor.ticks - self.last_ticks) as f64 / dt;
        self.last_ticks = monitor.ticks;
        self.last = Instant::now();
        let dist = monitor
            .status
            .map(|s| s.distance_to_waypoint)
            .unwrap_or(f64::NAN);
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
            monitor
                .pose_error()
                .map_or("-".to_string(), |e| format!("{e:.2} m")),
            rate
        );
    }
}
