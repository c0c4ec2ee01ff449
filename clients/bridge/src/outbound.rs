//! iceoryx2 -> Zenoh: one forwarder per topic sent out.
//!
//! A forwarder is an ordinary subscriber of the stack (the topic's
//! overwrite-oldest buffer: a stalled bridge loses its own oldest samples,
//! the stack's publisher never waits) and a Zenoh publisher with congestion
//! control `Drop`: when a link cannot take more, Zenoh drops the sample after
//! at most its configured wait (1 ms) instead of blocking the loop, and the
//! next sample is the newest one. Samples are batched only when the link
//! pushes back (Zenoh's adaptive batching); sending each as its own batch
//! (`express`) made the burst of one estimator cycle (pose, waypoints,
//! status, command, truth) overflow the queue on a loaded 2-core machine. So neither a slow network nor a dead peer can
//! slow the local stack.

use crate::rate::RateLimit;
use crate::wire::{TypeTag, key_expr};
use ipc_types::{Message, Topic};
use mfnav_plumbing::{PlumbingError, Stack, Subscriber, WaitLoop, Wake, monotonic_ns};
use std::cell::Cell;
use zenoh::Wait as _;
use zenoh::qos::{CongestionControl, Priority};

/// Counters of one topic sent out.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct OutCounts {
    /// Samples handed to Zenoh.
    pub sent: u64,
    /// Samples left out by the rate limit.
    pub rate_limited: u64,
    /// Samples Zenoh refused (session closing).
    pub failed: u64,
    /// Malformed samples of the local stack, dropped (they fail `validate`).
    pub malformed: u64,
    /// Samples of the local stack overwritten in the bridge's buffer before
    /// it took them (gaps in the publishers' sequence numbers).
    pub missed: u64,
}

/// A topic sent out, whatever its message type.
pub trait Outgoing {
    /// The topic's name.
    fn topic(&self) -> &'static str;
    /// Adds the subscriber to the wait loop (with its wake-up strategy);
    /// returns its input index.
    fn attach<'a>(&'a self, waits: &mut WaitLoop<'a>) -> usize;
    /// Forwards every sample that has come in (those the rate limit lets through).
    fn pump(&self) -> Result<(), PlumbingError>;
    /// The counters so far.
    fn counts(&self) -> OutCounts;
}

/// The forwarder of message type `M`.
pub struct Forwarder<M: Message> {
    sub: Subscriber<M>,
    publisher: zenoh::pubsub::Publisher<'static>,
    /// The encoded type tag, built once: each sample's attachment shares it.
    tag: zenoh::bytes::ZBytes,
    limit: Cell<RateLimit>,
    wake: Wake,
    counts: Cell<OutCounts>,
}

impl<M: Message> Forwarder<M> {
    /// Subscribes to `M`'s topic in `stack` and declares its Zenoh publisher.
    pub fn new(
        stack: &Stack,
        session: &zenoh::Session,
        max_rate_hz: Option<f64>,
        wake: Wake,
    ) -> anyhow::Result<Self> {
        let sub = stack.subscriber::<M>()?;
        let key = key_expr(stack.namespace(), M::TOPIC);
        let publisher = session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Drop)
            // A particle set (311 KB, several batches) in its own, lowest,
            // queue: it never holds up a scan or a pose behind it.
            .priority(if M::TOPIC == Topic::Particles {
                Priority::Background
            } else {
                Priority::Data
            })
            .wait()
            .map_err(|e| anyhow::anyhow!("cannot declare the Zenoh publisher {key}: {e}"))?;
        Ok(Self {
            sub,
            publisher,
            tag: TypeTag::of::<M>().encode().into(),
            limit: Cell::new(RateLimit::new(max_rate_hz)),
            wake,
            counts: Cell::new(OutCounts::default()),
        })
    }
}

impl<M: Message> Outgoing for Forwarder<M> {
    fn topic(&self) -> &'static str {
        M::TOPIC.as_str()
    }

    fn attach<'a>(&'a self, waits: &mut WaitLoop<'a>) -> usize {
        waits.subscriber(&self.sub, None, self.wake)
    }

    fn pump(&self) -> Result<(), PlumbingError> {
        let mut counts = self.counts.get();
        let mut limit = self.limit.get();
        self.sub.drain(|m| {
            if !limit.admit(monotonic_ns()) {
                counts.rate_limited += 1;
                return;
            }
            let put = self
                .publisher
                .put(m.as_bytes().to_vec())
                .attachment(self.tag.clone())
                .wait();
            match put {
                Ok(()) => counts.sent += 1,
                Err(e) => {
                    counts.failed += 1;
                    tracing::debug!(topic = M::TOPIC.as_str(), "Zenoh refused a sample: {e}");
                }
            }
        })?;
        counts.malformed = self.sub.dropped();
        counts.missed = self.sub.missed();
        self.limit.set(limit);
        self.counts.set(counts);
        Ok(())
    }

    fn counts(&self) -> OutCounts {
        self.counts.get()
    }
}
