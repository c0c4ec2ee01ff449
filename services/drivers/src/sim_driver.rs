//! `mfnav-sim-driver`: the simulated robot as a sensor driver process.
//!
//! Publishes odometry, ground truth and laser scans from
//! [`mfnav_sim::Simulation`] and moves the simulated robot by the cmd_vel it
//! receives. Two clock modes:
//!
//! - `lockstep`: deterministic and as fast as the stack can go. Tick k's
//!   odometry, ground truth and scan are published, then the driver waits for
//!   the cmd_vel that answers scan k (matched through `scan_seq`) before it
//!   advances. Without an answer for `--resend-ms` the tick is published
//!   again (a consumer restarted after a crash never saw it); no answer
//!   within `--answer-timeout-ms` is an error that names the process that did
//!   not answer (no pose for the scan: the estimator; a pose but no command:
//!   the navigator).
//! - `realtime`: a wall-clock timer publishes every sensor event when its
//!   time comes (odometry at its rate, scans at theirs), moving the world
//!   with the newest command.
//!
//! The run ends when the navigator reports `finished` or `failed`, or the
//! robot collides or leaves the map, or the time limit passes; the exit code
//! is the [`RunExit`] of the run.

#![forbid(unsafe_code)]

use anyhow::{Context, bail};
use clap::{Parser, ValueEnum};
use ipc_types::{
    GroundTruth, LaserScan, NavState, NavStatus, Odometry, PoseEstimate, RunExit, VelocityCommand,
    WorldState,
};
use mfnav_config::StackFile;
use mfnav_geom::{OdomSample, Pose2, Twist};
use mfnav_plumbing::bridge::{fill_odom_msg, fill_scan_msg, pose_to_msg, twist_from_msg};
use mfnav_plumbing::{
    Answer, AnswerWait, Control, LoopEvent, Publisher, Stack, Subscriber, WaitLoop,
};
use mfnav_sim::{SimEvent, SimParams, SimStatus, Simulation, Tick, sim_seed};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Clock modes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Mode {
    /// Wait for the answer to every scan; deterministic.
    Lockstep,
    /// Paced by the wall clock.
    Realtime,
}

#[derive(Parser)]
#[command(
    version,
    about = "The simulated robot: publishes scan, odom and ground truth, obeys cmd_vel"
)]
struct Args {
    /// Namespace of the stack's services.
    #[arg(long, default_value = ipc_types::DEFAULT_NAMESPACE)]
    namespace: String,
    /// Stack configuration (TOML; the `[sim]` table is used).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The world (map_server YAML).
    #[arg(long)]
    map: PathBuf,
    /// Start pose `x,y,yaw` in the map frame.
    #[arg(long, allow_hyphen_values = true)]
    start: Pose2,
    /// Seed of the run (the simulator's generator is derived from it).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Clock mode.
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    mode: Mode,
    /// Lockstep: how long to wait for the answer to a scan.
    #[arg(long, default_value_t = 10_000)]
    answer_timeout_ms: u64,
    /// Lockstep: publish an unanswered tick again after this long.
    #[arg(long, default_value_t = 1_000)]
    resend_ms: u64,
    /// Realtime: the simulated base stops when no command came for this
    /// long, as a real base's command watchdog does (0: never).
    #[arg(long, default_value_t = 200)]
    cmd_timeout_ms: u64,
    /// Subscribers of scan and odom to wait for before the first tick.
    #[arg(long, default_value_t = 1)]
    wait_for_subscribers: usize,
    /// Stop after this much simulated time, seconds (0: no limit).
    #[arg(long, default_value_t = 0.0)]
    time_limit_s: f64,
    /// Do not publish scans (a third-party LIDAR driver publishes them).
    #[arg(long)]
    no_scan: bool,
    /// Only check the arguments and the files they name, then exit (what
    /// `mfnav up --check` runs).
    #[arg(long)]
    check: bool,
}

struct Outputs {
    odom: Publisher<Odometry>,
    truth: Publisher<GroundTruth>,
    scan: Publisher<LaserScan>,
    publish_scans: bool,
}

