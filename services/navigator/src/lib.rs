//! `mfnav-navigator`: the navigator process.
//!
//! A thin edge around [`mfnav_planner::Navigator`]: subscribes pose,
//! waypoints and scan, publishes nav_status and cmd_vel. Every pose is
//! answered with one command (lockstep drivers count on it), planned from
//! that pose, the newest course state (published by the estimator just
//! before the pose) and the newest scan, which stays in shared memory until
//! a newer one arrives. The status goes out before the command: a skip
//! request in it reaches the estimator before the driver's next tick. Pose
//! and scan have wall-clock deadlines on the wait set: a missed deadline
//! publishes a zero command and the `stopped` state.

#![forbid(unsafe_code)]

use anyhow::Context;
use clap::Parser;
use ipc_types::{LaserScan, NavStatus, PoseEstimate, VelocityCommand, WaypointStates};
use mfnav_config::{Ignored, StackFile};
use mfnav_geom::Point2;
use mfnav_planner::{
    CourseState, NavAnswer, NavInput, NavState, Navigator, PlannerParams, PoseHealth, StopReason,
};
use mfnav_plumbing::bridge::{pose_from_msg, scan_view};
use mfnav_plumbing::{Control, LoopEvent, Publisher, Received, Stack, WaitLoop};
use std::path::PathBuf;
use std::time::Duration;

#[derive(Parser)]
#[command(version, about = "The mfnav navigator process")]
struct Args {
    /// Namespace of the stack's services.
    #[arg(long, default_value = ipc_types::DEFAULT_NAMESPACE)]
    namespace: String,
    /// Stack configuration (TOML; the `[planner]` table is used).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The stack's clock mode; it sets the default input deadline.
    #[arg(long, value_enum, default_value_t = Mode::Realtime)]
    mode: Mode,
    /// Wall-clock deadline on pose and scan, milliseconds; a missed deadline
    /// stops the robot at once. Default: in realtime two and a half scan
    /// periods at 40 Hz (62 ms), so the stop goes out within three scan
    /// periods of the last pose; in lockstep 5 s, as the whole stack waits
    /// for its slowest member there.
    #[arg(long)]
    deadline_ms: Option<u64>,
    /// How to wake for an input, `INPUT=STRATEGY` (inputs: pose, scan;
    /// strategies: event, predictive, adaptive, busy); repeatable or comma
    /// separated. Inputs not named wait on their events.
    #[arg(long, value_parser = mfnav_plumbing::wake::parse_choice, value_delimiter = ',')]
    wake: Vec<(String, mfnav_plumbing::Wake)>,
    /// Only check the arguments and the files they name, then exit (what
    /// `mfnav up --check` runs).
    #[arg(long)]
    check: bool,
}

/// Clock modes of the stack.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Mode {
    /// Deterministic, paced by the slowest process.
    Lockstep,
    /// Paced by the wall clock.
    Realtime,
}

impl Mode {
    /// The default input deadline.
    fn deadline(self) -> Duration {
        match self {
            Mode::Lockstep => Duration::from_secs(5),
            Mode::Realtime => Duration::from_millis(62),
        }
    }
}

fn status_code(state: NavState) -> ipc_types::NavState {
    match state {
        NavState::Idle => ipc_types::NavState::Idle,
        NavState::Driving => ipc_types::NavState::Driving,
        NavState::Escaping => ipc_types::NavState::Escaping,
        NavState::Stopped(_) => ipc_types::NavState::Stopped,
        NavState::Finished => ipc_types::NavState::Finished,
        NavState::Failed => ipc_types::NavState::Failed,
    }
}

/// The course state the navigator needs from a waypoints sample (not the
/// whole 22 KB message).
fn course_of(m: &WaypointStates) -> CourseState {
    let active_index = m.active_index as usize;
    CourseState {
        active_index,
        count: m.count as usize,
        active_corrected: m
            .valid()
            .get(active_index)
            .map(|w| Point2::new(w.corrected_x, w.corrected_y)),
    }
}

/// The process with these command-line arguments (the first is the
/// program name), as its binary runs it: `mfnav-navigator` calls it with its
/// own, `mfnav` (a multi-call binary for installed stacks) with what `mfnav
/// up` gives it.
pub fn run_from<I, T>(args: I) -> anyhow::Result<std::process::ExitCode>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    mfnav_plumbing::init_logging();
    let args = Args::parse_from(args);
    run(args).map(|()| std::process::ExitCode::SUCCESS)
}

