//! The periodic one-way runs: the sender publishes at a fixed rate, paced
//! by the same timer as the simulator's clock ([`WaitLoop::timer`]), and the
//! receiver waits for each sample with its transport's strategy. Unlike the
//! ping-pong, the receiver's core falls idle between samples, as a stack's
//! cores do between scans: this is where the wake-up strategies differ.
//!
//! Each period the sender writes the whole payload, as the simulator
//! writes its scan, then stamps and sends it: the one-way figure starts at
//! the stamp, so it holds the send and the hand-over, not the writing.
//!
//! The receiver also measures its own CPU time (`getrusage`) over the
//! recorded samples: a wake-up strategy that polls pays for it there.

use super::*;
use mfnav_plumbing::Wake;

/// Runs one endpoint of a periodic run; `period` is the sender's.
pub(super) fn run<P: Payload>(args: &EndpointArgs, period: Duration) -> anyhow::Result<Recorded> {
    let total = args.warmup + args.iterations;
    match (args.role, args.transport) {
        (Role::Ping, Transport::UdsBincode) => send(Uds::<P>::open(args)?, period, total),
        (Role::Pong, Transport::UdsBincode) => receive_blocking(Uds::<P>::open(args)?, args),
        (Role::Ping, Transport::ZenohTcp | Transport::ZenohShm) => {
            send(zenoh_link::ZenohLink::<P>::open(args)?, period, total)
        }
        (Role::Pong, Transport::ZenohTcp | Transport::ZenohShm) => {
            receive_blocking(zenoh_link::ZenohLink::<P>::open(args)?, args)
        }
        (Role::Ping, Transport::Bridge) => {
            // Samples sent before Zenoh's link and routes are up are lost:
            // the sender sends a warm-up's worth more than the receiver
            // counts, so such losses only shorten the warm-up.
            send(StackTopic::<P>::open(args)?, period, total + args.warmup)
        }
        (Role::Pong, Transport::Bridge) => {
            let mut link = StackTopic::<P>::open(args)?;
            link.connect()?;
            receive_plumbing(link.subscriber()?, args, Wake::Event)
        }
        (Role::Ping, t) if t.periodic_wake().is_some() => {
            send(PlumbingBusy::<P>::open(args)?, period, total)
        }
        (Role::Pong, t) if let Some(wake) = t.periodic_wake() => {
            let mut link = PlumbingBusy::<P>::open(args)?;
            link.connect()?;
            receive_plumbing(&link.subscriber, args, wake)
        }
        (_, t) => bail!("{t} has no periodic mode"),
    }
}

/// The sender: `total` messages, one per tick of a [`WaitLoop`] timer.
fn send(mut link: impl Link, period: Duration, total: u64) -> anyhow::Result<Recorded> {
    link.connect()?;
    let progress = Progress::new(total);
    let mut sent = 0u64;
    let mut waits = WaitLoop::new();
    waits.timer(period);
    waits.try_run(|event| -> anyhow::Result<Control> {
        if let LoopEvent::Timer(_) = event {
            link.send_fresh()?;
            progress.tick(Role::Ping, sent);
            sent += 1;
            if sent == total {
                return Ok(Control::Stop);
            }
        }
        Ok(Control::Continue)
    })?;
    if sent < total {
        bail!("interrupted after {sent} of {total} messages");
    }
    Ok(Recorded::default())
}

/// CPU time of this process (user + system), ns.
#[allow(unsafe_code)]
pub(super) fn cpu_time_ns() -> u64 {
    // SAFETY: getrusage writes the rusage we pass; RUSAGE_SELF always exists.
    let usage = unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut u);
        u
    };
    let tv = |t: libc::timeval| t.tv_sec as u64 * 1_000_000_000 + t.tv_usec as u64 * 1000;
    tv(usage.ru_utime) + tv(usage.ru_stime)
}

/// CPU time over wall time from the first recorded sample to the last.
#[derive(Default)]
pub(super) struct CpuMeter {
    start: Option<(u64, u64)>,
    end: Option<(u64, u64)>,
}

impl CpuMeter {
    /// At each recorded sample: the first starts the meter, every one moves its end.
    pub(super) fn sample(&mut self) {
        let now = (now_ns(), cpu_time_ns());
        if self.start.is_none() {
            self.start = Some(now);
        } else {
            self.end = Some(now);
        }
    }
    /// Percent of one core, if two samples were seen.
    pub(super) fn percent(&self) -> Option<f64> {
        let ((w0, c0), (w1, c1)) = (self.start?, self.end?);
        (w1 > w0).then(|| 100.0 * (c1.saturating_sub(c0)) as f64 / (w1 - w0) as f64)
    }
}

fn receive_blocking(mut link: impl Link, args: &EndpointArgs) -> anyhow::Result<Recorded> {
    link.connect()?;
    let mut rec = Recorded::default();
    let mut cpu = CpuMeter::default();
    for i in 0..args.warmup + args.iterations {
        let (stamp, rx) = link.recv()?;
        if i >= args.warmup {
            rec.oneway.push(rx.saturating_sub(stamp));
            cpu.sample();
        }
    }
    rec.cpu_percent = cpu.percent();
    Ok(rec)
}

/// Receives `warmup + iterations` samples on `subscriber` (connected),
/// waiting with `wake`.
fn receive_plumbing<P: Payload>(
    subscriber: &mfnav_plumbing::Subscriber<P>,
    args: &EndpointArgs,
    wake: Wake,
) -> anyhow::Result<Recorded> {
    let total = args.warmup + args.iterations;
    let mut rec = Recorded::default();
    let mut cpu = CpuMeter::default();
    let mut i = 0u64;
    let mut waits = WaitLoop::new();
    waits.subscriber(subscriber, Some(PEER_TIMEOUT), wake);
    waits.try_run(|event| -> anyhow::Result<Control> {
        match event {
            LoopEvent::Ready(_) => {
                // Every sample drained counts: a late wake-up (or two
                // sender ticks close together) finds two, and counting one
                // would leave the receiver waiting for a sample never sent.
                subscriber.drain(|m| {
                    let (stamp, rx) = (m.header().stamp_ns, now_ns());
                    if i >= args.warmup && i < total {
                        rec.oneway.push(rx.saturating_sub(stamp));
                        cpu.sample();
                    }
                    i += 1;
                })?;
                Ok(if i >= total {
                    Control::Stop
                } else {
                    Control::Continue
                })
            }
            LoopEvent::DeadlineMissed(_) => {
                bail!("no message from the sender for {PEER_TIMEOUT:?} after {i} samples")
            }
            LoopEvent::Timer(_) => Ok(Control::Continue),
        }
    })?;
    if i < total {
        bail!("interrupted after {i} of {total} samples");
    }
    rec.cpu_percent = cpu.percent();
    Ok(rec)
}
