//! `mfnav bridge`: chosen topics of a stack between iceoryx2 and Zenoh, for
//! operator stations and processes on other computers.
//!
//! One bridge runs beside a stack on each host. It forwards the topics its
//! descriptor lists under `[[out]]` from the stack's shared memory to Zenoh
//! (key `mfnav/<namespace>/<topic>`) and publishes the `[[in]]` topics it
//! receives from Zenoh into its own host's stack, where `mfnav echo`,
//! `mfnav view`, `mfnav record` and every other process read them as local
//! samples. The payload is the message's bytes as in shared memory; a type
//! tag (versioned name, size, layout fingerprint) travels with each sample
//! and a receiver built against another layout refuses it naming both
//! ([`wire`]).
//!
//! The bridge is a separate process and an ordinary subscriber: the stack's
//! overwrite-oldest buffers mean it can never block or slow the stack, and
//! a congested or cut link drops samples instead of waiting
//! ([`outbound`]). Commands from the network (`cmd_vel`, `waypoints`) are
//! refused unless the descriptor sets `allow_commands` ([`config`]).

#![deny(unsafe_code)]

pub mod config;
pub mod inbound;
pub mod outbound;
pub mod rate;
pub mod session;
pub mod wire;

use anyhow::Context as _;
use config::{BridgeConfig, Mode, RawConfig, RawIn, RawOut};
use ipc_types::with_message_type;
use mfnav_plumbing::{Control, LoopEvent, Stack, WaitLoop, with_termination_signals_blocked};
use outbound::{Forwarder, Outgoing};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Arguments of `mfnav bridge`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct BridgeArgs {
    /// The bridge's descriptor (TOML: namespace, `[zenoh]`, `[[out]]`,
    /// `[[in]]`); the flags below are laid over it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Namespace of the local stack (overrides the descriptor's).
    #[arg(long)]
    pub namespace: Option<String>,
    /// A topic to send out, optionally with a rate limit: `pose`, `particles@1`.
    #[arg(long = "out", value_name = "TOPIC[@HZ]")]
    pub outgoing: Vec<String>,
    /// A topic to take in, optionally from another namespace's key:
    /// `pose`, `pose@robot1`.
    #[arg(long = "in", value_name = "TOPIC[@NAMESPACE]")]
    pub incoming: Vec<String>,
    /// How to wait for a topic sent out: `TOPIC=STRATEGY` (event,
    /// predictive, adaptive, busy; as a stack process's `--wake`).
    #[arg(long = "wake", value_name = "TOPIC=STRATEGY", value_parser = mfnav_plumbing::wake::parse_choice)]
    pub wake: Vec<(String, mfnav_plumbing::Wake)>,
    /// Zenoh mode (overrides the descriptor's).
    #[arg(long, value_parser = ["peer", "client"])]
    pub mode: Option<String>,
    /// A Zenoh endpoint to listen on (`tcp/0.0.0.0:7447`); repeatable.
    #[arg(long)]
    pub listen: Vec<String>,
    /// A Zenoh endpoint to connect to (a peer or a router); repeatable.
    #[arg(long)]
    pub connect: Vec<String>,
    /// No multicast scouting (peers only through `--connect`/`--listen`).
    #[arg(long)]
    pub no_multicast: bool,
    /// Take in commands (cmd_vel, waypoints) from the network.
    #[arg(long)]
    pub allow_commands: bool,
    /// Seconds between status lines (counters per topic); 0: only at the end.
    #[arg(long, default_value_t = 10.0)]
    pub report_s: f64,
    /// Status lines as JSON objects on stdout instead of log lines.
    #[arg(long)]
    pub json: bool,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// Only read and check the descriptor, then exit.
    #[arg(long)]
    pub check: bool,
    /// Print every topic's key and type tag (what a receiver in another
    /// language must match), then exit.
    #[arg(long)]
    pub tags: bool,
}

