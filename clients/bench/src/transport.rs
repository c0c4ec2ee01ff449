//! The two endpoints of a transport measurement (`ping` and `pong`), each
//! run as its own process by `mfnav-bench-endpoint transport ...`.
//!
//! One iteration: ping reads `CLOCK_MONOTONIC` (t0), sends a message whose
//! header stamp is read at the last moment before the send, pong receives it
//! (receive time read as soon as the sample or the decoded copy is in hand:
//! one-way sample = receive time - stamp), replies with a message of the same
//! type and size, stamped the same way, and ping records the receive time t1
//! (half round trip = (t1 - t0) / 2, and one more one-way sample). Only one
//! message is in flight, so queueing never adds to the figures. The first
//! `warmup` iterations are not recorded.
//!
//! What a send and a receive are per transport:
//!
//! - `plumbing-event`: `Publisher::publish_overwrite` (loans a sample, writes
//!   the metadata in place in shared memory — a chunk is zero-filled only on
//!   its first use —, sends, notifies); the receiver
//!   waits in a `WaitLoop` (epoll) and `drain`s (which validates).
//! - `plumbing-busy`: the same publisher; the receiver busy-polls with
//!   `Subscriber::spin_receive` (or, with both processes on one core, a
//!   drain loop that yields the core between polls).
//! - `iceoryx2-event`: raw iceoryx2 ports: `loan_uninit`, header written in
//!   place, `send`, `notify`; the receiver blocks in `Listener::timed_wait`
//!   and then `receive`s. No zero-fill, no validation, no WaitSet.
//! - `iceoryx2-busy`: raw publish-subscribe only, the receiver polls
//!   `receive` (iceoryx2's own benchmark setup).
//! - `uds-bincode`: a Unix stream socket; the message is bincode-encoded from
//!   a prototype in the sender's memory, framed with a 4-byte length, written
//!   with one `write`, read with two `read_exact`s and decoded into an owned
//!   copy (a `Vec` of the ranges or bytes) before the receive time is read.
//! - `udp-bincode`: one loopback datagram per message, same encoding; only
//!   for payloads whose encoding fits one datagram.
//! - `zenoh-tcp` / `zenoh-shm`: a Zenoh put of the message's bytes and a
//!   subscriber's channel, over a loopback TCP link; `zenoh-shm` with
//!   Zenoh's shared-memory transport on (see `zenoh_link`).
//! - `bridge` (periodic scan runs only): the stack's own `scan` topic through
//!   two `mfnav bridge` processes, each end in an iceoryx2 root of its own
//!   (two "hosts" on one machine): the sender publishes as a driver does, the
//!   local bridge forwards to Zenoh over loopback TCP, the remote bridge
//!   republishes, the receiver waits on its event. Its one-way figure minus
//!   `plumbing-event`'s is the latency the bridge adds.

use crate::clock::now_ns;
use crate::payload::{Blob1M, Blob64K, Payload, PayloadKind};
use anyhow::{Context, bail};
use iceoryx2::prelude::*;
use ipc_types::{Header, LaserScan};
use mfnav_plumbing::{Control, LoopEvent, Stack, WaitLoop};
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

mod periodic;
mod zenoh_link;

/// Largest UDP payload on IPv4 (65 535 minus the IP and UDP headers).
pub const UDP_MAX_PAYLOAD: usize = 65_507;

/// How long an endpoint waits for its peer before it gives up.
const PEER_TIMEOUT: Duration = Duration::from_secs(10);

/// The transports compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Transport {
    /// The stack's plumbing, event wake-up (the normal mode).
    PlumbingEvent,
    /// The stack's plumbing, receiver busy-polls (the floor).
    PlumbingBusy,
    /// The stack's plumbing, the receiver predicts the next sample and
    /// polls around it (periodic runs only).
    PlumbingPredictive,
    /// The stack's plumbing, the receiver polls briefly after each sample
    /// (periodic runs only).
    PlumbingAdaptive,
    /// Bare iceoryx2 publish-subscribe with an event wake-up.
    Iceoryx2Event,
    /// Bare iceoryx2 publish-subscribe, receiver busy-polls.
    Iceoryx2Busy,
    /// Unix stream socket, bincode.
    UdsBincode,
    /// UDP loopback, bincode (payloads that fit one datagram).
    UdpBincode,
    /// Zenoh over a loopback TCP link, the message's bytes.
    ZenohTcp,
    /// Zenoh with its shared-memory transport (payloads >= 3 KB in shared
    /// memory, descriptors over the TCP link).
    ZenohShm,
    /// The stack's scan topic through two `mfnav bridge` processes (periodic
    /// scan runs only).
    Bridge,
}

