//! `mfnav-estimator`: the estimator process.
//!
//! A thin edge around [`mfnav_estimation::EstimatorCycle`]: subscribes scan,
//! odom, gnss and the navigator's status, publishes pose, waypoints and, at
//! a lower rate, particles. Queued odometry and scans are taken in place from
//! shared memory in stamp order ([`mfnav_estimation::next_input`]: odometry
//! up to a scan's stamp, then the scan), however the driver batched them.
//! Each answered scan publishes the waypoints and after them the pose, so a
//! navigator woken by the pose always finds the matching waypoints. A skip
//! request in the navigator's status is applied before the next input.
//!
//! After a crash the launcher restarts it with `--resume-pose` and
//! `--resume-waypoint` (the last pose and active waypoint it observed): the
//! filter then re-initialises around that pose and continues the course at
//! that waypoint instead of starting over.

#![forbid(unsafe_code)]

mod wire;

use anyhow::{Context, bail};
use clap::Parser;
use ipc_types::{
    GnssFix, LaserScan, NavStatus, Odometry, ParticleCloud, PoseEstimate, WaypointStates,
};
use mfnav_config::{Ignored, StackFile};
use mfnav_estimation::{
    Estimator, EstimatorCycle, EstimatorParams, INITIAL_COV, Next, OdomOutcome, ScanOutcome,
    estimator_seed, next_input,
};
use mfnav_geom::{Point2, Pose2};
use mfnav_plumbing::bridge::{odom_from_msg, scan_view};
use mfnav_plumbing::wake::WakePlan;
use mfnav_plumbing::{
    Control, LoopEvent, LoopExit, Publisher, Received, Stack, Subscriber, Throttle, WaitLoop,
};
use std::path::PathBuf;

#[derive(Parser)]
#[command(version, about = "The mfnav estimator process")]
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
    #[arg(long, allow_hyphen_values = true)]
    start: Pose2,
    /// Seed of the run (the filter's generator is derived from it).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Override the config's mutual feedback switch.
    #[arg(long, value_parser = parse_on_off)]
    feedback: Option<bool>,
    /// Resume from this pose `x,y,yaw` instead of `--start` (the launcher
    /// passes the last published pose when it restarts a crashed estimator).
    #[arg(long, allow_hyphen_values = true)]
    resume_pose: Option<Pose2>,
    /// With `--resume-pose`: the waypoint index to continue at.
    #[arg(long, default_value_t = 0)]
    resume_waypoint: usize,
    /// Publish the particle cloud every N scans (0: never).
    #[arg(long, default_value_t = 10)]
    particles_every: u64,
    /// How to wake for an input, `INPUT=STRATEGY` (inputs: scan, odom;
    /// strategies: event, predictive, adaptive, busy); repeatable or comma
    /// separated. Inputs not named wait on their events.
    #[arg(long, value_parser = mfnav_plumbing::wake::parse_choice, value_delimiter = ',')]
    wake: Vec<(String, mfnav_plumbing::Wake)>,
    /// Only check the arguments and the files they name, then exit (what
    /// `mfnav up --check` runs).
    #[arg(long)]
    check: bool,
}

fn parse_on_off(s: &str) -> Result<bool, String> {
    match s {
        "on" => Ok(true),
        "off" => Ok(false),
        _ => Err(format!("{s:?}: expected on or off")),
    }
}

/// The process's ports.
struct Ports {
    scans: Subscriber<LaserScan>,
    odoms: Subscriber<Odometry>,
    gnss: Subscriber<GnssFix>,
    status: Subscriber<NavStatus>,
    pose: Publisher<PoseEstimate>,
    waypoints: Publisher<WaypointStates>,
    particles: Publisher<ParticleCloud>,
}

impl Ports {
    fn open(stack: &Stack) -> anyhow::Result<Self> {
        Ok(Self {
            scans: stack.subscriber()?,
            odoms: stack.subscriber()?,
            gnss: stack.subscriber()?,
            status: stack.subscriber()?,
            pose: stack.publisher()?,
            waypoints: stack.publisher()?,
            particles: stack.publisher()?,
        })
    }
}

