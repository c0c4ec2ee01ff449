//! `mfnav-sim-driver`: the simulated robot as a sensor driver process.
//!
//! Publishes odometry, ground truth and laser scans from
//! [`mfnav_sim::Simulation`] and moves the simulated robot by the cmd_vel it
//! receives. Two clock modes:
//!
//! - `lockstep`: deterministic and as fast as the stack can go. Tick k's
//!   odometry, ground truth and scan are published, then the driver waits for
//!   the cmd_vel that answers scan k (matched through `scan_seq`) before it
//!   advances. No answer within `--answer-timeout-ms` is an error that names
//!   the process that did not answer (no pose for the scan: the estimator;
//!   a pose but no command: the navigator).
//! - `realtime`: a wall-clock timer publishes every sensor event when its
//!   time comes (odometry at its rate, scans at theirs), moving the world
//!   with the newest command.
//!
//! The run ends when the navigator reports `finished` (exit 0) or `failed`
//! (exit 4), or the robot collides or leaves the map (exit 3).

use anyhow::{Context, bail};
use clap::{Parser, ValueEnum};
use ipc_types::{
    GroundTruth, LaserScan, NavState, NavStatus, Odometry, PoseEstimate, VelocityCommand,
    WorldState,
};
use mfnav_geom::{OdomSample, Pose2, Twist};
use mfnav_plumbing::bridge::{fill_odom_msg, fill_scan_msg, pose_to_msg, twist_from_msg};
use mfnav_plumbing::{Control, LoopEvent, Publisher, Stack, WaitLoop};
use mfnav_sim::{SimEvent, SimStatus, Simulation, Tick};
use mfnav_trial::{StackConfig, load_toml};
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
#[command(about = "The simulated robot: publishes scan, odom and ground truth, obeys cmd_vel")]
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
    #[arg(long)]
    start: Pose2,
    /// Seed of the trial (the simulator's generator is derived from it).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Clock mode.
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    mode: Mode,
    /// Lockstep: how long to wait for the answer to a scan.
    #[arg(long, default_value_t = 10_000)]
    answer_timeout_ms: u64,
    /// Subscribers of scan and odom to wait for before the first tick.
    #[arg(long, default_value_t = 1)]
    wait_for_subscribers: usize,
    /// Stop after this much simulated time, seconds (0: no limit).
    #[arg(long, default_value_t = 0.0)]
    time_limit_s: f64,
    /// Do not publish scans (a third-party LIDAR driver publishes them).
    #[arg(long)]
    no_scan: bool,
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
        let mut fill_error = None;
        let seq = self.scan.publish_with(|m| {
            if let Err(e) = fill_scan_msg(&tick.scan, m) {
                fill_error = Some(e);
            }
        })?;
        if let Some(e) = fill_error {
            bail!("scan of tick {}: {e}", tick.scan.seq);
        }
        Ok(seq)
    }
}