impl Transport {
    /// The transports of the periodic runs, in table order.
    pub const PERIODIC: [Transport; 7] = [
        Transport::PlumbingEvent,
        Transport::PlumbingPredictive,
        Transport::PlumbingAdaptive,
        Transport::PlumbingBusy,
        Transport::UdsBincode,
        Transport::ZenohTcp,
        Transport::Bridge,
    ];

    /// The transports of the ping-pong runs, in table order.
    pub const ALL: [Transport; 8] = [
        Transport::PlumbingEvent,
        Transport::PlumbingBusy,
        Transport::Iceoryx2Event,
        Transport::Iceoryx2Busy,
        Transport::UdsBincode,
        Transport::UdpBincode,
        Transport::ZenohTcp,
        Transport::ZenohShm,
    ];

    /// Name in tables and JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Transport::PlumbingEvent => "plumbing-event",
            Transport::PlumbingBusy => "plumbing-busy",
            Transport::PlumbingPredictive => "plumbing-predictive",
            Transport::PlumbingAdaptive => "plumbing-adaptive",
            Transport::Iceoryx2Event => "iceoryx2-event",
            Transport::Iceoryx2Busy => "iceoryx2-busy",
            Transport::UdsBincode => "uds-bincode",
            Transport::UdpBincode => "udp-bincode",
            Transport::ZenohTcp => "zenoh-tcp",
            Transport::ZenohShm => "zenoh-shm",
            Transport::Bridge => "bridge",
        }
    }

    /// How the receiver waits: `event`, `busy`, `predictive`, `adaptive`
    /// or `blocking-read` (a kernel socket read).
    pub fn wakeup(self) -> &'static str {
        match self {
            Transport::PlumbingPredictive => "predictive",
            Transport::PlumbingAdaptive => "adaptive",
            Transport::PlumbingEvent | Transport::Iceoryx2Event | Transport::Bridge => "event",
            Transport::PlumbingBusy | Transport::Iceoryx2Busy => "busy",
            Transport::UdsBincode | Transport::UdpBincode => "blocking-read",
            Transport::ZenohTcp | Transport::ZenohShm => "zenoh-channel",
        }
    }

    /// The plumbing's wake-up strategy of a receiver in a periodic run
    /// (`None`: not a plumbing transport).
    pub fn periodic_wake(self) -> Option<mfnav_plumbing::Wake> {
        use mfnav_plumbing::Wake;
        match self {
            Transport::PlumbingEvent => Some(Wake::Event),
            Transport::PlumbingPredictive => Some(Wake::Predictive),
            Transport::PlumbingAdaptive => Some(Wake::Adaptive),
            Transport::PlumbingBusy => Some(Wake::Busy),
            _ => None,
        }
    }

    /// Whether the transport has a ping-pong run (the predictive and
    /// adaptive receivers only make sense against a periodic sender).
    pub fn pingpong(self) -> bool {
        !matches!(
            self,
            Transport::PlumbingPredictive | Transport::PlumbingAdaptive | Transport::Bridge
        )
    }

    /// True for the shared-memory transports.
    pub fn zero_copy(self) -> bool {
        !matches!(
            self,
            Transport::UdsBincode | Transport::UdpBincode | Transport::ZenohTcp | Transport::Bridge
        )
    }

    /// Bytes one message occupies on this transport: the shared-memory
    /// sample (Zenoh carries the same bytes), or the bincode encoding.
    pub fn payload_bytes(self, payload: PayloadKind) -> usize {
        if self.zero_copy() || matches!(self, Transport::ZenohTcp | Transport::Bridge) {
            payload.shm_bytes()
        } else {
            payload.wire_bytes()
        }
    }

    /// Whether the transport can carry `payload` at all (UDP: one datagram;
    /// the bridge: stack topics, of which the benchmark's payloads only the
    /// scan is).
    pub fn carries(self, payload: PayloadKind) -> bool {
        match self {
            Transport::UdpBincode => payload.wire_bytes() <= UDP_MAX_PAYLOAD,
            Transport::Bridge => payload == PayloadKind::Scan,
            _ => true,
        }
    }
}

impl std::fmt::Display for Transport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The side of a ping-pong.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Role {
    /// Sends first, records half round trips and the one-way time of replies.
    Ping,
    /// Replies, records the one-way time of pings.
    Pong,
}