impl Outputs {
    /// Publishes a tick: odometry, ground truth, then the scan. Returns the
    /// scan's sequence number on the wire (what answers refer to).
    fn publish(&self, tick: &Tick, velocity: Twist) -> anyhow::Result<u64> {
        for o in &tick.odom {
            self.publish_odom(o)?;
        }
        self.publish_scan(tick, velocity)
    }

    /// Publishes one odometry sample.
    fn publish_odom(&self, o: &OdomSample) -> anyhow::Result<()> {
        self.odom.publish_with(|m| fill_odom_msg(o, m))?;
        Ok(())
    }

    /// Publishes the end of a scan period: ground truth, then the scan.
    /// Returns the scan's sequence number on the wire.
    fn publish_scan(&self, tick: &Tick, velocity: Twist) -> anyhow::Result<u64> {
        let state = match tick.status {
            SimStatus::Running => WorldState::Running,
            SimStatus::Collision => WorldState::Collision,
            SimStatus::LeftMap => WorldState::LeftMap,
        };
        let truth_seq = self.truth.publish_with(|m| {
            m.header.stamp_ns = tick.stamp_ns;
            m.pose = pose_to_msg(tick.truth);
            m.linear = velocity.linear;
            m.angular = velocity.angular;
            m.world_state = state as u32;
        })?;
        if !self.publish_scans {
            // A third-party LIDAR driver publishes one scan per tick, after
            // the tick's odometry, numbered like the ground truth of the tick.
            return Ok(truth_seq);
        }
        self.scan
            .try_publish_with(|m| fill_scan_msg(&tick.scan.view(), m))?
            .with_context(|| format!("scan of tick {}", tick.scan.seq))
    }
}

/// What the driver listens to.
struct Inputs {
    cmds: Subscriber<VelocityCommand>,
    poses: Subscriber<PoseEstimate>,
    status: Subscriber<NavStatus>,
}

/// The driver's state between wake-ups.
struct Driver<'a> {
    args: Args,
    sim: Simulation,
    outputs: Outputs,
    inputs: &'a Inputs,
    started: Option<Instant>,
    /// Period of the realtime clock's ticks.
    tick: Duration,
    /// Lockstep: the published tick awaiting its answer, and the wait.
    pending: Option<Tick>,
    wait: AnswerWait,
    estimator_answered: bool,
    cmd: Twist,
    /// Realtime: when the last command arrived.
    last_cmd_at: Option<Instant>,
    time_limit_ns: u64,
}

/// The process with these command-line arguments (the first is the
/// program name), as its binary runs it: `mfnav-sim-driver` calls it with its
/// own, `mfnav` (a multi-call binary for installed stacks) with what `mfnav
/// up` gives it.
pub fn run_from<I, T>(args: I) -> anyhow::Result<std::process::ExitCode>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    mfnav_plumbing::init_logging();
    let args = Args::parse_from(args);
    run(args)
}

fn run(args: Args) -> anyhow::Result<std::process::ExitCode> {
    let config: StackFile<SimParams> = StackFile::load_or_default(args.config.as_deref())?;
    let map = mfnav_world::load_map(&args.map)
        .with_context(|| format!("loading map {}", args.map.display()))?;
    let sim = Simulation::new(config.sim.clone(), map, args.start, sim_seed(args.seed))?;
    if args.check {
        return Ok(RunExit::Finished.into());
    }

    let stack = Stack::open(&args.namespace, "sim-driver")?;
    let outputs = Outputs {
        odom: stack.publisher()?,
        truth: stack.publisher()?,
        scan: stack.publisher()?,
        publish_scans: !args.no_scan,
    };
    let inputs = Inputs {
        cmds: stack.subscriber()?,
        poses: stack.subscriber()?,
        status: stack.subscriber()?,
    };
    let mut driver = Driver {
        wait: AnswerWait::new(
            Duration::from_millis(args.answer_timeout_ms),
            (args.resend_ms > 0).then(|| Duration::from_millis(args.resend_ms)),
        ),
        time_limit_ns: (args.time_limit_s * 1e9) as u64,
        args,
        sim,
        outputs,
        inputs: &inputs,
        started: None,
        tick: clock_tick(config.sim.odom_hz, config.sim.lidar.scan_hz),
        pending: None,
        estimator_answered: false,
        cmd: Twist::ZERO,
        last_cmd_at: None,
    };

    let mut waits = WaitLoop::new();
    // A command wakes the loop; the lockstep branch then looks for the answer.
    waits.input(inputs.cmds.listener(), None);
    let status_in = waits.input(inputs.status.listener(), None);
    // Lockstep: a slow check for the answer timeout and for peers at start-up;
    // realtime: the simulation clock, ticking at the grid of all sensor times.
    waits.timer(match driver.args.mode {
        Mode::Lockstep => Duration::from_millis(20),
        Mode::Realtime => driver.tick,
    });
    let mut end = RunExit::Finished;
    let exit = waits.try_run(|event| -> anyhow::Result<Control> {
        match driver.on_event(event == LoopEvent::Ready(status_in))? {
            Some(e) => {
                end = e;
                Ok(Control::Stop)
            }
            None => Ok(Control::Continue),
        }
    })?;
    tracing::info!(
        ?exit,
        outcome = end.as_str(),
        sim_time_s = driver.sim.clock_ns() as f64 * 1e-9,
        "sim driver stopping"
    );
    Ok(end.into())
}

