//! `mfnav-navigator`: the navigator process.
//!
//! A thin edge around [`mfnav_planner::Planner`]: subscribes pose, waypoints
//! and scan, publishes cmd_vel and nav_status. Every pose is answered with one
//! command (lockstep drivers count on it), planned from that pose, the newest
//! waypoints (published by the estimator just before the pose) and the newest
//! scan. Pose and scan have wall-clock deadlines on the wait set: a missed
//! deadline publishes a zero command and the `stopped` state.

use anyhow::Context;
use clap::Parser;
use ipc_types::{LaserScan, NavStatus, PoseEstimate, VelocityCommand, WaypointStates};
use mfnav_geom::{Point2, Scan, Twist};
use mfnav_planner::{Goal, NavState, PlanInput, PlanOutput, Planner};
use mfnav_plumbing::bridge::{pose_from_msg, scan_from_msg};
use mfnav_plumbing::{Control, LoopEvent, Publisher, Stack, WaitLoop};
use mfnav_trial::{StackConfig, load_toml};
use std::path::PathBuf;
use std::time::Duration;

#[derive(Parser)]
#[command(about = "The mfnav navigator process")]
struct Args {
    /// Namespace of the stack's services.
    #[arg(long, default_value = ipc_types::DEFAULT_NAMESPACE)]
    namespace: String,
    /// Stack configuration (TOML; the `[planner]` table is used).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Wall-clock deadline on pose and scan, milliseconds. In lockstep the
    /// whole stack waits for its slowest member, so make it generous there.
    #[arg(long, default_value_t = 500)]
    deadline_ms: u64,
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

fn main() -> anyhow::Result<()> {
    mfnav_plumbing::init_logging();
    let args = Args::parse();
    let config: StackConfig = match &args.config {
        Some(p) => load_toml(p)?,
        None => StackConfig::default(),
    };
    let mut planner = Planner::new(config.planner.clone()).context("planner parameters")?;
    let stack = Stack::open(&args.namespace, "navigator")?;
    let poses = stack.subscriber::<PoseEstimate>()?;
    let waypoints = stack.subscriber::<WaypointStates>()?;
    let scans = stack.subscriber::<LaserScan>()?;
    let cmd_pub = stack.publisher::<VelocityCommand>()?;
    let status_pub = stack.publisher::<NavStatus>()?;

    // A pose of an earlier estimator instance may sit in the history: it was
    // answered already (or will never be); start fresh.
    poses.drain(|_| {})?;

    let deadline = Duration::from_millis(args.deadline_ms.max(1));
    let mut waits = WaitLoop::new();
    let pose_in = waits.input(poses.listener(), Some(deadline));
    let scan_in = waits.input(scans.listener(), Some(deadline));
    let mut last_scan: Option<Scan> = None;
    let mut last_wps: Option<WaypointStates> = None;
    let mut stale_stops = 0u32;
    let mut stopped_on_deadline = false;

    let exit = waits
        .try_run(|event| -> anyhow::Result<Control> {
            match event {
                LoopEvent::Ready(i) if i == scan_in => {
                    scans.drain(|m| last_scan = Some(scan_from_msg(m)))?;
                }
                LoopEvent::Ready(i) if i == pose_in => {
                    waypoints.drain(|m| last_wps = Some(*m))?;
                    scans.drain(|m| last_scan = Some(scan_from_msg(m)))?;
                    let mut pending = Vec::new();
                    poses.drain(|m| pending.push(*m))?;
                    stopped_on_deadline = false;
                    for pose in pending {
                        let out = plan(&mut planner, &pose, last_wps.as_ref(), last_scan.as_ref());
                        publish(
                            &cmd_pub,
                            &status_pub,
                            &pose,
                            &out,
                            last_wps.as_ref(),
                            stale_stops,
                        )?;
                    }
                }
                LoopEvent::DeadlineMissed(i) => {
                    if !stopped_on_deadline {
                        stale_stops += 1;
                        stopped_on_deadline = true;
                        tracing::warn!(
                            input = if i == pose_in { "pose" } else { "scan" },
                            "deadline missed: stopping the robot"
                        );
                    }
                    cmd_pub.publish_with(|m| {
                        m.linear = 0.0;
                        m.angular = 0.0;
                        // Answers no pose and no scan: a lockstep driver must
                        // not take it for the answer to its scan 0.
                        m.pose_seq = u64::MAX;
                        m.scan_seq = u64::MAX;
                    })?;
                    status_pub.publish_with(|m| {
                        m.state = ipc_types::NavState::Stopped as u32;
                        m.stale_stops = stale_stops;
                        m.local_minima = planner.counters().local_minima as u32;
                    })?;
                }
                _ => {}
            }
            Ok(Control::Continue)
        })
        .context("navigator cycle failed")?;
    tracing::info!(?exit, dropped_poses = poses.dropped(), "navigator stopping");
    Ok(())
}

/// One planning cycle for a received pose.
fn plan(
    planner: &mut Planner,
    pose: &PoseEstimate,
    wps: Option<&WaypointStates>,
    scan: Option<&Scan>,
) -> PlanOutput {
    let goal = wps.and_then(|w| {
        let i = w.active_index as usize;
        w.valid().get(i).map(|s| Goal {
            index: i,
            position: Point2::new(s.corrected_x, s.corrected_y),
        })
    });
    let obstacles = scan.map(|s| s.points_in_base()).unwrap_or_default();
    planner.plan(PlanInput {
        now_ns: pose.header.stamp_ns.max(scan.map_or(0, |s| s.stamp_ns)),
        pose: pose_from_msg(&pose.pose),
        pose_stamp_ns: pose.header.stamp_ns,
        goal,
        obstacles: &obstacles,
        // Without a scan the planner must treat the scan as stale.
        scan_stamp_ns: scan.map_or(0, |s| s.stamp_ns),
        last_cmd: None,
    })
}

fn publish(
    cmd_pub: &Publisher<VelocityCommand>,
    status_pub: &Publisher<NavStatus>,
    pose: &PoseEstimate,
    out: &PlanOutput,
    wps: Option<&WaypointStates>,
    stale_stops: u32,
) -> anyhow::Result<()> {
    let cmd: Twist = out.cmd;
    cmd_pub.publish_with(|m| {
        m.header.stamp_ns = pose.header.stamp_ns;
        m.linear = cmd.linear;
        m.angular = cmd.angular;
        m.pose_seq = pose.header.seq;
        m.scan_seq = pose.scan_seq;
    })?;
    let finished = wps.is_some_and(|w| w.active_index >= w.count && w.count > 0);
    let state = if finished {
        ipc_types::NavState::Finished
    } else {
        status_code(out.state)
    };
    status_pub.publish_with(|m| {
        m.header.stamp_ns = pose.header.stamp_ns;
        m.state = state as u32;
        m.active_waypoint = wps.map_or(0, |w| w.active_index);
        m.distance_to_waypoint = out.distance_to_goal.unwrap_or(0.0);
        m.pose_seq = pose.header.seq;
        m.local_minima = out.counters.local_minima as u32;
        m.stale_stops = stale_stops + out.counters.stale_stops as u32;
    })?;
    Ok(())
}