/// Arguments of `mfnav-bench-endpoint transport`.
#[derive(Debug, Clone, clap::Args)]
pub struct EndpointArgs {
    /// Which side.
    #[arg(long, value_enum)]
    pub role: Role,
    /// Which transport.
    #[arg(long, value_enum)]
    pub transport: Transport,
    /// Which payload.
    #[arg(long, value_enum)]
    pub payload: PayloadKind,
    /// Namespace (iceoryx2 service prefix; also names the socket).
    #[arg(long)]
    pub namespace: String,
    /// Recorded iterations.
    #[arg(long)]
    pub iterations: u64,
    /// Iterations before recording starts.
    #[arg(long)]
    pub warmup: u64,
    /// CPU to pin this process to.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Busy loops yield the core between polls (both processes share one core).
    #[arg(long)]
    pub yield_cpu: bool,
    /// Socket address: the Unix socket path, or pong's UDP port for ping.
    #[arg(long)]
    pub addr: Option<String>,
    /// Periodic mode: ping sends one message per period (µs), one way; pong
    /// only receives and measures its CPU time.
    #[arg(long)]
    pub period_us: Option<u64>,
    /// Samples are written to `<out>.rtt` and `<out>.oneway` (u64 LE, ns),
    /// the receiver's CPU percent to `<out>.cpu`.
    #[arg(long)]
    pub out: PathBuf,
}

/// Samples one endpoint recorded.
#[derive(Debug, Default)]
struct Recorded {
    half_rtt: Vec<u64>,
    oneway: Vec<u64>,
    /// The receiver's CPU time over wall time while recording, percent.
    cpu_percent: Option<f64>,
}