fn run(args: Args) -> anyhow::Result<()> {
    let config: StackFile<Ignored, Ignored, PlannerParams> =
        StackFile::load_or_default(args.config.as_deref())?;
    let mut navigator = Navigator::new(config.planner).context("planner parameters")?;
    let wake = mfnav_plumbing::wake::WakePlan::new(&args.wake, &["pose", "scan"])
        .map_err(anyhow::Error::msg)?;
    if args.check {
        return Ok(());
    }
    let stack = Stack::open(&args.namespace, "navigator")?;
    let poses = stack.subscriber::<PoseEstimate>()?;
    let waypoints = stack.subscriber::<WaypointStates>()?;
    let scans = stack.subscriber::<LaserScan>()?;
    let cmd_pub = stack.publisher::<VelocityCommand>()?;
    let status_pub = stack.publisher::<NavStatus>()?;

    // A pose of an earlier estimator instance may sit in the history: it was
    // answered already (or will never be); start fresh. A lockstep driver
    // re-sends an unanswered tick, whose pose then comes again.
    poses.drain(|_| {})?;

    let deadline = args
        .deadline_ms
        .map_or(args.mode.deadline(), |ms| Duration::from_millis(ms.max(1)));
    let mut waits = WaitLoop::new();
    let pose_in = waits.subscriber(&poses, Some(deadline), wake.of("pose"));
    let scan_in = waits.subscriber(&scans, Some(deadline), wake.of("scan"));
    let mut last_scan: Option<Received<LaserScan>> = None;
    let mut course: Option<CourseState> = None;
    // Whether a pose has come: before any pose or scan, a missed deadline is
    // a stack still starting (the estimator loads its map), not a fault.
    let mut pose_seen = false;

    let exit = waits
        .try_run(|event| -> anyhow::Result<Control> {
            match event {
                LoopEvent::Ready(i) if i == scan_in => {
                    scans.replace_with_latest(&mut last_scan)?;
                }
                LoopEvent::Ready(i) if i == pose_in => {
                    waypoints.drain(|m| course = Some(course_of(m)))?;
                    scans.replace_with_latest(&mut last_scan)?;
                    let mut pending = Vec::new();
                    poses.drain(|m| pending.push(*m))?;
                    pose_seen |= !pending.is_empty();
                    let obstacles = last_scan
                        .as_ref()
                        .map(|s| scan_view(s).points_in_base())
                        .unwrap_or_default();
                    for pose in pending {
                        let answer = navigator.on_pose(NavInput {
                            pose: pose_from_msg(&pose.pose),
                            pose_stamp_ns: pose.header.stamp_ns,
                            course,
                            obstacles: &obstacles,
                            scan_stamp_ns: last_scan.as_ref().map(|s| s.header.stamp_ns),
                            health: PoseHealth {
                                lost: pose.lost(),
                                beam_match: pose.beam_match as f64,
                            },
                        });
                        publish(&status_pub, &cmd_pub, &answer, Some(&pose))?;
                    }
                }
                LoopEvent::DeadlineMissed(i) => {
                    let (input, reason) = if i == pose_in {
                        ("pose", StopReason::StalePose)
                    } else {
                        ("scan", StopReason::StaleScan)
                    };
                    let started = pose_seen || last_scan.is_some();
                    if !navigator.held_for_deadline() {
                        if started {
                            tracing::warn!(input, "deadline missed: stopping the robot");
                        } else {
                            tracing::info!(input, "no {input} yet: the robot stays stopped");
                        }
                    }
                    let answer = navigator.on_deadline_missed(reason);
                    publish(&status_pub, &cmd_pub, &answer, None)?;
                }
                _ => {}
            }
            Ok(Control::Continue)
        })
        .context("navigator cycle failed")?;
    tracing::info!(
        ?exit,
        dropped_poses = poses.dropped(),
        missed_poses = poses.missed(),
        "navigator stopping"
    );
    Ok(())
}

/// Publishes the status, then the command, of one answer; `pose` is the
/// pose it answers (`None` for a deadline stop, which answers nothing: a
/// lockstep driver must not take it for the answer to its scan 0).
fn publish(
    status_pub: &Publisher<NavStatus>,
    cmd_pub: &Publisher<VelocityCommand>,
    answer: &NavAnswer,
    pose: Option<&PoseEstimate>,
) -> anyhow::Result<()> {
    let stamp_ns = pose.map_or(0, |p| p.header.stamp_ns);
    status_pub.publish_with(|m| {
        m.header.stamp_ns = stamp_ns;
        m.state = status_code(answer.state) as u32;
        m.active_waypoint = answer.active_waypoint as u32;
        m.distance_to_waypoint = answer.plan.distance_to_goal.unwrap_or(0.0);
        m.pose_seq = pose.map_or(u64::MAX, |p| p.header.seq);
        m.local_minima = answer.plan.counters.local_minima as u32;
        m.stale_stops = answer.stale_stops as u32;
        m.skip_request = u32::from(answer.skip_request.is_some());
    })?;
    let cmd = answer.cmd();
    cmd_pub.publish_with(|m| {
        m.header.stamp_ns = stamp_ns;
        m.linear = cmd.linear;
        m.angular = cmd.angular;
        m.pose_seq = pose.map_or(u64::MAX, |p| p.header.seq);
        m.scan_seq = pose.map_or(u64::MAX, |p| p.scan_seq);
    })?;
    Ok(())
}
