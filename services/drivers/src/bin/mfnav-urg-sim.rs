//! `mfnav-urg-sim`: a Hokuyo UTM-30LX emulator (SCIP 2.0) serving the scans
//! of a running simulation, over TCP and over a pseudo-terminal (the serial
//! path), for testing a LIDAR driver (`mfnav-urg-driver`, or another
//! project's) against the simulated world.
//!
//! Run the simulator with `mfnav-sim-driver --no-scan`: this process
//! subscribes to its ground truth, ray-casts each scan in the map with
//! `mfnav-sim`'s LIDAR model (the `[sim.lidar]` profile of `--config`, the
//! same code and profile the simulator's own scans use) from the true pose
//! at the scan's start, and serves it through [`mfnav_scip::UrgEmulator`]
//! with the UTM-30LX's identity and parameters (`VV`, `PP`, `II`), at the
//! sensor's own 40 Hz. The emulator's timer is mapped onto the simulator's
//! clock with a [`ClockFollower`] over the ground truth's arrival times.
//!
//! Faults: `--faults drop,checksum,garble,stall,status,restart` injects
//! them in turn, one every `--fault-every-s` seconds; `--clock-offset-ms`
//! and `--clock-drift` shift the sensor's timer, and `--scan-times` writes
//! down the true time of every scan for checking a driver's stamps. Prints
//! `tcp ADDR` and `pty PATH` on stdout once it serves. SIGINT/SIGTERM end
//! it with 0.

#![forbid(unsafe_code)]

use anyhow::{Context, bail};
use clap::Parser;
use iceoryx2_bb_posix::signal::SignalHandler;
use ipc_types::GroundTruth;
use mfnav_config::StackFile;
use mfnav_drivers::clock::ClockFollower;
use mfnav_drivers::urg::scan_data_from_ranges;
use mfnav_geom::Pose2;
use mfnav_plumbing::bridge::pose_from_msg;
use mfnav_plumbing::{Control, LoopEvent, Stack, WaitLoop};
use mfnav_scip::{
    EmulatorConfig, EmulatorHandle, Fault, PtyEmulatorServer, ScanData, SensorParams, StatusCode,
    TcpEmulatorServer, UrgEmulator,
};
use mfnav_sim::{Lidar, SimParams, sim_seed};
use mfnav_world::OccupancyGrid;
use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use std::collections::VecDeque;
use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(
    version,
    about = "UTM-30LX (SCIP 2.0) emulator serving a running simulation's scans over TCP and a pty"
)]
struct Args {
    /// Namespace of the stack's services.
    #[arg(long, default_value = ipc_types::DEFAULT_NAMESPACE)]
    namespace: String,
    /// Stack configuration (TOML; the `[sim]` table's LIDAR profile is used).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The world (map_server YAML).
    #[arg(long)]
    map: PathBuf,
    /// Seed of the run (the range noise's generator is derived from it).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// TCP address to serve on (port 0: any free port; see stdout).
    #[arg(long, default_value = "127.0.0.1:10940")]
    tcp: SocketAddr,
    /// Do not serve over TCP.
    #[arg(long)]
    no_tcp: bool,
    /// Also serve on a pseudo-terminal (the serial path), and make this a
    /// symbolic link to it.
    #[arg(long)]
    pty_link: Option<PathBuf>,
    /// Serve on a pseudo-terminal (its path is printed) even without a link.
    #[arg(long)]
    pty: bool,
    /// Faults to inject in turn: drop, checksum, garble, stall, status, restart.
    #[arg(long, value_delimiter = ',')]
    faults: Vec<String>,
    /// Seconds between two injected faults.
    #[arg(long, default_value_t = 5.0)]
    fault_every_s: f64,
    /// Length of an injected stall, s.
    #[arg(long, default_value_t = 0.3)]
    stall_s: f64,
    /// The sensor's timer at start, ms.
    #[arg(long, default_value_t = 0.0)]
    clock_offset_ms: f64,
    /// The sensor's timer runs at (1 + drift) ms per ms.
    #[arg(long, default_value_t = 0.0)]
    clock_drift: f64,
    /// Write the true time of every served scan's first step, on the
    /// simulator's clock (ns, one per line), to this file: what a driver's
    /// stamps are checked against.
    #[arg(long)]
    scan_times: Option<PathBuf>,
    /// Only check the arguments and the files they name, then exit.
    #[arg(long)]
    check: bool,
}

