//! Running the measurements: the transport ping-pongs and the pipeline runs.

use crate::args::*;
use crate::children::*;
use crate::machine::*;
use crate::payload::PayloadKind;
use crate::results::*;
use crate::stats::Stats;
use crate::transport::Transport;
use crate::{pipeline, report, stats, transport};
use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use mfnav_plumbing::Wake;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// Runs the measurements and returns the report (no output files).
pub fn measure(args: &BenchArgs) -> anyhow::Result<Report> {
    let bin_dir = match &args.bin_dir {
        Some(d) => d.clone(),
        None => default_bin_dir()?,
    };
    let endpoint = bin_dir.join(ENDPOINT_BIN);
    if !endpoint.exists() {
        bail!(
            "{} not found; build it with `cargo build -p mfnav-bench` (same profile) or pass --bin-dir",
            endpoint.display()
        );
    }
    let iterations = args
        .iterations
        .unwrap_or(if args.quick { 300 } else { 10_000 });
    let warmup = args.warmup.unwrap_or(if args.quick { 50 } else { 1000 });
    let pipeline_seconds = args
        .pipeline_seconds
        .unwrap_or(if args.quick { 3.0 } else { 30.0 });
    let pipeline_warmup_seconds =
        args.pipeline_warmup_seconds
            .unwrap_or(if args.quick { 1.0 } else { 2.0 });
    let cpus = mfnav_plumbing::allowed_cpus();
    let scan_hz = 40.0;
    let machine_start = machine_info();
    let base_ns = unique_namespace("bench");
    let tmp = std::env::temp_dir().join(format!("mfnav-{base_ns}"));
    std::fs::create_dir_all(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    let _cleanup = RemoveDir(tmp.clone());

    let runs = planned_runs(args);
    let periodic_runs = planned_periodic_runs(args);
    let periodic_seconds = args
        .periodic_seconds
        .unwrap_or(if args.quick { 2.0 } else { 20.0 });
    let periodic = Periodic {
        samples: (periodic_seconds * scan_hz).round().max(2.0) as u64,
        // The predictor learns from a few samples; a second of 40 Hz.
        warmup: scan_hz as u64,
        period_us: (1e6 / scan_hz).round() as u64,
    };
    let pipeline_scans = (pipeline_seconds * scan_hz).round() as u64;
    let pipeline_warmup = (pipeline_warmup_seconds * scan_hz).round() as u64;
    let particle_runs = if args.no_pipeline {
        Vec::new()
    } else {
        args.particles.clone()
    };
    let total_steps = runs.len() as u64 * (iterations + warmup)
        + (args.pipeline_wake.len().saturating_sub(1) * particle_runs.len()) as u64
            * (pipeline_scans + pipeline_warmup)
        + periodic_runs.len() as u64 * (periodic.samples + periodic.warmup)
        + particle_runs.len() as u64 * (pipeline_scans + pipeline_warmup);
    let bar = progress_bar(total_steps);

    // Killed with the benchmark (dropped children are stopped).
    let _hogs = if args.hog {
        start_hogs(&endpoint, &cpus)?
    } else {
        Vec::new()
    };
    let mut base = 0u64;
    let ctx = RunContext {
        bar: &bar,
        dir: &tmp,
        base_ns: &base_ns,
        cpus: &cpus,
    };
    let pingpong = Counts {
        iterations,
        warmup,
        period_us: None,
    };
    let mut transports = measure_transports(&ctx, &endpoint, &runs, pingpong, &mut base)?;
    let periodic_counts = Counts {
        iterations: periodic.samples,
        warmup: periodic.warmup,
        period_us: Some(periodic.period_us),
    };
    transports.extend(measure_transports(
        &ctx,
        &endpoint,
        &periodic_runs,
        periodic_counts,
        &mut base,
    )?);
    let mut pipeline = PipelineReport {
        stage_definitions: pipeline::STAGES
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        runs: Vec::new(),
    };
    let world = match &args.world {
        Some(w) => w.clone(),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/worlds/fmt-course"),
    };
    for (n, wake) in particle_runs
        .iter()
        .flat_map(|&n| args.pipeline_wake.iter().map(move |&w| (n, w)))
    {
        bar.set_message(format!("pipeline {n} particles, {wake} wake-up"));
        let run = PipelineRunner {
            bin_dir: &bin_dir,
            world: &world,
            dir: &tmp,
            particles: n,
            mode: args.estimator_mode,
            sched: args.pipeline_sched,
            scans: pipeline_scans,
            warmup: pipeline_warmup,
            wake,
        };
        let r = run
            .execute(&bar, base)
            .with_context(|| format!("pipeline with {n} particles, {wake} wake-up"))?;
        pipeline.runs.push(r);
        base += pipeline_scans + pipeline_warmup;
        bar.set_position(base);
    }
    let driver = if args.no_driver {
        None
    } else {
        bar.set_message("LIDAR driver");
        let run = crate::driver::DriverRunner {
            bin_dir: &bin_dir,
            world: &world,
            dir: &tmp,
            seconds: pipeline_seconds,
            warmup: pipeline_warmup_seconds,
        };
        Some(run.execute().context("LIDAR driver")?)
    };
    bar.finish_and_clear();
    let pipeline = with_derived_hops(pipeline, &transports);
    let mut machine = machine_start;
    machine.loadavg_end = loadavg();
    let mut report = Report {
        machine,
        settings: Settings {
            quick: args.quick,
            iterations,
            warmup,
            cpus: cpus.iter().take(2).copied().collect(),
            estimator_mode: args.estimator_mode,
            pipeline_sched: args.pipeline_sched,
            scan_hz,
            periodic_seconds,
            hog: args.hog,
            pipeline_seconds,
            pipeline_warmup_seconds,
        },
        transports,
        pipeline,
        driver,
        targets: Vec::new(),
    };
    report.targets = report::check_targets(&report);
    Ok(report)
}

/// `pipeline` with the derived per-process medians, the hop of each run's
/// wake-up measured in the same benchmark taken as the hop: the
/// `plumbing-event` one-way scan median (ping-pong) for event runs, the
/// `plumbing-predictive` periodic median for predictive ones (when measured).
fn with_derived_hops(
    mut pipeline: PipelineReport,
    transports: &[TransportResult],
) -> PipelineReport {
    let hop = |name: &str, method: &str| {
        transports
            .iter()
            .find(|t| {
                t.name == name
                    && t.payload == "scan1081"
                    && t.pinning == "separate"
                    && t.method == method
            })
            .map(|t| t.stats.p50_ns)
    };
    for run in &mut pipeline.runs {
        let h = match run.wake.as_str() {
            "event" => hop("plumbing-event", "oneway"),
            "predictive" => hop("plumbing-predictive", "periodic"),
            _ => None,
        };
        if let Some(h) = h {
            pipeline::derive_p50(run, h);
        }
    }
    pipeline
}

/// What every run of one benchmark shares.
struct RunContext<'a> {
    bar: &'a ProgressBar,
    dir: &'a Path,
    base_ns: &'a str,
    cpus: &'a [usize],
}