/// The process with these command-line arguments (the first is the
/// program name), as its binary runs it: `mfnav-estimator` calls it with its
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
    let wake = WakePlan::new(&args.wake, &["scan", "odom"]).map_err(anyhow::Error::msg)?;
    let mut cycle = build(&args)?;
    if args.check {
        return Ok(());
    }
    let stack = Stack::open(&args.namespace, "estimator")?;
    let ports = Ports::open(&stack)?;
    let mut edge = Edge {
        ports: &ports,
        cycle: &mut cycle,
        odom_warnings: Throttle::per_second(),
        scan_warnings: Throttle::per_second(),
        wake,
    };
    let exit = edge.run().context("estimator cycle failed")?;
    let c = cycle.estimator().counters();
    tracing::info!(
        ?exit,
        scans = c.scans,
        scans_rejected = c.scans_rejected,
        scans_repeated = cycle.repeats(),
        odom = c.odom,
        odom_rejected = c.odom_rejected,
        odom_repeated = c.odom_repeated,
        stamps_implausible = c.stamps_implausible,
        stamp_reanchors = c.stamp_reanchors,
        kidnaps = c.kidnaps,
        skips = cycle.skips(),
        scans_malformed = ports.scans.dropped(),
        odom_malformed = ports.odoms.dropped(),
        scans_missed = ports.scans.missed(),
        odom_missed = ports.odoms.missed(),
        feedback = c.feedback_applied,
        heading_noise_scale = cycle.estimator().heading_noise_scale(),
        "estimator stopping"
    );
    Ok(())
}

/// The estimator cycle from the command line and the files it names.
fn build(args: &Args) -> anyhow::Result<EstimatorCycle> {
    let config: StackFile<Ignored, EstimatorParams> =
        StackFile::load_or_default(args.config.as_deref())?;
    let mut params = config.estimator;
    if let Some(f) = args.feedback {
        params.feedback = f;
    }
    let map = match &args.map {
        Some(p) => {
            Some(mfnav_world::load_map(p).with_context(|| format!("loading map {}", p.display()))?)
        }
        None => None,
    };
    let waypoints = mfnav_world::load_waypoints(&args.waypoints, map.as_ref())
        .with_context(|| format!("loading waypoints {}", args.waypoints.display()))?;
    for n in mfnav_world::duplicate_waypoints(&waypoints) {
        tracing::warn!(
            file = %args.waypoints.display(),
            "waypoint {n} is within the switching radius of waypoint {}: it will be passed at once (a duplicated line?)",
            n - 1
        );
    }
    if waypoints.waypoints.len() > ipc_types::MAX_WAYPOINTS {
        bail!(
            "{}: {} waypoints, a WaypointStates message carries at most {}",
            args.waypoints.display(),
            waypoints.waypoints.len(),
            ipc_types::MAX_WAYPOINTS
        );
    }
    let estimator = Estimator::new(
        params,
        map,
        waypoints,
        args.start,
        INITIAL_COV,
        estimator_seed(args.seed),
    )?;
    let mut cycle = EstimatorCycle::new(estimator, args.particles_every);
    if let Some(pose) = args.resume_pose {
        // A restart after a crash: continue from where the last instance was.
        let active = cycle.resume(pose, args.resume_waypoint)?;
        tracing::warn!(?pose, active_waypoint = active, "resumed after a restart");
    }
    Ok(cycle)
}

/// The running process: ports around the cycle.
struct Edge<'a> {
    ports: &'a Ports,
    cycle: &'a mut EstimatorCycle,
    odom_warnings: Throttle,
    scan_warnings: Throttle,
    wake: WakePlan,
}

