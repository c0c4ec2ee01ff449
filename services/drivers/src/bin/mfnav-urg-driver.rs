//! `mfnav-urg-driver`: a Hokuyo SCIP 2.0 LIDAR (UTM-30LX, UTM-30LX-EW,
//! UST/UTM Ethernet models) as a driver process of the stack.
//!
//! Connects over TCP (default `192.168.0.10:10940`) or a serial device
//! (`--serial /dev/ttyACM0`), reads identity and geometry from the sensor
//! (`VV`, `PP`, `II`), synchronises clocks (`TM`), streams `ME` (ranges and
//! intensities; `MD` with `--no-intensities`) and publishes every scan as a
//! `LaserScan` on the stack's scan topic, like `mfnav-sim-driver` does.
//! Everything protocol-side (check sums, status codes, the 24-bit stamp,
//! the sensor-to-host clock filter, reconnection after a cable pull or a
//! sensor restart) is [`mfnav_scip::UrgClient`]'s.
//!
//! Stamps: the client maps the sensor's stamp to this process's clock with
//! the latency removed; `--clock-from odom` (the default) then maps that
//! onto the stack's clock, the clock the odometry is stamped on, with a
//! [`ClockFollower`] over the odometry's arrival times (`ground-truth`: the
//! simulator's ground truth; `none`: seconds since this process started).
//! Scans are dropped, with a warning, until that clock is known.
//!
//! No-returns (the sensor's error codes, values outside DMIN..DMAX, and
//! readings at or beyond `--range-max`) are published as `range_max + 1`.
//! SIGINT/SIGTERM stop the stream (`QT`) and end the process with 0.

#![forbid(unsafe_code)]

use anyhow::Context;
use clap::{Parser, ValueEnum};
use iceoryx2_bb_posix::signal::SignalHandler;
use ipc_types::{GroundTruth, LaserScan, Odometry};
use mfnav_drivers::clock::ClockFollower;
use mfnav_drivers::urg::{ScanMeta, fill_laser_scan};
use mfnav_geom::Pose2;
use mfnav_plumbing::{Control, LoopExit, Publisher, Stack, WaitLoop};
use mfnav_scip::{
    ClientConfig, Connector, DEFAULT_TCP_ADDRESS, ScanCommand, SerialConnector, TcpConnector,
    UrgClient,
};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Whose clock the published stamps are on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum ClockFrom {
    /// The odometry's (the robot base driver's or the simulator's).
    Odom,
    /// The simulator's ground truth.
    GroundTruth,
    /// This process's: nanoseconds since it started.
    None,
}

#[derive(Parser)]
#[command(
    version,
    about = "Hokuyo SCIP 2.0 LIDAR driver (UTM-30LX): publishes the stack's LaserScan"
)]
struct Args {
    /// Namespace of the stack's services.
    #[arg(long, default_value = ipc_types::DEFAULT_NAMESPACE)]
    namespace: String,
    /// The sensor's TCP address (Ethernet models).
    #[arg(long, default_value = DEFAULT_TCP_ADDRESS, conflicts_with = "serial")]
    tcp: SocketAddr,
    /// The sensor's serial device (USB models, e.g. /dev/ttyACM0); instead of TCP.
    #[arg(long)]
    serial: Option<PathBuf>,
    /// Pose of the sensor on the robot, `x,y,yaw` in base_link.
    #[arg(long, default_value = "0,0,0", allow_hyphen_values = true)]
    mount: Pose2,
    /// Longest range published as a reading, m (default: the sensor's DMAX).
    #[arg(long)]
    range_max: Option<f32>,
    /// Stream distances only (MD) instead of distances and intensities (ME).
    #[arg(long)]
    no_intensities: bool,
    /// Whose clock the stamps are on.
    #[arg(long, value_enum, default_value_t = ClockFrom::Odom)]
    clock_from: ClockFrom,
    /// No complete scan for this long is a stall (reported; reconnects).
    #[arg(long, default_value_t = 500)]
    stall_timeout_ms: u64,
    /// Least time between connection attempts.
    #[arg(long, default_value_t = 200)]
    reconnect_ms: u64,
    /// At exit, write the driver's added latency here (`-`: stdout), one
    /// published scan per line: when its last byte was read (s since the
    /// driver started) and the time from then to the sample being in
    /// shared memory (ns; decoding, conversion, publishing). What
    /// `mfnav bench` reports.
    #[arg(long)]
    latency_out: Option<PathBuf>,
    /// Only check the arguments, then exit (what `mfnav up --check` runs).
    #[arg(long)]
    check: bool,
}