/// One `nice -n 19` busy loop per CPU.
fn start_hogs(
    endpoint: &Path,
    cpus: &[usize],
) -> anyhow::Result<Vec<mfnav_plumbing::ChildProcess>> {
    let mut hogs = Vec::new();
    for &cpu in cpus {
        let mut cmd = Command::new("nice");
        cmd.args(["-n", "19"])
            .arg(endpoint)
            .args(["hog", "--cpu", &cpu.to_string()]);
        let mut hog = spawn("hog", cmd).context("starting a CPU hog (nice from coreutils)")?;
        expect_line(&mut hog, "hog", "ready", Duration::from_secs(10))?;
        hogs.push(hog);
    }
    Ok(hogs)
}

/// The periodic runs' sizes.
struct Periodic {
    samples: u64,
    warmup: u64,
    period_us: u64,
}

/// Iterations of each run of a kind; `period_us` makes them periodic.
#[derive(Clone, Copy)]
struct Counts {
    iterations: u64,
    warmup: u64,
    period_us: Option<u64>,
}

/// The transport runs, in order; `base` counts the progress steps done.
fn measure_transports(
    ctx: &RunContext<'_>,
    endpoint: &Path,
    runs: &[(Transport, PayloadKind, Pinning)],
    counts: Counts,
    base: &mut u64,
) -> anyhow::Result<Vec<TransportResult>> {
    let Counts {
        iterations,
        warmup,
        period_us,
    } = counts;
    let (bar, cpus, base_ns, tmp) = (ctx.bar, ctx.cpus, ctx.base_ns, ctx.dir);
    let mut transports = Vec::new();
    for (k, &(t, p, pin)) in runs.iter().enumerate() {
        let (a, b) = match pin {
            Pinning::Separate if cpus.len() >= 2 => (cpus[0], cpus[1]),
            Pinning::Separate => {
                note(
                    bar,
                    &format!("only one CPU available: skipping {t} {p} separate"),
                );
                *base += iterations + warmup;
                continue;
            }
            Pinning::Same => (cpus[cpus.len() - 1], cpus[cpus.len() - 1]),
        };
        bar.set_message(format!("{t} {p} {}", pin.as_str()));
        let run = TransportRun {
            endpoint,
            namespace: format!("{base_ns}.{k}"),
            dir: tmp,
            transport: t,
            payload: p,
            pinning: pin,
            cpus: (a, b),
            iterations,
            warmup,
            period_us,
        };
        let results = run
            .execute(bar, *base)
            .with_context(|| format!("transport {t}, payload {p}, pinning {}", pin.as_str()))?;
        transports.extend(results);
        *base += iterations + warmup;
        bar.set_position(*base);
    }

    Ok(transports)
}