impl Driver<'_> {
    /// One wake-up; `Some` ends the run with that outcome.
    fn on_event(&mut self, status_ready: bool) -> anyhow::Result<Option<RunExit>> {
        if status_ready && let Some(end) = self.navigator_ended()? {
            tracing::info!(
                outcome = end.as_str(),
                sim_time_s = self.sim.clock_ns() as f64 * 1e-9,
                "navigator ended the run"
            );
            return Ok(Some(end));
        }
        let Some(t0) = self.started else {
            self.start()?;
            return Ok(None);
        };
        match self.args.mode {
            Mode::Realtime => self.realtime(t0),
            Mode::Lockstep => self.lockstep(),
        }
    }

    /// The navigator's verdict on the run, if it gave one.
    fn navigator_ended(&self) -> anyhow::Result<Option<RunExit>> {
        let mut end = None;
        self.inputs
            .status
            .drain(|m| match NavState::from_code(m.state) {
                Some(NavState::Finished) => end = Some(RunExit::Finished),
                Some(NavState::Failed) => end = Some(RunExit::NavigatorFailed),
                _ => {}
            })?;
        Ok(end)
    }

    /// Starts the world clock once the consumers are there.
    fn start(&mut self) -> anyhow::Result<()> {
        let n = self.args.wait_for_subscribers;
        let ready = self.outputs.odom.subscriber_count() >= n
            && (self.args.no_scan || self.outputs.scan.subscriber_count() >= n);
        if !ready {
            return Ok(());
        }
        // The world clock starts half a tick before this tick: every sensor
        // time then falls mid-way between two ticks and is published at the
        // tick after it, whatever the tick's wake-up latency (up to half a
        // tick). Started at the tick itself, a sensor time fell right at a
        // tick, and the wake-up jitter published it on that tick or on the
        // next, 5 ms later, at random: scan intervals of 20, 25 and 30 ms.
        let half_tick = match self.args.mode {
            Mode::Realtime => self.tick / 2,
            Mode::Lockstep => Duration::ZERO,
        };
        let now = Instant::now();
        self.started = Some(now.checked_sub(half_tick).unwrap_or(now));
        tracing::info!(mode = ?self.args.mode, "subscribers present: starting the world clock");
        if self.args.mode == Mode::Lockstep {
            // The first tick cannot end the run: the robot has not moved.
            self.advance_and_publish()?;
        }
        Ok(())
    }

    /// Every sensor event whose time has come, odometry at its own rate,
    /// scans at theirs.
    fn realtime(&mut self, t0: Instant) -> anyhow::Result<Option<RunExit>> {
        let mut got = None;
        self.inputs.cmds.drain(|m| got = Some(twist_from_msg(m)))?;
        if let Some(cmd) = got {
            self.cmd = cmd;
            self.last_cmd_at = Some(Instant::now());
        }
        let watchdog = Duration::from_millis(self.args.cmd_timeout_ms);
        if self.args.cmd_timeout_ms > 0
            && self.cmd != Twist::ZERO
            && self.last_cmd_at.is_some_and(|t| t.elapsed() > watchdog)
        {
            tracing::warn!(timeout = ?watchdog, "no command: the base stops");
            self.cmd = Twist::ZERO;
        }
        let now_ns = t0.elapsed().as_nanos() as u64;
        while self.sim.next_event_ns() <= now_ns {
            match self.sim.step(self.cmd) {
                SimEvent::Odometry(o) => self.outputs.publish_odom(&o)?,
                SimEvent::Scan(tick) => {
                    self.outputs.publish_scan(&tick, self.sim.velocity())?;
                    if let Some(end) = end_of_run(&tick, self.time_limit_ns) {
                        return Ok(Some(end));
                    }
                }
            }
        }
        Ok(None)
    }

    /// Advances when the pending tick is answered; re-sends or gives up
    /// when it is not.
    fn lockstep(&mut self) -> anyhow::Result<Option<RunExit>> {
        let wait = &self.wait;
        let mut answered_by_estimator = false;
        self.inputs
            .poses
            .drain(|m| answered_by_estimator |= wait.awaits(m.scan_seq))?;
        self.estimator_answered |= answered_by_estimator;
        match self.wait.poll(&self.inputs.cmds, |m| m.scan_seq, |_| {})? {
            Answer::Answered(m) => {
                self.cmd = twist_from_msg(&m);
                self.advance_and_publish()
            }
            Answer::ResendDue => {
                let tick = self.pending.as_ref().expect("a tick awaits its answer");
                let seq = self.outputs.publish(tick, self.sim.velocity())?;
                self.wait.resent(seq);
                tracing::warn!(
                    scan = tick.scan.seq,
                    resends = self.wait.resends(),
                    "no answer: tick published again"
                );
                Ok(None)
            }
            Answer::TimedOut { seq, waited } => {
                let who = if self.estimator_answered {
                    "the navigator (a pose answered the scan, no cmd_vel answered the pose)"
                } else {
                    "the estimator (no pose answered the scan)"
                };
                bail!("scan {seq} was not answered within {waited:?}: {who} did not answer");
            }
            Answer::Pending | Answer::Idle => Ok(None),
        }
    }

    /// Moves the world one scan period under the current command, publishes
    /// the tick and awaits its answer; `Some` when the tick ends the run.
    fn advance_and_publish(&mut self) -> anyhow::Result<Option<RunExit>> {
        let tick = self.sim.advance(self.cmd);
        let seq = self.outputs.publish(&tick, self.sim.velocity())?;
        self.wait.sent(seq);
        self.estimator_answered = false;
        let end = end_of_run(&tick, self.time_limit_ns);
        self.pending = Some(tick);
        Ok(end)
    }
}

