//! `mfnav-estimator`: the estimator process.
//!
//! A thin edge around [`mfnav_estimation::Estimator`]: subscribes scan, odom
//! and (optionally) gnss, publishes pose, waypoints and, at a lower rate,
//! particles. On every scan it first integrates all odometry that is already
//! queued (the driver sends a period's odometry before its scan), then runs
//! the filter cycle, then publishes the waypoints and after them the pose, so
//! a navigator woken by the pose always finds the matching waypoints.
//!
//! After a crash the launcher restarts it with `--resume-pose` and
//! `--resume-waypoint` (the last pose and active waypoint it observed): the
//! filter then re-initialises around that pose and continues the course at
//! that waypoint instead of starting over.

use anyhow::{Context, bail};
use clap::Parser;
use ipc_types::{
    ConstraintKind, GnssFix, LaserScan, Odometry, ParticleCloud, PoseEstimate, WaypointStates,
    pose_flags,
};
use mfnav_estimation::{Estimator, WaypointStatus};
use mfnav_geom::{Point2, Pose2};
use mfnav_plumbing::bridge::{odom_from_msg, pose_to_msg, scan_from_msg};
use mfnav_plumbing::{Control, LoopEvent, Stack, WaitLoop};
use mfnav_trial::{StackConfig, load_toml};
use mfnav_world::Constraint;
use std::path::PathBuf;

#[derive(Parser)]
#[command(about = "The mfnav estimator process")]
struct Args {
    /// Namespace of the stack's services.
    #[arg(long, default_value = ipc_types::DEFAULT_NAMESPACE)]
    namespace: String,
    /// Stack configuration (TOML; the `[estimator]` table is used).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Occupancy grid map (map_server YAML); required in lidar-map mode.
    #[arg(long)]
    map: Option<PathBuf>,
    /// Waypoint file (YAML or CSV).
    #[arg(long)]
    waypoints: PathBuf,
    /// Initial pose `x,y,yaw` in the map frame.
    #[arg(long)]
    start: Pose2,
    /// Seed of the trial (the filter's generator is derived from it).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Override the config's mutual feedback switch.
    #[arg(long, value_parser = parse_on_off)]
    feedback: Option<bool>,
    /// Resume from this pose `x,y,yaw` instead of `--start` (the launcher
    /// passes the last published pose when it restarts a crashed estimator).
    #[arg(long)]
    resume_pose: Option<Pose2>,
    /// With `--resume-pose`: the waypoint index to continue at.
    #[arg(long, default_value_t = 0)]
    resume_waypoint: usize,
    /// Publish the particle cloud every N scans (0: never).
    #[arg(long, default_value_t = 10)]
    particles_every: u64,
}

fn parse_on_off(s: &str) -> Result<bool, String> {
    match s {
        "on" => Ok(true),
        "off" => Ok(false),
        _ => Err(format!("{s:?}: expected on or off")),
    }
}