fn progress_bar(total: u64) -> ProgressBar {
    let target = if std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let bar = ProgressBar::with_draw_target(Some(total), target);
    if let Ok(style) =
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {percent:>3}% {msg}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

/// A line for the user, above the bar (or on stderr when the bar is hidden).
fn note(bar: &ProgressBar, msg: &str) {
    if bar.is_hidden() {
        eprintln!("{msg}");
    } else {
        bar.println(msg);
    }
}

/// The directory of the current executable (its parent for test binaries in `deps/`).
fn default_bin_dir() -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("locating the current executable")?;
    let mut dir = exe
        .parent()
        .context("the executable has no directory")?
        .to_path_buf();
    if dir.file_name().is_some_and(|n| n == "deps") && !dir.join(ENDPOINT_BIN).exists() {
        dir.pop();
    }
    Ok(dir)
}

struct RemoveDir(PathBuf);

impl Drop for RemoveDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

struct TransportRun<'a> {
    endpoint: &'a Path,
    namespace: String,
    dir: &'a Path,
    transport: Transport,
    payload: PayloadKind,
    pinning: Pinning,
    cpus: (usize, usize),
    iterations: u64,
    warmup: u64,
    period_us: Option<u64>,
}

impl TransportRun<'_> {
    fn command(&self, role: &str, cpu: usize, addr: Option<&str>, out: &Path) -> Command {
        let mut cmd = Command::new(self.endpoint);
        cmd.arg("transport")
            .args(["--role", role])
            .args(["--transport", self.transport.as_str()])
            .args(["--payload", payload_arg(self.payload)])
            .args(["--namespace", &self.namespace])
            .args(["--iterations", &self.iterations.to_string()])
            .args(["--warmup", &self.warmup.to_string()])
            .args(["--cpu", &cpu.to_string()])
            .arg("--out")
            .arg(out);
        if self.pinning == Pinning::Same {
            cmd.arg("--yield-cpu");
        }
        if let Some(us) = self.period_us {
            cmd.args(["--period-us", &us.to_string()]);
        }
        if let Some(a) = addr {
            cmd.args(["--addr", a]);
        }
        quiet(cmd)
    }

    fn execute(&self, bar: &ProgressBar, base: u64) -> anyhow::Result<Vec<TransportResult>> {
        let tag = format!(
            "{}-{}-{}{}",
            self.transport.as_str(),
            self.payload.as_str(),
            self.pinning.as_str(),
            if self.period_us.is_some() {
                "-periodic"
            } else {
                ""
            }
        );
        let ping_out = self.dir.join(format!("{tag}-ping"));
        let pong_out = self.dir.join(format!("{tag}-pong"));
        let sock = self.dir.join(format!("{tag}.sock"));
        let sock = sock.to_string_lossy().to_string();
        let pong_addr = (self.transport == Transport::UdsBincode).then_some(sock.as_str());
        // The bridge row: two iceoryx2 roots joined by two bridges; the
        // receiver in the second root, the sender in the first.
        let (mut pong_cmd, mut ping_env) = (
            self.command("pong", self.cpus.1, pong_addr, &pong_out),
            None,
        );
        let _bridges = if self.transport == Transport::Bridge {
            let bridges = BridgePair::start(self.endpoint, self.dir, &self.namespace)?;
            pong_cmd.env(mfnav_plumbing::ICEORYX2_CONFIG_ENV, &bridges.remote_root);
            ping_env = Some(bridges.local_root.clone());
            Some(bridges)
        } else {
            None
        };
        let mut pong = spawn("pong", pong_cmd).context("starting the pong endpoint")?;
        let ready = expect_line(&mut pong, "pong endpoint", "ready", Duration::from_secs(30))?;
        let udp_port = ready.split_whitespace().nth(1).map(str::to_string);
        let ping_addr = match self.transport {
            Transport::UdsBincode => Some(sock.clone()),
            Transport::UdpBincode | Transport::ZenohTcp | Transport::ZenohShm => udp_port,
            _ => None,
        };
        let mut ping_cmd = self.command("ping", self.cpus.0, ping_addr.as_deref(), &ping_out);
        if let Some(root) = &ping_env {
            ping_cmd.env(mfnav_plumbing::ICEORYX2_CONFIG_ENV, root);
        }
        let mut ping = spawn("ping", ping_cmd).context("starting the ping endpoint")?;
        follow(
            &mut ping,
            "ping endpoint",
            bar,
            base,
            Duration::from_secs(60),
        )?;
        expect_success(&mut ping, "ping endpoint")?;
        expect_success(&mut pong, "pong endpoint")?;

        let half_rtt = transport::read_samples(&ping_out.with_extension("rtt"))?;
        let mut oneway = transport::read_samples(&ping_out.with_extension("oneway"))?;
        oneway.extend(transport::read_samples(&pong_out.with_extension("oneway"))?);
        let cpu_path = pong_out.with_extension("cpu");
        let cpu_percent = std::fs::read_to_string(&cpu_path)
            .ok()
            .and_then(|t| t.trim().parse::<f64>().ok());
        let make = |method: &str, samples: &[u64]| {
            let h = stats::histogram(samples);
            TransportResult {
                name: self.transport.as_str().to_string(),
                payload: self.payload.as_str().to_string(),
                payload_bytes: self.transport.payload_bytes(self.payload),
                wakeup: self.transport.wakeup().to_string(),
                pinning: self.pinning.as_str().to_string(),
                method: method.to_string(),
                cpu_percent,
                stats: Stats::of(&h),
                curve: stats::percentile_curve(&h),
            }
        };
        if self.period_us.is_some() {
            return Ok(vec![make("periodic", &oneway)]);
        }
        Ok(vec![make("half_rtt", &half_rtt), make("oneway", &oneway)])
    }
}