fn parse_fault(name: &str, stall_s: f64) -> anyhow::Result<Fault> {
    Ok(match name {
        "drop" => Fault::DropConnection,
        "checksum" => Fault::BadChecksum { scans: 1 },
        "garble" => Fault::GarbledLine { scans: 1 },
        "stall" => Fault::Stall { duration: stall_s },
        // Hardware trouble (§8: 50-69 are sensor errors).
        "status" => Fault::ScanStatus {
            code: StatusCode(*b"52"),
        },
        "restart" => Fault::Restart,
        other => bail!("unknown fault {other:?} (drop, checksum, garble, stall, status, restart)"),
    })
}

/// What the scan source shares with the ground-truth loop.
struct World {
    grid: OccupancyGrid,
    lidar: Lidar,
    rng: Xoshiro256PlusPlus,
    /// Recent `(stamp_ns, true pose)`, oldest first.
    poses: VecDeque<(u64, Pose2)>,
    /// This process's clock (ns since `epoch`) against the simulator's.
    clock: ClockFollower,
    /// Where the true scan times go (`--scan-times`).
    scan_times: Option<std::fs::File>,
}

impl World {
    /// The true pose at simulator time `t_ns`, interpolated between the
    /// ground truth around it (the newest when `t_ns` is later).
    fn pose_at(&self, t_ns: u64) -> Option<Pose2> {
        let after = self.poses.iter().position(|&(t, _)| t >= t_ns);
        match after {
            None => self.poses.back().map(|&(_, p)| p),
            Some(0) => self.poses.front().map(|&(_, p)| p),
            Some(i) => {
                let (t0, a) = self.poses[i - 1];
                let (t1, b) = self.poses[i];
                Some(a.interpolate(b, (t_ns - t0) as f64 / (t1 - t0).max(1) as f64))
            }
        }
    }

    /// True once a ground-truth sample has come: the simulator's clock and
    /// the robot's pose are known.
    fn knows_the_simulation(&self) -> bool {
        self.clock.offset_ns().is_some() && !self.poses.is_empty()
    }

    /// The scan whose step 0 is at `time` (s since `epoch`); a time before
    /// the simulator's first sample sees the first pose.
    fn scan(&mut self, time: f64, params: &SensorParams) -> ScanData {
        let local_ns = (time.max(0.0) * 1e9) as u64;
        let remote = self
            .clock
            .offset_ns()
            .map(|offset| (local_ns as i64 - offset).max(0) as u64);
        let Some((t_ns, pose)) = remote.and_then(|t| Some((t, self.pose_at(t)?))) else {
            // No simulation (yet): no returns.
            return ScanData::default();
        };
        if let Some(file) = &mut self.scan_times
            && let Err(e) = writeln!(file, "{t_ns}")
        {
            tracing::error!("writing a scan time: {e}");
            self.scan_times = None;
        }
        let p = self.lidar.profile().clone();
        let scan = self
            .lidar
            .scan(&self.grid, pose.compose(p.mount), &mut self.rng, &[]);
        scan_data_from_ranges(&scan.ranges, p.range_max as f32, params)
    }
}

/// How long a scan waits for the simulation's first ground truth, like a
/// sensor warming up, before it reports an empty world (shorter than the
/// driver's 500 ms stall timeout).
const WARM_UP: Duration = Duration::from_millis(300);