fn main() -> anyhow::Result<()> {
    mfnav_plumbing::init_logging();
    let args = Args::parse();
    let mut config: StackConfig = match &args.config {
        Some(p) => load_toml(p)?,
        None => StackConfig::default(),
    };
    if let Some(f) = args.feedback {
        config.estimator.feedback = f;
    }
    let map = match &args.map {
        Some(p) => {
            Some(mfnav_world::load_map(p).with_context(|| format!("loading map {}", p.display()))?)
        }
        None => None,
    };
    let waypoints = mfnav_world::load_waypoints(&args.waypoints, map.as_ref())
        .with_context(|| format!("loading waypoints {}", args.waypoints.display()))?;
    if waypoints.waypoints.len() > ipc_types::MAX_WAYPOINTS {
        bail!(
            "{}: {} waypoints, a WaypointStates message carries at most {}",
            args.waypoints.display(),
            waypoints.waypoints.len(),
            ipc_types::MAX_WAYPOINTS
        );
    }
    let switch_radius = waypoints.switch_radius;
    let mut estimator = Estimator::new(
        config.estimator.clone(),
        map,
        waypoints,
        args.start,
        mfnav_trial::INITIAL_COV,
        mfnav_trial::estimator_seed(args.seed),
    )?;

    let stack = Stack::open(&args.namespace, "estimator")?;
    if let Some(pose) = args.resume_pose {
        // A restart after a crash: continue from where the last instance was.
        let cov = [[0.05, 0.0, 0.0], [0.0, 0.05, 0.0], [0.0, 0.0, 0.01]];
        estimator.reinitialize(pose, cov)?;
        let active = estimator.resume_at(args.resume_waypoint);
        tracing::warn!(?pose, active_waypoint = active, "resumed after a restart");
    }

    let scans = stack.subscriber::<LaserScan>()?;
    let odoms = stack.subscriber::<Odometry>()?;
    let gnss = stack.subscriber::<GnssFix>()?;
    let pose_pub = stack.publisher::<PoseEstimate>()?;
    let wp_pub = stack.publisher::<WaypointStates>()?;
    let particle_pub = stack.publisher::<ParticleCloud>()?;

    let mut waits = WaitLoop::new();
    let scan_in = waits.input(scans.listener(), None);
    let odom_in = waits.input(odoms.listener(), None);
    let gnss_in = waits.input(gnss.listener(), None);
    let mut last_odom_seq = 0u64;
    let mut cycles = 0u64;

    let exit = waits
        .try_run(|event| -> anyhow::Result<Control> {
            match event {
                LoopEvent::Ready(i) if i == odom_in || i == scan_in => {
                    // Odometry first: everything up to the scan's time is queued.
                    odoms.drain(|m| {
                        estimator.on_odom(&odom_from_msg(m));
                        last_odom_seq = m.header.seq;
                    })?;
                    if i == scan_in {
                        let mut pending = Vec::new();
                        scans.drain(|m| pending.push(scan_from_msg(m)))?;
                        for scan in pending {
                            let report = estimator.on_scan(&scan);
                            cycles += 1;
                            let mut flags = 0;
                            if report.feedback.is_some() {
                                flags |= pose_flags::FEEDBACK_APPLIED;
                            }
                            if report.resampled {
                                flags |= pose_flags::RESAMPLED;
                            }
                            if report.recovered {
                                flags |= pose_flags::RECOVERED;
                            }
                            let pose_seq = pose_pub.next_seq();
                            wp_pub.publish_with(|m| {
                                fill_waypoints(
                                    &estimator,
                                    switch_radius,
                                    scan.stamp_ns,
                                    pose_seq,
                                    m,
                                )
                            })?;
                            let est = estimator.pose();
                            pose_pub.publish_with(|m| {
                                m.header.stamp_ns = scan.stamp_ns;
                                m.pose = pose_to_msg(est.mean);
                                for r in 0..3 {
                                    for c in 0..3 {
                                        m.covariance[r * 3 + c] = est.cov[r][c];
                                    }
                                }
                                m.effective_sample_size = est.ess;
                                m.particle_count = est.particles as u32;
                                m.scan_seq = scan.seq;
                                m.odom_seq = last_odom_seq;
                                m.flags = flags;
                            })?;
                            if args.particles_every > 0
                                && cycles.is_multiple_of(args.particles_every)
                            {
                                particle_pub.publish_with(|m| {
                                    fill_particles(&estimator, scan.stamp_ns, m)
                                })?;
                            }
                        }
                    }
                }
                LoopEvent::Ready(i) if i == gnss_in => {
                    gnss.drain(|m| {
                        estimator.on_gnss(&mfnav_estimation::GnssFix {
                            stamp_ns: m.header.stamp_ns,
                            position: Point2::new(m.x, m.y),
                            cov: [
                                [m.covariance[0], m.covariance[1]],
                                [m.covariance[2], m.covariance[3]],
                            ],
                        });
                    })?;
                }
                _ => {}
            }
            Ok(Control::Continue)
        })
        .context("estimator cycle failed")?;
    let c = estimator.counters();
    tracing::info!(
        ?exit,
        scans = c.scans,
        scans_dropped = scans.dropped(),
        odom_dropped = odoms.dropped(),
        feedback = c.feedback_applied,
        "estimator stopping"
    );
    Ok(())
}

fn fill_waypoints(
    estimator: &Estimator,
    switch_radius: f64,
    stamp_ns: u64,
    pose_seq: u64,
    m: &mut WaypointStates,
) {
    m.header.stamp_ns = stamp_ns;
    m.pose_seq = pose_seq;
    let states = estimator.waypoints();
    m.count = states.len() as u32;
    m.active_index = if estimator.is_finished() {
        m.count
    } else {
        estimator.active_index() as u32
    };
    m.switch_radius = switch_radius;
    for (out, w) in m.waypoints.iter_mut().zip(states) {
        out.nominal_x = w.nominal.x;
        out.nominal_y = w.nominal.y;
        out.corrected_x = w.corrected.mean.x;
        out.corrected_y = w.corrected.mean.y;
        out.covariance = [
            w.corrected.cov[0][0],
            w.corrected.cov[0][1],
            w.corrected.cov[1][0],
            w.corrected.cov[1][1],
        ];
        let (kind, dx, dy) = match w.constraint {
            Constraint::None => (ConstraintKind::None, 0.0, 0.0),
            Constraint::Wall { d } => (ConstraintKind::OneWall, d, 0.0),
            Constraint::Corner { d_x, d_y } => (ConstraintKind::Corner, d_x, d_y),
        };
        out.constraint = kind as u32;
        out.d_x = dx;
        out.d_y = dy;
        out.status = match w.status {
            WaypointStatus::Pending => ipc_types::WaypointStatus::Pending,
            WaypointStatus::Active => ipc_types::WaypointStatus::Active,
            WaypointStatus::Reached => ipc_types::WaypointStatus::Reached,
            WaypointStatus::Skipped => ipc_types::WaypointStatus::Skipped,
        } as u32;
    }
}

fn fill_particles(estimator: &Estimator, stamp_ns: u64, m: &mut ParticleCloud) {
    m.header.stamp_ns = stamp_ns;
    let pose = estimator.pose_particles();
    let n = pose.len().min(ipc_types::MAX_POSE_PARTICLES);
    for (out, p) in m.pose_particles.iter_mut().zip(&pose[..n]) {
        out.x = p.pose.x;
        out.y = p.pose.y;
        out.yaw = p.pose.yaw;
        out.weight = p.weight;
    }
    m.pose_count = n as u32;
    let wp = estimator.waypoint_particles();
    let k = wp.len().min(ipc_types::MAX_WAYPOINT_PARTICLES);
    for (out, p) in m.waypoint_particles.iter_mut().zip(&wp[..k]) {
        out.x = p.position.x;
        out.y = p.position.y;
        out.weight = p.weight;
    }
    m.waypoint_count = k as u32;
    m.waypoint_index = estimator.active_index() as u32;
}