/// The two `mfnav bridge` processes of the bridge row, each in an iceoryx2
/// root of its own (a configuration file naming its root directory and
/// prefix), joined over loopback TCP; stopped (SIGTERM) when dropped.
struct BridgePair {
    local_root: PathBuf,
    remote_root: PathBuf,
    _local: mfnav_plumbing::ChildProcess,
    _remote: mfnav_plumbing::ChildProcess,
}

impl BridgePair {
    fn start(endpoint: &Path, dir: &Path, namespace: &str) -> anyhow::Result<Self> {
        let mfnav = endpoint.with_file_name("mfnav");
        if !mfnav.exists() {
            bail!(
                "{} not found (the bridge row runs `mfnav bridge`); build it: \
                 cargo build -p mfnav (same profile as the benchmark)",
                mfnav.display()
            );
        }
        let root = |side: &str| {
            mfnav_plumbing::write_own_iceoryx2_root(dir, side)
                .with_context(|| format!("writing an iceoryx2 root in {}", dir.display()))
        };
        // Short names: the root holds Unix sockets (see the function).
        let (local_root, remote_root) = (root("i2a")?, root("i2b")?);
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .context("finding a free loopback port for the bridges")?
            .port();
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let bridge = |root: &Path, args: &[&str]| {
            let mut cmd = Command::new(&mfnav);
            cmd.args(["bridge", "--namespace", namespace])
                .args(args)
                .args(["--no-multicast", "--report-s", "0"])
                .env(mfnav_plumbing::ICEORYX2_CONFIG_ENV, root);
            spawn("bridge", quiet(cmd)).context("starting a bridge")
        };
        let local = bridge(&local_root, &["--out", "scan", "--listen", &endpoint])?;
        let remote = bridge(&remote_root, &["--in", "scan", "--connect", &endpoint])?;
        Ok(BridgePair {
            local_root,
            remote_root,
            _local: local,
            _remote: remote,
        })
    }
}