/// [`World::scan`], once the world knows the simulation: a frame asked for
/// before the first ground truth waits for it (up to [`WARM_UP`]) instead of
/// reporting no returns, which a driver would publish as a scan of nothing.
/// The lock is released while waiting, so the ground truth can come in.
fn scan_when_ready(world: &Mutex<World>, time: f64, params: &SensorParams) -> ScanData {
    let deadline = Instant::now() + WARM_UP;
    loop {
        {
            let mut w = world.lock().expect("world");
            if w.knows_the_simulation() || Instant::now() >= deadline {
                return w.scan(time, params);
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The emulator's configuration and the faults to inject, from the
/// arguments; checks that the LIDAR profile has the UTM-30LX's step count and
/// that there is something to serve on.
fn configure(
    args: &Args,
    config: &StackFile<SimParams>,
) -> anyhow::Result<(EmulatorConfig, Vec<Fault>)> {
    let faults = args
        .faults
        .iter()
        .map(|f| parse_fault(f.trim(), args.stall_s))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut emulator_config = EmulatorConfig::utm_30lx();
    emulator_config.clock_offset_ms = args.clock_offset_ms;
    emulator_config.clock_drift = args.clock_drift;
    let params = &emulator_config.params;
    let profile = &config.sim.lidar;
    let steps = (params.amax - params.amin) as usize + 1;
    if profile.beams != steps {
        bail!(
            "the LIDAR profile has {} beams; the UTM-30LX has {steps} steps (AMIN..AMAX)",
            profile.beams
        );
    }
    if args.no_tcp && !args.pty && args.pty_link.is_none() {
        bail!("nothing to serve on: --no-tcp without --pty or --pty-link");
    }
    Ok((emulator_config, faults))
}

fn main() -> anyhow::Result<ExitCode> {
    mfnav_plumbing::init_logging();
    let args = Args::parse();
    let config: StackFile<SimParams> = StackFile::load_or_default(args.config.as_deref())?;
    let grid = mfnav_world::load_map(&args.map)
        .with_context(|| format!("loading map {}", args.map.display()))?;
    let (emulator_config, faults) = configure(&args, &config)?;
    let profile = &config.sim.lidar;
    if args.check {
        return Ok(ExitCode::SUCCESS);
    }
    let scan_times = match &args.scan_times {
        Some(path) => Some(
            std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?,
        ),
        None => None,
    };
    // Installs the SIGINT/SIGTERM handler before the server threads start.
    let _ = SignalHandler::termination_requested();

    let world = Arc::new(Mutex::new(World {
        grid,
        lidar: Lidar::new(profile.clone()),
        rng: Xoshiro256PlusPlus::seed_from_u64(sim_seed(args.seed) ^ 0x5C1B),
        poses: VecDeque::new(),
        clock: ClockFollower::default(),
        scan_times,
    }));
    let emulator = || {
        let w = world.clone();
        UrgEmulator::new(emulator_config.clone(), move |t: f64, p: &SensorParams| {
            scan_when_ready(&w, t, p)
        })
    };
    let epoch = Instant::now();
    let mut out = std::io::stdout();
    let mut handles: Vec<EmulatorHandle> = Vec::new();
    let tcp = if args.no_tcp {
        None
    } else {
        let server = TcpEmulatorServer::spawn(emulator(), args.tcp, epoch)
            .with_context(|| format!("listening on {}", args.tcp))?;
        writeln!(out, "tcp {}", server.addr())?;
        tracing::info!(addr = %server.addr(), "UTM-30LX emulator serving over TCP");
        handles.push(server.emulator().clone());
        Some(server)
    };
    let pty = if args.pty || args.pty_link.is_some() {
        let server = PtyEmulatorServer::spawn(emulator(), epoch).context("opening a pty")?;
        if let Some(link) = &args.pty_link {
            let _ = std::fs::remove_file(link);
            std::os::unix::fs::symlink(server.path(), link)
                .with_context(|| format!("linking {}", link.display()))?;
        }
        writeln!(out, "pty {}", server.path().display())?;
        tracing::info!(path = %server.path().display(), "UTM-30LX emulator serving on a pty");
        handles.push(server.emulator().clone());
        Some(server)
    } else {
        None
    };
    out.flush()?;

    let stack = Stack::open(&args.namespace, "urg-sim")?;
    let truth = stack.subscriber::<GroundTruth>()?;
    let mut waits = WaitLoop::new();
    let truth_in = waits.input(truth.listener(), None);
    waits.timer(Duration::from_millis(50));
    let mut next_fault = args.fault_every_s;
    let mut fault_index = 0;
    let exit = waits.try_run(|event| -> anyhow::Result<Control> {
        // A signal taken by a server thread does not interrupt this loop's
        // wait: looked at on every wake-up.
        if SignalHandler::termination_requested() {
            return Ok(Control::Stop);
        }
        let now_ns = epoch.elapsed().as_nanos() as u64;
        if event == LoopEvent::Ready(truth_in) {
            let mut w = world.lock().expect("world");
            truth.drain(|m| {
                // A restarted simulator starts its clock again.
                if w.poses.back().is_some_and(|&(t, _)| m.header.stamp_ns < t) {
                    w.poses.clear();
                    w.clock.reset();
                }
                w.clock.add(m.header.stamp_ns, now_ns);
                w.poses
                    .push_back((m.header.stamp_ns, pose_from_msg(&m.pose)));
                while w.poses.len() > 200 {
                    w.poses.pop_front();
                }
            })?;
        }
        let now_s = now_ns as f64 * 1e-9;
        if !faults.is_empty() && args.fault_every_s > 0.0 && now_s >= next_fault {
            let fault = faults[fault_index % faults.len()];
            fault_index += 1;
            next_fault += args.fault_every_s;
            tracing::warn!(?fault, "injecting a fault");
            for h in &handles {
                h.inject(fault);
            }
        }
        Ok(Control::Continue)
    })?;
    tracing::info!(?exit, "UTM-30LX emulator stopping");
    drop(tcp);
    if let Some(link) = &args.pty_link {
        let _ = std::fs::remove_file(link);
    }
    drop(pty);
    Ok(ExitCode::SUCCESS)
}