impl Edge<'_> {
    fn run(&mut self) -> anyhow::Result<LoopExit> {
        let p = self.ports;
        let mut waits = WaitLoop::new();
        waits.subscriber(&p.scans, None, self.wake.of("scan"));
        waits.subscriber(&p.odoms, None, self.wake.of("odom"));
        waits.input(p.gnss.listener(), None);
        waits.input(p.status.listener(), None);
        waits.try_run(|event| -> anyhow::Result<Control> {
            if let LoopEvent::Ready(_) = event {
                // Skip requests first: the navigator publishes its status
                // before the command that lets the driver send the next tick.
                self.apply_skip_requests()?;
                self.apply_gnss()?;
                self.process_inputs()?;
            }
            Ok(Control::Continue)
        })
    }

    fn apply_skip_requests(&mut self) -> anyhow::Result<()> {
        let mut requests = Vec::new();
        self.ports
            .status
            .drain(|m| requests.extend(m.skip_requested()))?;
        for index in requests {
            if self.cycle.on_skip_request(index as usize) {
                tracing::warn!(
                    waypoint = index,
                    "the navigator gave up on a waypoint: skipped"
                );
            }
        }
        Ok(())
    }

    fn apply_gnss(&mut self) -> anyhow::Result<()> {
        let mut fixes = Vec::new();
        self.ports.gnss.drain(|m| {
            fixes.push(mfnav_estimation::GnssFix {
                stamp_ns: m.header.stamp_ns,
                position: Point2::new(m.x, m.y),
                cov: [
                    [m.covariance[0], m.covariance[1]],
                    [m.covariance[2], m.covariance[3]],
                ],
            })
        })?;
        for fix in fixes {
            // GNSS is not in the lockstep loop; its outcome is in the counters.
            let _ = self.cycle.on_gnss(&fix);
        }
        Ok(())
    }

    /// Every queued odometry sample and scan, in stamp order, read in place.
    fn process_inputs(&mut self) -> anyhow::Result<()> {
        let p = self.ports;
        let mut scan: Option<Received<LaserScan>> = None;
        let mut odom: Option<Received<Odometry>> = None;
        loop {
            // The scan first: odometry published before it is then visible.
            if scan.is_none() {
                scan = p.scans.next()?;
            }
            if odom.is_none() {
                odom = p.odoms.next()?;
            }
            let stamps = (
                odom.as_ref().map(|o| o.header.stamp_ns),
                scan.as_ref().map(|s| s.header.stamp_ns),
            );
            match next_input(stamps.0, stamps.1) {
                Some(Next::Odom) => {
                    let m = odom.take().expect("an odometry sample is queued");
                    let outcome = self.cycle.on_odom(&odom_from_msg(&m));
                    self.warn_about_odom(&m, outcome);
                }
                Some(Next::Scan) => {
                    // Again before every scan: while this loop answered the
                    // last one, the navigator may have planned on it and
                    // asked for a skip, and the driver sent the next tick
                    // (its scan is only published after the navigator's
                    // status, so the request is visible by now).
                    self.apply_skip_requests()?;
                    let m = scan.take().expect("a scan is queued");
                    let outcome = self.cycle.on_scan(scan_view(&m));
                    drop(m);
                    self.answer(outcome)?;
                }
                None => return Ok(()),
            }
        }
    }

    fn warn_about_odom(&self, m: &Odometry, outcome: OdomOutcome) {
        let why = match outcome {
            OdomOutcome::RejectedTimeBackwards => "its stamp is older than the last sample's",
            OdomOutcome::RejectedImplausibleStamp => {
                "its stamp is implausibly far after the last sample's (held until the next confirms it)"
            }
            OdomOutcome::Reanchored => {
                "the stamps before it were rejected but agree with it: the stream's clock was re-anchored"
            }
            OdomOutcome::RejectedInvalid => "its pose is not finite",
            OdomOutcome::Kidnapped { .. } => {
                "it jumped farther than the robot can move: particles spread"
            }
            _ => return,
        };
        if let Some(held_back) = self.odom_warnings.admit() {
            tracing::warn!(
                seq = m.header.seq,
                stamp_ns = m.header.stamp_ns,
                ?outcome,
                held_back,
                "odometry sample not integrated: {why}"
            );
        }
    }

    fn answer(&mut self, outcome: ScanOutcome) -> anyhow::Result<()> {
        let answer = match &outcome {
            ScanOutcome::Rejected(report) => {
                if let Some(held_back) = self.scan_warnings.admit() {
                    tracing::warn!(
                        stamp_ns = report.stamp_ns,
                        why = ?report.rejected,
                        held_back,
                        "scan rejected: no pose published for it"
                    );
                }
                return Ok(());
            }
            ScanOutcome::Answered(a) | ScanOutcome::Repeated(a) => a,
        };
        let p = self.ports;
        let est = self.cycle.estimator();
        let pose_seq = p.pose.next_seq();
        p.waypoints
            .publish_overwrite(|m| wire::fill_waypoints(est, answer.stamp_ns, pose_seq, m))?;
        p.pose.publish_with(|m| wire::fill_pose(answer, m))?;
        if answer.particles_due {
            p.particles
                .publish_overwrite(|m| wire::fill_particles(est, answer.stamp_ns, m))?;
        }
        Ok(())
    }
}