/// `mfnav-bridge` as a process of a stack (a descriptor's `[[process]]`
/// with `binary = "mfnav-bridge"`): its arguments are [`BridgeArgs`].
pub fn run_from<I, T>(args: I) -> anyhow::Result<std::process::ExitCode>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    #[derive(clap::Parser)]
    #[command(name = "mfnav-bridge")]
    struct Cli {
        #[command(flatten)]
        bridge: BridgeArgs,
    }
    use clap::Parser as _;
    mfnav_plumbing::init_logging();
    bridge(Cli::parse_from(args).bridge).map(|()| std::process::ExitCode::SUCCESS)
}

/// The descriptor with the command line's flags laid over it, checked.
pub fn resolve(args: &BridgeArgs) -> anyhow::Result<BridgeConfig> {
    let (mut raw, origin) = match &args.config {
        Some(path) => (RawConfig::load(path)?, path.display().to_string()),
        None => (RawConfig::default(), "the command line".to_string()),
    };
    if let Some(ns) = &args.namespace {
        raw.namespace = Some(ns.clone());
    }
    for o in &args.outgoing {
        let (topic, rate) = match o.split_once('@') {
            Some((t, r)) => {
                let hz = r
                    .parse::<f64>()
                    .with_context(|| format!("--out {o}: {r:?} is not a rate in Hz"))?;
                (t, Some(hz))
            }
            None => (o.as_str(), None),
        };
        raw.outgoing.push(RawOut {
            topic: topic.to_string(),
            max_rate_hz: rate,
            wake: None,
        });
    }
    for (topic, wake) in &args.wake {
        let Some(route) = raw.outgoing.iter_mut().rev().find(|o| &o.topic == topic) else {
            anyhow::bail!("--wake {topic}={wake}: {topic} is not sent out (--out {topic})");
        };
        route.wake = Some(wake.as_str().to_string());
    }
    for i in &args.incoming {
        let (topic, from) = match i.split_once('@') {
            Some((t, ns)) => (t, Some(ns.to_string())),
            None => (i.as_str(), None),
        };
        raw.incoming.push(RawIn {
            topic: topic.to_string(),
            from_namespace: from,
        });
    }
    match args.mode.as_deref() {
        Some("client") => raw.zenoh.mode = Mode::Client,
        Some(_) => raw.zenoh.mode = Mode::Peer,
        None => {}
    }
    raw.zenoh.listen.extend(args.listen.iter().cloned());
    raw.zenoh.connect.extend(args.connect.iter().cloned());
    if args.no_multicast {
        raw.zenoh.multicast_scouting = Some(false);
    }
    raw.allow_commands |= args.allow_commands;
    Ok(BridgeConfig::check(raw, &origin)?)
}

/// Runs `mfnav bridge` until SIGINT/SIGTERM (or `--duration-s`).
pub fn bridge(args: BridgeArgs) -> anyhow::Result<()> {
    if args.tags {
        let ns = args
            .namespace
            .as_deref()
            .unwrap_or(ipc_types::DEFAULT_NAMESPACE);
        for t in ipc_types::Topic::ALL {
            let tag = with_message_type!(t, M => wire::TypeTag::of::<M>());
            println!("{} {} {}", t, wire::key_expr(ns, t), tag.encode());
        }
        return Ok(());
    }
    let config = resolve(&args)?;
    if args.check {
        println!(
            "bridge of {:?}: out {:?}, in {:?}, zenoh {} (listen {:?}, connect {:?})",
            config.namespace,
            config.out_topics(),
            config.in_topics(),
            config.zenoh.mode.as_str(),
            config.zenoh.listen,
            config.zenoh.connect
        );
        return Ok(());
    }
    let stack = Stack::open(&config.namespace, "mfnav-bridge")?;
    // Zenoh's runtime threads and the publishing thread are started with
    // SIGINT/SIGTERM blocked, so those signals reach this thread's wait
    // loop (which ends on them) and no other.
    let (session, incoming) = with_termination_signals_blocked(|| {
        let session = session::open(&config.zenoh)?;
        let incoming = inbound::Incoming::start(&session, &config.namespace, &config.incoming)?;
        anyhow::Ok((session, incoming))
    })?;
    let mut forwarders: Vec<Box<dyn Outgoing>> = Vec::new();
    for o in &config.outgoing {
        forwarders.push(with_message_type!(o.topic, M => Box::new(
            Forwarder::<M>::new(&stack, &session, o.max_rate_hz, o.wake)?)));
    }
    tracing::info!(
        namespace = %config.namespace,
        zid = %session.zid(),
        mode = config.zenoh.mode.as_str(),
        out = ?config.out_topics(),
        r#in = ?config.in_topics(),
        "bridge up"
    );

    let exit = serve(&config, &args, &forwarders, &incoming);
    let stopped = incoming.stop();
    drop(forwarders);
    use zenoh::Wait as _;
    // Zenoh waits up to 10 s for its links to close; a dead link (a cut
    // cable) would hold the exit that long. The local side is already
    // released (ports dropped), so give the close one second.
    let (closed_tx, closed_rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = session.close().wait();
        let _ = closed_tx.send(());
    });
    if closed_rx.recv_timeout(Duration::from_secs(1)).is_err() {
        tracing::info!("the Zenoh session did not close within 1 s (a dead link?); exiting");
    }
    exit?;
    stopped
}