fn main() -> anyhow::Result<ExitCode> {
    mfnav_plumbing::init_logging();
    let args = Args::parse();
    if let Some(r) = args.range_max
        && !(r.is_finite() && r > 0.0)
    {
        anyhow::bail!("--range-max {r}: a positive distance in metres");
    }
    if let Some(out) = &args.latency_out {
        mfnav_output::Output::new(out).check()?;
    }
    if args.check {
        return Ok(ExitCode::SUCCESS);
    }
    // Installs the SIGINT/SIGTERM handler before anything can block.
    let _ = SignalHandler::termination_requested();
    let mut config = ClientConfig {
        stall_timeout: Duration::from_millis(args.stall_timeout_ms.max(1)),
        reconnect_interval: Duration::from_millis(args.reconnect_ms),
        ..ClientConfig::default()
    };
    config.scan.command = if args.no_intensities {
        ScanCommand::Md
    } else {
        ScanCommand::Me
    };
    match &args.serial {
        Some(path) => run(&args, SerialConnector::new(path), config),
        None => run(&args, TcpConnector::new(args.tcp), config),
    }
}

/// The clock thread: follows the stack's clock from the arrival times of
/// the odometry (or ground truth) until `stop`. Returns whether it ended on
/// SIGINT/SIGTERM (the signal is then consumed here, not in the main loop).
fn follow_clock(
    namespace: String,
    from: ClockFrom,
    epoch: Instant,
    follower: Arc<Mutex<ClockFollower>>,
    stop: Arc<AtomicBool>,
) -> anyhow::Result<bool> {
    let stack = Stack::open(&namespace, "urg-driver-clock")?;
    let odom = stack.subscriber::<Odometry>()?;
    let truth = stack.subscriber::<GroundTruth>()?;
    let mut waits = WaitLoop::new();
    match from {
        ClockFrom::Odom => waits.input(odom.listener(), None),
        _ => waits.input(truth.listener(), None),
    };
    waits.timer(Duration::from_millis(100));
    let exit = waits.try_run(|_| -> anyhow::Result<Control> {
        if stop.load(Ordering::SeqCst) {
            return Ok(Control::Stop);
        }
        let now = epoch.elapsed().as_nanos() as u64;
        let mut f = follower.lock().expect("clock follower");
        match from {
            ClockFrom::Odom => odom.drain(|m| f.add(m.header.stamp_ns, now))?,
            _ => truth.drain(|m| f.add(m.header.stamp_ns, now))?,
        };
        Ok(Control::Continue)
    })?;
    Ok(exit != LoopExit::Stopped)
}

/// Logs the sensor clock's estimate (once calibrated, and again at stop
/// with the longer baseline): the drift of the sensor's timer against this
/// host, the latency from a scan's first step to its reception that the
/// stamps have removed, and how well the `TM` exchange pinned the offset.
fn log_sensor_clock<C: Connector>(client: &UrgClient<C>, latency: f64, when: &str) {
    let filter = client.clock_filter();
    let sync = client.last_sync();
    tracing::info!(
        drift_ppm = format_args!("{:.1}", (1.0 / filter.rate() - 1.0) * 1e6),
        latency_ms = format_args!("{:.3}", latency * 1e3),
        tm_uncertainty_ms = format_args!(
            "{:.3}",
            sync.map_or(f64::NAN, |s| s.anchor.uncertainty * 1e3)
        ),
        tm_best_round_trip_ms =
            format_args!("{:.3}", sync.map_or(f64::NAN, |s| s.best_round_trip * 1e3)),
        "sensor clock {when}"
    );
}