fn payload_arg(p: PayloadKind) -> &'static str {
    match p {
        PayloadKind::Scan => "scan",
        PayloadKind::Blob64k => "blob64k",
        PayloadKind::Blob1m => "blob1m",
    }
}

struct PipelineRunner<'a> {
    bin_dir: &'a Path,
    world: &'a Path,
    dir: &'a Path,
    particles: usize,
    mode: EstimatorMode,
    sched: Sched,
    scans: u64,
    warmup: u64,
    wake: Wake,
}

/// Makes `cmd`'s process run under `SCHED_FIFO` when asked.
#[allow(unsafe_code)]
fn with_sched(mut cmd: Command, sched: Sched) -> Command {
    if sched == Sched::Fifo {
        use std::os::unix::process::CommandExt;
        // SAFETY: the hook only calls sched_setscheduler(2), which is
        // async-signal-safe, between fork and exec.
        unsafe {
            cmd.pre_exec(|| {
                let param = libc::sched_param { sched_priority: 20 };
                if libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
    }
    cmd
}

impl PipelineRunner<'_> {
    fn bin(&self, name: &str) -> anyhow::Result<Command> {
        let p = self.bin_dir.join(name);
        if !p.exists() {
            bail!(
                "{} not found; build the stack first: \
                 cargo build -p mfnav-drivers -p mfnav-estimator -p mfnav-navigator (same profile)",
                p.display()
            );
        }
        let mut cmd = Command::new(p);
        if std::env::var_os("RUST_LOG").is_none() {
            // Their warnings at start-up (a deadline before the first pose) are expected.
            cmd.env("RUST_LOG", "error");
        }
        Ok(with_sched(cmd, self.sched))
    }

    fn execute(&self, bar: &ProgressBar, base: u64) -> anyhow::Result<pipeline::PipelineRun> {
        let tag = format!("{}-{}", self.particles, self.wake);
        let ns = unique_namespace(&format!("pipe{tag}"));
        let config = self.dir.join(format!("pipeline-{tag}.toml"));
        std::fs::write(
            &config,
            format!(
                "[estimator]\nmode = \"{}\"\n\n[estimator.pose]\nparticles = {}\n",
                self.mode.as_str(),
                self.particles
            ),
        )?;
        let map = self.world.join("map.yaml");
        let waypoints = self.world.join("waypoints.yaml");
        for f in [&map, &waypoints] {
            if !f.exists() {
                bail!("{} not found (pass --world)", f.display());
            }
        }
        let start = "0,0,1.5707963267948966";
        let out = self.dir.join(format!("pipeline-{tag}.json"));

        let mut observer = {
            let mut cmd = Command::new(self.bin_dir.join(ENDPOINT_BIN));
            cmd.arg("observe")
                .args(["--namespace", &ns])
                .args(["--scans", &self.scans.to_string()])
                .args(["--warmup", &self.warmup.to_string()])
                .arg("--out")
                .arg(&out);
            spawn("observer", with_sched(quiet(cmd), self.sched)).context(
                "starting the observer (with --pipeline-sched fifo: needs root or CAP_SYS_NICE)",
            )?
        };
        expect_line(&mut observer, "observer", "ready", Duration::from_secs(30))?;

        let mut est = self.bin("mfnav-estimator")?;
        est.args(["--namespace", &ns])
            .arg("--config")
            .arg(&config)
            .arg("--map")
            .arg(&map)
            .arg("--waypoints")
            .arg(&waypoints)
            .args(["--start", start])
            // The inputs that start each process's cycle: the estimator's
            // scan, the navigator's pose (odometry and scans are kept).
            .args(["--wake", &format!("scan={}", self.wake)]);
        let mut nav = self.bin("mfnav-navigator")?;
        nav.args(["--namespace", &ns])
            .arg("--config")
            .arg(&config)
            .args(["--wake", &format!("pose={}", self.wake)]);
        let mut drv = self.bin("mfnav-sim-driver")?;
        drv.args(["--namespace", &ns])
            .arg("--config")
            .arg(&config)
            .arg("--map")
            .arg(&map)
            .args(["--start", start])
            .args(["--mode", "realtime"]);
        // Consumers first, the driver (whose clock starts the run) last.
        let mut estimator = spawn("mfnav-estimator", est).context("starting the estimator")?;
        let mut navigator = spawn("mfnav-navigator", nav).context("starting the navigator")?;
        let mut driver = spawn("mfnav-sim-driver", drv).context("starting the sim driver")?;

        // CPU of each stack process over the recorded scans: from the first
        // progress line past the warm-up to the observer's end.
        let pids = [
            ("mfnav-sim-driver", driver.pid()),
            ("mfnav-estimator", estimator.pid()),
            ("mfnav-navigator", navigator.pid()),
        ];
        let cpu_now = || {
            let t = std::time::Instant::now();
            pids.map(|(_, pid)| process_cpu_ns(pid)).map(|c| (t, c))
        };
        let mut cpu_start = None;
        let warmup = self.warmup;
        let result = follow_with(
            &mut observer,
            "observer",
            bar,
            base,
            Duration::from_secs(30),
            |n| {
                if n >= warmup && cpu_start.is_none() {
                    cpu_start = Some(cpu_now());
                }
            },
        )
        .and_then(|_| expect_success(&mut observer, "observer"));
        let cpu_end = cpu_now();
        let mut cpu_percent = std::collections::BTreeMap::new();
        if let Some(start) = cpu_start {
            for (k, (name, _)) in pids.iter().enumerate() {
                let ((t0, c0), (t1, c1)) = (start[k], cpu_end[k]);
                if let (Some(c0), Some(c1)) = (c0, c1) {
                    let wall = (t1 - t0).as_nanos().max(1) as f64;
                    cpu_percent.insert(
                        name.to_string(),
                        100.0 * c1.saturating_sub(c0) as f64 / wall,
                    );
                }
            }
        }
        // Every process of the run ends here, whatever happened.
        let grace = Duration::from_secs(5);
        let statuses = [
            ("mfnav-sim-driver", driver.terminate(grace)),
            ("mfnav-navigator", navigator.terminate(grace)),
            ("mfnav-estimator", estimator.terminate(grace)),
        ];
        result?;
        for (name, s) in statuses {
            // Exit codes 0 (course finished) and the signal-ended exits are fine.
            if s.code().is_some_and(|c| c != 0) {
                note(
                    bar,
                    &format!("note: {name} exited with {s} during the pipeline run"),
                );
            }
        }
        let records: Vec<pipeline::ScanRecord> = serde_json::from_slice(
            &std::fs::read(&out).with_context(|| format!("reading {}", out.display()))?,
        )?;
        let mut run = pipeline::analyse(self.particles, &records, self.warmup, self.scans);
        run.wake = self.wake.to_string();
        run.cpu_percent = cpu_percent;
        Ok(run)
    }
}