fn main() -> anyhow::Result<std::process::ExitCode> {
    mfnav_plumbing::init_logging();
    let args = Args::parse();
    let config: StackConfig = match &args.config {
        Some(p) => load_toml(p)?,
        None => StackConfig::default(),
    };
    let map = mfnav_world::load_map(&args.map)
        .with_context(|| format!("loading map {}", args.map.display()))?;
    let mut sim = Simulation::new(
        config.sim.clone(),
        map,
        args.start,
        mfnav_trial::sim_seed(args.seed),
    )?;

    let stack = Stack::open(&args.namespace, "sim-driver")?;
    let outputs = Outputs {
        odom: stack.publisher::<Odometry>()?,
        truth: stack.publisher::<GroundTruth>()?,
        scan: stack.publisher::<LaserScan>()?,
        publish_scans: !args.no_scan,
    };
    let cmds = stack.subscriber::<VelocityCommand>()?;
    let poses = stack.subscriber::<PoseEstimate>()?;
    let status = stack.subscriber::<NavStatus>()?;

    let mut waits = WaitLoop::new();
    // A command wakes the loop; the lockstep branch then looks for the answer.
    waits.input(cmds.listener(), None);
    let status_in = waits.input(status.listener(), None);
    // Lockstep: a slow check for the answer timeout and for peers at start-up;
    // realtime: the simulation clock, ticking at the grid of all sensor times.
    waits.timer(match args.mode {
        Mode::Lockstep => Duration::from_millis(20),
        Mode::Realtime => clock_tick(config.sim.odom_hz, config.sim.lidar.scan_hz),
    });

    let answer_timeout = Duration::from_millis(args.answer_timeout_ms);
    let mut started: Option<Instant> = None;
    let mut waiting_since = Instant::now();
    let mut awaiting: Option<u64> = None;
    let mut last_pose_scan_seq: Option<u64> = None;
    let mut cmd = Twist::ZERO;
    let mut code = 0u8;
    let time_limit_ns = (args.time_limit_s * 1e9) as u64;

    let exit = waits.try_run(|event| -> anyhow::Result<Control> {
        // End of run as the navigator reports it.
        if event == LoopEvent::Ready(status_in) {
            let mut end = None;
            status.drain(|m| match NavState::from_code(m.state) {
                Some(NavState::Finished) => end = Some(0),
                Some(NavState::Failed) => end = Some(4),
                _ => {}
            })?;
            if let Some(c) = end {
                tracing::info!(code = c, sim_time_s = sim.clock_ns() as f64 * 1e-9, "navigator ended the run");
                code = c;
                return Ok(Control::Stop);
            }
        }
        let Some(t0) = started else {
            let peers_ready = outputs.odom.subscriber_count() >= args.wait_for_subscribers
                && (args.no_scan || outputs.scan.subscriber_count() >= args.wait_for_subscribers);
            if peers_ready {
                started = Some(Instant::now());
                tracing::info!(mode = ?args.mode, "subscribers present: starting the world clock");
                if args.mode == Mode::Lockstep {
                    let tick = sim.advance(cmd);
                    awaiting = Some(outputs.publish(&tick, sim.velocity())?);
                    waiting_since = Instant::now();
                }
            }
            return Ok(Control::Continue);
        };
        match args.mode {
            Mode::Realtime => {
                cmds.drain(|m| cmd = twist_from_msg(m))?;
                // Every sensor event whose time has come, odometry at its own
                // rate, scans at theirs.
                let now_ns = t0.elapsed().as_nanos() as u64;
                while sim.next_event_ns() <= now_ns {
                    match sim.step(cmd) {
                        SimEvent::Odometry(o) => outputs.publish_odom(&o)?,
                        SimEvent::Scan(tick) => {
                            outputs.publish_scan(&tick, sim.velocity())?;
                            if let Some(c) = end_of_run(&tick, time_limit_ns) {
                                code = c;
                                return Ok(Control::Stop);
                            }
                        }
                    }
                }
            }
            Mode::Lockstep => {
                poses.drain(|m| last_pose_scan_seq = Some(m.scan_seq))?;
                let k = awaiting.expect("the first tick was published at start");
                let mut answered = false;
                cmds.drain(|m| {
                    if m.scan_seq == k {
                        cmd = twist_from_msg(m);
                        answered = true;
                    }
                })?;
                if !answered {
                    if waiting_since.elapsed() > answer_timeout {
                        let who = if last_pose_scan_seq == Some(k) {
                            "the navigator (a pose answered the scan, no cmd_vel answered the pose)"
                        } else {
                            "the estimator (no pose answered the scan)"
                        };
                        bail!("scan {k} was not answered within {answer_timeout:?}: {who} did not answer");
                    }
                    return Ok(Control::Continue);
                }
                let tick = sim.advance(cmd);
                awaiting = Some(outputs.publish(&tick, sim.velocity())?);
                waiting_since = Instant::now();
                if let Some(c) = end_of_run(&tick, time_limit_ns) {
                    code = c;
                    return Ok(Control::Stop);
                }
            }
        }
        Ok(Control::Continue)
    })?;
    tracing::info!(
        ?exit,
        code,
        sim_time_s = sim.clock_ns() as f64 * 1e-9,
        "sim driver stopping"
    );
    Ok(std::process::ExitCode::from(code))
}

/// The exit code when `tick` ends the run: 3 for a collision or leaving the
/// map, 5 for the time limit.
fn end_of_run(tick: &Tick, time_limit_ns: u64) -> Option<u8> {
    match tick.status {
        SimStatus::Collision => {
            tracing::error!(truth = ?tick.truth, "the robot collided with an obstacle");
            Some(3)
        }
        SimStatus::LeftMap => {
            tracing::error!(truth = ?tick.truth, "the robot left the map");
            Some(3)
        }
        SimStatus::Running if time_limit_ns > 0 && tick.stamp_ns >= time_limit_ns => {
            tracing::error!("time limit of {} s reached", time_limit_ns as f64 * 1e-9);
            Some(5)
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