/// Runs one endpoint to completion (the body of the endpoint process).
pub fn run_endpoint(args: &EndpointArgs) -> anyhow::Result<()> {
    if let Some(cpu) = args.cpu {
        mfnav_plumbing::pin_to(cpu).with_context(|| format!("pinning to CPU {cpu}"))?;
    }
    let rec = match (args.payload, args.period_us) {
        (PayloadKind::Scan, None) => dispatch::<LaserScan>(args)?,
        (PayloadKind::Blob64k, None) => dispatch::<Blob64K>(args)?,
        (PayloadKind::Blob1m, None) => dispatch::<Blob1M>(args)?,
        (p, Some(us)) => {
            let period = Duration::from_micros(us.max(1));
            match p {
                PayloadKind::Scan => periodic::run::<LaserScan>(args, period)?,
                PayloadKind::Blob64k => periodic::run::<Blob64K>(args, period)?,
                PayloadKind::Blob1m => periodic::run::<Blob1M>(args, period)?,
            }
        }
    };
    write_samples(&args.out.with_extension("rtt"), &rec.half_rtt)?;
    write_samples(&args.out.with_extension("oneway"), &rec.oneway)?;
    if let Some(cpu) = rec.cpu_percent {
        let path = args.out.with_extension("cpu");
        std::fs::write(&path, format!("{cpu}\n"))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    println!("done");
    Ok(())
}

/// Writes samples as u64 little endian.
fn write_samples(path: &std::path::Path, v: &[u64]) -> anyhow::Result<()> {
    let mut bytes = Vec::with_capacity(v.len() * 8);
    for x in v {
        bytes.extend_from_slice(&x.to_le_bytes());
    }
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// Reads samples written by an endpoint (a missing file is an empty list).
pub fn read_samples(path: &std::path::Path) -> anyhow::Result<Vec<u64>> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    Ok(bytes
        .chunks_exact(8)
        .map(|c| u64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect())
}

fn dispatch<P: Payload>(args: &EndpointArgs) -> anyhow::Result<Recorded> {
    let total = args.warmup + args.iterations;
    match args.transport {
        Transport::PlumbingEvent => plumbing_event::<P>(args, total),
        Transport::PlumbingBusy => {
            let link = PlumbingBusy::<P>::open(args)?;
            drive(link, args, total)
        }
        Transport::PlumbingPredictive | Transport::PlumbingAdaptive | Transport::Bridge => {
            bail!(
                "{} runs only against a periodic sender (--period-us)",
                args.transport
            )
        }
        Transport::Iceoryx2Event | Transport::Iceoryx2Busy => {
            let link = RawIceoryx2::<P>::open(args)?;
            drive(link, args, total)
        }
        Transport::UdsBincode => {
            let link = Uds::<P>::open(args)?;
            drive(link, args, total)
        }
        Transport::UdpBincode => {
            let link = Udp::<P>::open(args)?;
            drive(link, args, total)
        }
        Transport::ZenohTcp | Transport::ZenohShm => {
            let link = zenoh_link::ZenohLink::<P>::open(args)?;
            drive(link, args, total)
        }
    }
}

/// Service names of a run: `<ns>/bench/<transport>/<payload>/{ping,pong}`.
fn service_names(args: &EndpointArgs) -> (String, String) {
    let base = format!(
        "{}/bench/{}/{}",
        args.namespace,
        args.transport.as_str(),
        args.payload.as_str()
    );
    (format!("{base}/ping"), format!("{base}/pong"))
}

/// Outgoing and incoming service of this role.
fn my_services(args: &EndpointArgs) -> (String, String) {
    let (ping, pong) = service_names(args);
    match args.role {
        Role::Ping => (ping, pong),
        Role::Pong => (pong, ping),
    }
}

/// Progress lines for the parent's bar, about 50 per run, outside the timed part.
struct Progress {
    every: u64,
}

impl Progress {
    fn new(total: u64) -> Self {
        Self {
            every: (total / 50).max(1),
        }
    }
    fn tick(&self, role: Role, i: u64) {
        if role == Role::Ping && (i + 1).is_multiple_of(self.every) {
            println!("progress {}", i + 1);
        }
    }
}

/// A blocking (or spinning) request-reply link.
trait Link {
    /// Waits until the peer's ports exist (setup, not measured).
    fn connect(&mut self) -> anyhow::Result<()>;
    /// Sends one message stamped with `CLOCK_MONOTONIC` just before the send.
    fn send(&mut self) -> anyhow::Result<()>;
    /// Waits for one message; returns its stamp and the receive time.
    fn recv(&mut self) -> anyhow::Result<(u64, u64)>;
    /// Off the timed path, after every iteration.
    fn housekeeping(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
    /// Like [`Link::send`], after writing the whole payload as a sensor
    /// driver or the simulator would (periodic runs): the sender's core is
    /// then as warm at the send as a stack process's is after its work.
    fn send_fresh(&mut self) -> anyhow::Result<()> {
        self.send()
    }
}

fn drive(mut link: impl Link, args: &EndpointArgs, total: u64) -> anyhow::Result<Recorded> {
    link.connect()?;
    let mut rec = Recorded::default();
    let mut cpu = periodic::CpuMeter::default();
    let progress = Progress::new(total);
    for i in 0..total {
        match args.role {
            Role::Ping => {
                let t0 = now_ns();
                link.send()?;
                let (stamp, rx) = link.recv()?;
                if i >= args.warmup {
                    rec.half_rtt.push(rx.saturating_sub(t0) / 2);
                    rec.oneway.push(rx.saturating_sub(stamp));
                }
            }
            Role::Pong => {
                let (stamp, rx) = link.recv()?;
                link.send()?;
                if i >= args.warmup {
                    rec.oneway.push(rx.saturating_sub(stamp));
                    cpu.sample();
                }
            }
        }
        link.housekeeping()?;
        progress.tick(args.role, i);
    }
    rec.cpu_percent = cpu.percent();
    Ok(rec)
}

fn ready(extra: &str) {
    if extra.is_empty() {
        println!("ready");
    } else {
        println!("ready {extra}");
    }
}

/// Setup only: waits for `cond` with a short sleep (never on a timed path).
fn await_peer(what: &str, mut cond: impl FnMut() -> bool) -> anyhow::Result<()> {
    let start = Instant::now();
    while !cond() {
        if start.elapsed() > PEER_TIMEOUT {
            bail!("the peer endpoint did not appear within {PEER_TIMEOUT:?} ({what})");
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(())
}

// ------------------------------------------------------------ plumbing, event

fn plumbing_event<P: Payload>(args: &EndpointArgs, total: u64) -> anyhow::Result<Recorded> {
    let node_name = format!("bench-{:?}", args.role).to_lowercase();
    let stack = Stack::open(&args.namespace, &node_name)?;
    let (out_name, in_name) = my_services(args);
    let publisher = stack.publisher_on::<P>(&out_name, P::QOS)?;
    let subscriber = stack.subscriber_on::<P>(&in_name, P::QOS)?;
    ready("");
    await_peer("plumbing ports", || {
        publisher.subscriber_count() >= 1 && subscriber.publisher_count() >= 1
    })?;
    let send = || {
        publisher.publish_overwrite(|m| {
            m.fill_meta();
            m.header_mut().stamp_ns = now_ns();
        })
    };
    let mut rec = Recorded::default();
    let mut cpu = periodic::CpuMeter::default();
    let progress = Progress::new(total);
    let mut i = 0u64;
    let mut t0 = 0u64;
    let mut failure: Option<anyhow::Error> = None;
    if args.role == Role::Ping {
        t0 = now_ns();
        send()?;
    }
    let mut waits = WaitLoop::new();
    waits.input(subscriber.listener(), Some(PEER_TIMEOUT));
    waits.run(|event| {
        let step = (|| -> anyhow::Result<Control> {
            match event {
                LoopEvent::Ready(_) => {
                    let mut got = Vec::new();
                    subscriber.drain(|m| got.push((m.header().stamp_ns, now_ns())))?;
                    for (stamp, rx) in got {
                        match args.role {
                            Role::Ping => {
                                if i >= args.warmup {
                                    rec.half_rtt.push(rx.saturating_sub(t0) / 2);
                                    rec.oneway.push(rx.saturating_sub(stamp));
                                }
                                progress.tick(args.role, i);
                                i += 1;
                                if i == total {
                                    return Ok(Control::Stop);
                                }
                                t0 = now_ns();
                                send()?;
                            }
                            Role::Pong => {
                                send()?;
                                if i >= args.warmup {
                                    rec.oneway.push(rx.saturating_sub(stamp));
                                    cpu.sample();
                                }
                                i += 1;
                                if i == total {
                                    return Ok(Control::Stop);
                                }
                            }
                        }
                    }
                    Ok(Control::Continue)
                }
                LoopEvent::DeadlineMissed(_) => {
                    bail!("no message from the peer for {PEER_TIMEOUT:?} after {i} iterations")
                }
                LoopEvent::Timer(_) => Ok(Control::Continue),
            }
        })();
        match step {
            Ok(c) => c,
            Err(e) => {
                failure = Some(e);
                Control::Stop
            }
        }
    })?;
    if let Some(e) = failure {
        return Err(e);
    }
    if i < total {
        bail!("interrupted after {i} of {total} iterations");
    }
    rec.cpu_percent = cpu.percent();
    Ok(rec)
}

// ------------------------------------------------------------- plumbing, busy

struct PlumbingBusy<P: Payload> {
    _stack: Stack,
    publisher: mfnav_plumbing::Publisher<P>,
    subscriber: mfnav_plumbing::Subscriber<P>,
    yield_cpu: bool,
}

impl<P: Payload> PlumbingBusy<P> {
    fn open(args: &EndpointArgs) -> anyhow::Result<Self> {
        let node_name = format!("bench-{:?}", args.role).to_lowercase();
        let stack = Stack::open(&args.namespace, &node_name)?;
        let (out_name, in_name) = my_services(args);
        let publisher = stack.publisher_on::<P>(&out_name, P::QOS)?;
        let subscriber = stack.subscriber_on::<P>(&in_name, P::QOS)?;
        ready("");
        Ok(Self {
            _stack: stack,
            publisher,
            subscriber,
            yield_cpu: args.yield_cpu,
        })
    }
}

impl<P: Payload> Link for PlumbingBusy<P> {
    fn connect(&mut self) -> anyhow::Result<()> {
        await_peer("plumbing ports", || {
            self.publisher.subscriber_count() >= 1 && self.subscriber.publisher_count() >= 1
        })
    }
    fn send(&mut self) -> anyhow::Result<()> {
        publish_stamped(&mut self.publisher, false)
    }
    fn send_fresh(&mut self) -> anyhow::Result<()> {
        publish_stamped(&mut self.publisher, true)
    }
    fn recv(&mut self) -> anyhow::Result<(u64, u64)> {
        let mut got = (0, 0);
        if self.yield_cpu {
            let start = Instant::now();
            loop {
                let d = self
                    .subscriber
                    .drain(|m| got = (m.header().stamp_ns, now_ns()))?;
                if d.delivered > 0 {
                    break;
                }
                if start.elapsed() > PEER_TIMEOUT {
                    bail!("no message from the peer for {PEER_TIMEOUT:?}");
                }
                std::thread::yield_now();
            }
        } else {
            self.subscriber
                .spin_receive(|m| got = (m.header().stamp_ns, now_ns()))?;
        }
        Ok(got)
    }
    fn housekeeping(&mut self) -> anyhow::Result<()> {
        // The publisher notifies on every send; nobody waits on the
        // listener in this mode, so consume the notifications here.
        self.subscriber
            .listener()
            .try_wait(|_| {})
            .map_err(|e| anyhow::anyhow!("listener: {e:?}"))?;
        Ok(())
    }
}

/// One sample through the plumbing, stamped just before the send; `fresh`
/// writes the whole payload first (as a driver does), else only its meta.
fn publish_stamped<P: Payload>(
    publisher: &mut mfnav_plumbing::Publisher<P>,
    fresh: bool,
) -> anyhow::Result<()> {
    publisher.publish_overwrite(|m| {
        if fresh {
            m.fill_data();
        }
        m.fill_meta();
        m.header_mut().stamp_ns = now_ns();
    })?;
    Ok(())
}

// ------------------------------------------------------- the stack's topic

/// One end of the `bridge` row: the stack's own topic of `P` in the run's
/// namespace. The sender publishes it for its bridge; the receiver
/// subscribes to what the other root's bridge republishes. Each end has only
/// its own port: the peer across the bridge is not an iceoryx2 port here.
struct StackTopic<P: Payload> {
    _stack: Stack,
    port: StackPort<P>,
}

enum StackPort<P: Payload> {
    Sender(mfnav_plumbing::Publisher<P>),
    Receiver(mfnav_plumbing::Subscriber<P>),
}

impl<P: Payload> StackTopic<P> {
    fn open(args: &EndpointArgs) -> anyhow::Result<Self> {
        let node_name = format!("bench-{:?}", args.role).to_lowercase();
        let stack = Stack::open(&args.namespace, &node_name)?;
        let port = match args.role {
            Role::Ping => StackPort::Sender(stack.publisher::<P>()?),
            Role::Pong => StackPort::Receiver(stack.subscriber::<P>()?),
        };
        ready("");
        Ok(Self {
            _stack: stack,
            port,
        })
    }

    /// The receiving end's subscriber.
    fn subscriber(&self) -> anyhow::Result<&mfnav_plumbing::Subscriber<P>> {
        match &self.port {
            StackPort::Receiver(s) => Ok(s),
            StackPort::Sender(_) => bail!("the sending end of the bridge row has no subscriber"),
        }
    }
}

impl<P: Payload> Link for StackTopic<P> {
    fn connect(&mut self) -> anyhow::Result<()> {
        match &self.port {
            StackPort::Sender(p) => await_peer("the local bridge's subscriber", || {
                p.subscriber_count() >= 1
            }),
            StackPort::Receiver(s) => {
                await_peer("the remote bridge's publisher", || s.publisher_count() >= 1)
            }
        }
    }
    fn send(&mut self) -> anyhow::Result<()> {
        self.send_with(false)
    }
    fn send_fresh(&mut self) -> anyhow::Result<()> {
        self.send_with(true)
    }
    fn recv(&mut self) -> anyhow::Result<(u64, u64)> {
        bail!("the bridge row is one way: its receiver waits in a WaitLoop")
    }
}

impl<P: Payload> StackTopic<P> {
    fn send_with(&mut self, fresh: bool) -> anyhow::Result<()> {
        match &mut self.port {
            StackPort::Sender(p) => publish_stamped(p, fresh),
            StackPort::Receiver(_) => bail!("the receiving end of the bridge row does not send"),
        }
    }
}

// ---------------------------------------------------------------- raw iceoryx2

type RawPub<P> = iceoryx2::port::publisher::Publisher<ipc::Service, P, ()>;
type RawSub<P> = iceoryx2::port::subscriber::Subscriber<ipc::Service, P, ()>;

struct RawIceoryx2<P: Payload> {
    _node: Node<ipc::Service>,
    publisher: RawPub<P>,
    subscriber: RawSub<P>,
    pub_factory:
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, P, ()>,
    sub_factory:
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, P, ()>,
    /// Event ports, in event mode.
    events: Option<(
        iceoryx2::port::notifier::Notifier<ipc::Service>,
        iceoryx2::port::listener::Listener<ipc::Service>,
    )>,
    yield_cpu: bool,
    next_seq: u64,
}

fn raw_err(what: &str, e: impl std::fmt::Debug) -> anyhow::Error {
    anyhow::anyhow!("iceoryx2 {what}: {e:?}")
}

impl<P: Payload> RawIceoryx2<P> {
    fn open(args: &EndpointArgs) -> anyhow::Result<Self> {
        let node_name = NodeName::new(&format!("bench-raw-{:?}", args.role).to_lowercase())
            .map_err(|e| raw_err("node name", e))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .create::<ipc::Service>()
            .map_err(|e| raw_err("node", e))?;
        let (out_name, in_name) = my_services(args);
        let open_pubsub = |name: &str| {
            let sn = ServiceName::new(name).map_err(|e| raw_err("service name", e))?;
            node.service_builder(&sn)
                .publish_subscribe::<P>()
                .max_publishers(1)
                .max_subscribers(1)
                .subscriber_max_buffer_size(2)
                .history_size(0)
                .open_or_create()
                .map_err(|e| raw_err("publish-subscribe service", e))
        };
        let pub_factory = open_pubsub(&out_name)?;
        let sub_factory = open_pubsub(&in_name)?;
        let publisher = pub_factory
            .publisher_builder()
            .create()
            .map_err(|e| raw_err("publisher", e))?;
        let subscriber = sub_factory
            .subscriber_builder()
            .create()
            .map_err(|e| raw_err("subscriber", e))?;
        let events = if args.transport == Transport::Iceoryx2Event {
            let open_event = |name: &str| {
                let sn = ServiceName::new(name).map_err(|e| raw_err("service name", e))?;
                node.service_builder(&sn)
                    .event()
                    .open_or_create()
                    .map_err(|e| raw_err("event service", e))
            };
            let notifier = open_event(&out_name)?
                .notifier_builder()
                .create()
                .map_err(|e| raw_err("notifier", e))?;
            let listener = open_event(&in_name)?
                .listener_builder()
                .create()
                .map_err(|e| raw_err("listener", e))?;
            Some((notifier, listener))
        } else {
            None
        };
        ready("");
        Ok(Self {
            _node: node,
            publisher,
            subscriber,
            pub_factory,
            sub_factory,
            events,
            yield_cpu: args.yield_cpu,
            next_seq: 0,
        })
    }
}

impl<P: Payload> Link for RawIceoryx2<P> {
    fn connect(&mut self) -> anyhow::Result<()> {
        await_peer("raw iceoryx2 ports", || {
            self.pub_factory.dynamic_config().number_of_subscribers() >= 1
                && self.sub_factory.dynamic_config().number_of_publishers() >= 1
        })
    }
    #[allow(unsafe_code)]
    fn send(&mut self) -> anyhow::Result<()> {
        let mut sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| raw_err("loan", e))?;
        let p = sample.payload_mut().as_mut_ptr();
        // SAFETY: every payload type has its `Header` at offset 0 (tested);
        // the pointer is valid for a write of the whole payload.
        unsafe {
            (p as *mut Header).write(Header {
                seq: self.next_seq,
                stamp_ns: now_ns(),
            });
        }
        // SAFETY: the data segment is created zero-filled by the OS and only
        // ever holds bytes of `P` written by this publisher, and all-zero is a
        // valid `P` (`Message`), so every byte of the sample is initialised.
        let sample = unsafe { sample.assume_init() };
        sample.send().map_err(|e| raw_err("send", e))?;
        self.next_seq += 1;
        if let Some((notifier, _)) = &self.events {
            notifier.notify().map_err(|e| raw_err("notify", e))?;
        }
        Ok(())
    }
    fn recv(&mut self) -> anyhow::Result<(u64, u64)> {
        let start = Instant::now();
        let mut spins = 0u32;
        loop {
            if let Some(sample) = self
                .subscriber
                .receive()
                .map_err(|e| raw_err("receive", e))?
            {
                let rx = now_ns();
                return Ok((sample.payload().header().stamp_ns, rx));
            }
            match &self.events {
                Some((_, listener)) => {
                    listener
                        .timed_wait(|_| {}, PEER_TIMEOUT)
                        .map_err(|e| raw_err("wait", e))?;
                }
                None if self.yield_cpu => std::thread::yield_now(),
                None => std::hint::spin_loop(),
            }
            spins = spins.wrapping_add(1);
            if spins.is_multiple_of(1024) && start.elapsed() > PEER_TIMEOUT {
                bail!("no message from the peer for {PEER_TIMEOUT:?}");
            }
        }
    }
}

// -------------------------------------------------------------------- sockets

struct Uds<P: Payload> {
    stream: Option<std::os::unix::net::UnixStream>,
    listener: Option<std::os::unix::net::UnixListener>,
    path: PathBuf,
    proto: Box<P>,
    buf: Vec<u8>,
}

impl<P: Payload> Uds<P> {
    fn open(args: &EndpointArgs) -> anyhow::Result<Self> {
        let path = PathBuf::from(
            args.addr
                .clone()
                .context("--addr (socket path) is required")?,
        );
        let listener = if args.role == Role::Pong {
            let _ = std::fs::remove_file(&path);
            let l = std::os::unix::net::UnixListener::bind(&path)
                .with_context(|| format!("binding {}", path.display()))?;
            Some(l)
        } else {
            None
        };
        ready("");
        Ok(Self {
            stream: None,
            listener,
            path,
            proto: crate::payload::boxed_prototype::<P>(),
            buf: vec![0u8; P::MAX_WIRE + 4],
        })
    }
    fn stream(&mut self) -> &mut std::os::unix::net::UnixStream {
        self.stream.as_mut().expect("connected")
    }
}

impl<P: Payload> Link for Uds<P> {
    fn connect(&mut self) -> anyhow::Result<()> {
        let stream = match &self.listener {
            Some(l) => l.accept().context("accepting the ping endpoint")?.0,
            None => {
                let mut s = None;
                let path = self.path.clone();
                await_peer("unix socket", || {
                    s = std::os::unix::net::UnixStream::connect(&path).ok();
                    s.is_some()
                })?;
                s.expect("connected")
            }
        };
        stream.set_read_timeout(Some(PEER_TIMEOUT))?;
        self.stream = Some(stream);
        Ok(())
    }
    fn send_fresh(&mut self) -> anyhow::Result<()> {
        self.proto.fill_data();
        self.send()
    }
    fn send(&mut self) -> anyhow::Result<()> {
        self.proto.header_mut().stamp_ns = now_ns();
        let n = self.proto.encode(&mut self.buf[4..])?;
        self.buf[..4].copy_from_slice(&(n as u32).to_le_bytes());
        let (stream, buf) = (self.stream.as_mut().expect("connected"), &self.buf[..n + 4]);
        stream
            .write_all(buf)
            .context("writing to the unix socket")?;
        Ok(())
    }
    fn recv(&mut self) -> anyhow::Result<(u64, u64)> {
        let mut len = [0u8; 4];
        self.stream()
            .read_exact(&mut len)
            .context("reading from the unix socket")?;
        let n = u32::from_le_bytes(len) as usize;
        if n > self.buf.len() {
            bail!("frame of {n} bytes exceeds the buffer");
        }
        let mut body = std::mem::take(&mut self.buf);
        let read = self.stream().read_exact(&mut body[..n]);
        let decoded = read
            .context("reading from the unix socket")
            .and_then(|_| P::decode_header(&body[..n]));
        self.buf = body;
        let h = decoded?;
        Ok((h.stamp_ns, now_ns()))
    }
}

impl<P: Payload> Drop for Uds<P> {
    fn drop(&mut self) {
        if self.listener.is_some() {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

struct Udp<P: Payload> {
    socket: std::net::UdpSocket,
    role: Role,
    peer: Option<std::net::SocketAddr>,
    proto: Box<P>,
    buf: Vec<u8>,
}

impl<P: Payload> Udp<P> {
    fn open(args: &EndpointArgs) -> anyhow::Result<Self> {
        let socket = std::net::UdpSocket::bind("127.0.0.1:0").context("binding a UDP socket")?;
        socket.set_read_timeout(Some(PEER_TIMEOUT))?;
        let peer = match args.role {
            Role::Ping => {
                let port: u16 = args
                    .addr
                    .as_deref()
                    .context("--addr (pong's UDP port) is required")?
                    .parse()
                    .context("--addr is not a port")?;
                Some(std::net::SocketAddr::from(([127, 0, 0, 1], port)))
            }
            Role::Pong => None,
        };
        let port = socket.local_addr()?.port();
        ready(&port.to_string());
        Ok(Self {
            socket,
            role: args.role,
            peer,
            proto: crate::payload::boxed_prototype::<P>(),
            buf: vec![0u8; P::MAX_WIRE.max(UDP_MAX_PAYLOAD)],
        })
    }
}

impl<P: Payload> Link for Udp<P> {
    fn connect(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
    fn send(&mut self) -> anyhow::Result<()> {
        let peer = self.peer.context("no peer address yet")?;
        self.proto.header_mut().stamp_ns = now_ns();
        let n = self.proto.encode(&mut self.buf)?;
        if n > UDP_MAX_PAYLOAD {
            bail!("{n} bytes do not fit one UDP datagram");
        }
        self.socket
            .send_to(&self.buf[..n], peer)
            .context("sending a UDP datagram")?;
        Ok(())
    }
    fn recv(&mut self) -> anyhow::Result<(u64, u64)> {
        let (n, from) = self
            .socket
            .recv_from(&mut self.buf)
            .context("receiving a UDP datagram (lost or peer gone)")?;
        if self.role == Role::Pong {
            self.peer = Some(from);
        }
        let h = P::decode_header(&self.buf[..n])?;
        Ok((h.stamp_ns, now_ns()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_payload_has_its_header_at_offset_zero() {
        assert_eq!(core::mem::offset_of!(LaserScan, header), 0);
        assert_eq!(core::mem::offset_of!(Blob64K, header), 0);
        assert_eq!(core::mem::offset_of!(Blob1M, header), 0);
    }

    #[test]
    fn udp_carries_only_what_fits_a_datagram() {
        assert!(Transport::UdpBincode.carries(PayloadKind::Scan));
        assert!(!Transport::UdpBincode.carries(PayloadKind::Blob64k));
        assert!(Transport::UdsBincode.carries(PayloadKind::Blob1m));
    }
}