fn run<C: Connector>(args: &Args, connector: C, config: ClientConfig) -> anyhow::Result<ExitCode> {
    let stack = Stack::open(&args.namespace, "urg-driver")?;
    let scans: Publisher<LaserScan> = stack.publisher()?;
    let epoch = Instant::now();
    let follower = Arc::new(Mutex::new(ClockFollower::default()));
    let stop = Arc::new(AtomicBool::new(false));
    let clock_thread = (args.clock_from != ClockFrom::None).then(|| {
        let (ns, from, f, s) = (
            args.namespace.clone(),
            args.clock_from,
            follower.clone(),
            stop.clone(),
        );
        std::thread::spawn(move || match follow_clock(ns, from, epoch, f, s.clone()) {
            Ok(signalled) => {
                if signalled {
                    s.store(true, Ordering::SeqCst);
                }
            }
            Err(e) => tracing::error!("following the stack's clock: {e:#}"),
        })
    });

    let mut client = UrgClient::new(connector, config).with_epoch(epoch);
    let mut was_connected = false;
    let mut waiting_for_clock = false;
    let mut clock_reported = false;
    let mut published: u64 = 0;
    // `(read at, s; added latency, ns)` per published scan, when asked for.
    let mut latencies: Vec<(f64, u64)> = Vec::new();
    // `stop`: set by the clock thread when the signal woke it instead.
    while !SignalHandler::termination_requested() && !stop.load(Ordering::SeqCst) {
        let scan = match client.next_scan() {
            Ok(scan) => scan,
            Err(e) => {
                // The client reconnects by itself on the next call.
                tracing::warn!("LIDAR: {e}");
                was_connected &= client.is_connected();
                clock_reported &= client.is_connected();
                continue;
            }
        };
        let Some(params) = client.params().cloned() else {
            continue;
        };
        if !was_connected {
            was_connected = true;
            let id = client.identity();
            tracing::info!(
                model = %params.model,
                product = id.map(|v| v.product.as_str()).unwrap_or(""),
                serial = id.map(|v| v.serial.as_str()).unwrap_or(""),
                steps = scan.ranges_m.len(),
                scan_hz = 1.0 / params.scan_period(),
                "LIDAR streaming"
            );
        }
        if !clock_reported && let Some(latency) = client.clock_filter().latency() {
            clock_reported = true;
            log_sensor_clock(&client, latency, "calibrated");
        }
        let local_ns = (scan.host_time.max(0.0) * 1e9) as u64;
        let stamp_ns = if args.clock_from == ClockFrom::None {
            Some(local_ns)
        } else {
            follower.lock().expect("clock follower").to_remote(local_ns)
        };
        let Some(stamp_ns) = stamp_ns else {
            if !waiting_for_clock {
                waiting_for_clock = true;
                tracing::warn!(clock = ?args.clock_from, "the stack's clock is not known yet: scans dropped");
            }
            continue;
        };
        waiting_for_clock = false;
        let dmax = params.dmax as f32 / 1000.0;
        let meta = ScanMeta {
            stamp_ns,
            mount: args.mount,
            range_min: params.dmin as f32 / 1000.0,
            range_max: args.range_max.map_or(dmax, |r| r.min(dmax)),
            scan_time: params.scan_period() as f32,
        };
        scans
            .try_publish_with(|m| fill_laser_scan(&scan, &meta, m))?
            .context("publishing a scan")?;
        published += 1;
        if args.latency_out.is_some() && latencies.len() < MAX_LATENCY_SAMPLES {
            let added = (client.now() - scan.received_at).max(0.0);
            latencies.push((scan.received_at, (added * 1e9) as u64));
        }
    }
    stop.store(true, Ordering::SeqCst);
    if let Some(latency) = client.clock_filter().latency() {
        log_sensor_clock(&client, latency, "at stop");
    }
    if client.is_connected() {
        let _ = client.stop();
    }
    if let Some(t) = clock_thread {
        let _ = t.join();
    }
    tracing::info!(published, "LIDAR driver stopping");
    if let Some(out) = &args.latency_out {
        let text: String = latencies
            .iter()
            .map(|(at, ns)| format!("{at:.6} {ns}\n"))
            .collect();
        mfnav_output::Output::new(out).write(text)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The most scans `--latency-out` keeps (7 hours at 40 Hz).
const MAX_LATENCY_SAMPLES: usize = 1_000_000;