/// The outcome when `tick` ends the run.
fn end_of_run(tick: &Tick, time_limit_ns: u64) -> Option<RunExit> {
    match tick.status {
        SimStatus::Collision => {
            tracing::error!(truth = ?tick.truth, "the robot collided with an obstacle");
            Some(RunExit::Collision)
        }
        SimStatus::LeftMap => {
            tracing::error!(truth = ?tick.truth, "the robot left the map");
            Some(RunExit::Collision)
        }
        SimStatus::Running if time_limit_ns > 0 && tick.stamp_ns >= time_limit_ns => {
            tracing::error!("time limit of {} s reached", time_limit_ns as f64 * 1e-9);
            Some(RunExit::TimeLimit)
        }
        SimStatus::Running => None,
    }
}

/// Realtime clock tick: the greatest common divisor of the odometry and scan
/// periods (5 ms for 50 Hz and 40 Hz), so every sensor event is published on
/// time; at least 1 ms.
fn clock_tick(odom_hz: f64, scan_hz: f64) -> Duration {
    fn gcd(a: u64, b: u64) -> u64 {
        if b == 0 { a } else { gcd(b, a % b) }
    }
    let us = |hz: f64| (1e6 / hz).round() as u64;
    Duration::from_micros(gcd(us(odom_hz), us(scan_hz)).max(1000))
}