/// The forwarding loop, until a signal or the duration limit; writes the
/// final status line.
fn serve(
    config: &BridgeConfig,
    args: &BridgeArgs,
    forwarders: &[Box<dyn Outgoing>],
    incoming: &inbound::Incoming,
) -> anyhow::Result<()> {
    let mut waits = WaitLoop::new();
    let inputs: Vec<usize> = forwarders.iter().map(|f| f.attach(&mut waits)).collect();
    // A tick for the status lines and the duration limit.
    let tick = waits.timer(Duration::from_millis(100));
    let started = Instant::now();
    let mut last_report = Instant::now();
    let report_every = (args.report_s > 0.0).then(|| Duration::from_secs_f64(args.report_s));
    let status = |final_line: bool| report(config, forwarders, incoming, args.json, final_line);
    let exit = waits.try_run(|event| -> anyhow::Result<Control> {
        match event {
            LoopEvent::Ready(i) => {
                if let Some(f) = inputs.iter().position(|x| *x == i) {
                    forwarders[f].pump()?;
                }
            }
            LoopEvent::Timer(t) if t == tick => {
                if report_every.is_some_and(|every| last_report.elapsed() >= every) {
                    status(false);
                    last_report = Instant::now();
                }
                if args
                    .duration_s
                    .is_some_and(|d| started.elapsed().as_secs_f64() >= d)
                {
                    return Ok(Control::Stop);
                }
            }
            _ => {}
        }
        Ok(Control::Continue)
    });
    status(true);
    exit.map(|_| ())
}

fn report(
    config: &BridgeConfig,
    forwarders: &[Box<dyn Outgoing>],
    incoming: &inbound::Incoming,
    json: bool,
    final_line: bool,
) {
    let ins = incoming.counts();
    if json {
        let out: serde_json::Map<String, serde_json::Value> = forwarders
            .iter()
            .map(|f| (f.topic().to_string(), serde_json::json!(f.counts())))
            .collect();
        let r#in: serde_json::Map<String, serde_json::Value> = config
            .incoming
            .iter()
            .zip(&ins)
            .map(|(r, c)| (r.topic.as_str().to_string(), serde_json::json!(c)))
            .collect();
        println!(
            "{}",
            serde_json::json!({"final": final_line, "out": out, "in": r#in})
        );
        return;
    }
    for f in forwarders {
        let c = f.counts();
        tracing::info!(
            topic = f.topic(),
            sent = c.sent,
            rate_limited = c.rate_limited,
            failed = c.failed,
            malformed = c.malformed,
            missed = c.missed,
            "out"
        );
    }
    for (r, c) in config.incoming.iter().zip(&ins) {
        tracing::info!(
            topic = r.topic.as_str(),
            published = c.published,
            wrong_type = c.wrong_type,
            malformed = c.malformed,
            overflowed = c.overflowed,
            "in"
        );
    }
}
