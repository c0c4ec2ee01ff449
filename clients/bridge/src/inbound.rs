//! Zenoh -> iceoryx2: the topics taken in from the network.
//!
//! Zenoh calls back on its own threads; the callback only checks the
//! sample's type tag and length and queues its bytes, newest last, dropping
//! the oldest of that topic when the queue holds the topic's subscriber
//! depth (a reader that cannot keep up wants the newest data, as with the
//! stack's own buffers). One thread of the bridge, with an iceoryx2 node of
//! its own, publishes the queued samples into the local stack: each is
//! copied into a loaned sample in place, checked with `validate` there
//! (a sample that fails is dropped and counted, never published) and keeps
//! the sender's sequence number and stamp.

use crate::config::InRoute;
use crate::wire::{TypeTag, key_expr};
use ipc_types::{Message, Topic, with_message_type};
use mfnav_plumbing::{PlumbingError, Publisher, Stack, Throttle};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;
use zenoh::Wait as _;
use zenoh::sample::Locality;

/// Counters of one topic taken in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct InCounts {
    /// Samples published into the local stack.
    pub published: u64,
    /// Samples refused for their type tag or length (another layout).
    pub wrong_type: u64,
    /// Samples that failed `validate`, dropped.
    pub malformed: u64,
    /// Oldest samples dropped because the queue was full.
    pub overflowed: u64,
}

struct Slot {
    queue: VecDeque<Vec<u8>>,
    depth: usize,
    counts: InCounts,
}

/// What Zenoh's callbacks and the publishing thread share.
pub struct Inbox {
    slots: Mutex<Vec<Slot>>,
    ready: Condvar,
    stop: AtomicBool,
}

impl Inbox {
    fn new(routes: &[InRoute]) -> Self {
        Self {
            slots: Mutex::new(
                routes
                    .iter()
                    .map(|r| Slot {
                        queue: VecDeque::new(),
                        depth: r.topic.qos().subscriber_buffer.max(1),
                        counts: InCounts::default(),
                    })
                    .collect(),
            ),
            ready: Condvar::new(),
            stop: AtomicBool::new(false),
        }
    }

    fn push(&self, route: usize, bytes: Vec<u8>) {
        let mut slots = self.slots.lock().unwrap_or_else(|p| p.into_inner());
        let slot = &mut slots[route];
        if slot.queue.len() >= slot.depth {
            slot.queue.pop_front();
            slot.counts.overflowed += 1;
        }
        slot.queue.push_back(bytes);
        drop(slots);
        self.ready.notify_one();
    }

    fn count(&self, route: usize, f: impl FnOnce(&mut InCounts)) {
        let mut slots = self.slots.lock().unwrap_or_else(|p| p.into_inner());
        f(&mut slots[route].counts);
    }

    /// The counters of every route, in route order.
    pub fn counts(&self) -> Vec<InCounts> {
        let slots = self.slots.lock().unwrap_or_else(|p| p.into_inner());
        slots.iter().map(|s| s.counts).collect()
    }

    /// Ends the publishing thread.
    pub fn stop(&self) {
        self.stop.store(true, Ordering::SeqCst);
        self.ready.notify_all();
    }
}

/// The topics taken in: Zenoh subscribers (alive as long as this is) and
/// the thread that publishes into the local stack.
pub struct Incoming {
    inbox: Arc<Inbox>,
    subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    thread: Option<std::thread::JoinHandle<anyhow::Result<()>>>,
}

impl Incoming {
    /// Starts taking in `routes` into the stack of `namespace`.
    pub fn start(
        session: &zenoh::Session,
        namespace: &str,
        routes: &[InRoute],
    ) -> anyhow::Result<Self> {
        let inbox = Arc::new(Inbox::new(routes));
        // The publishers first: the thread's node creates the services, so a
        // layout conflict with the local stack is an error before any
        // sample arrives.
        let (opened_tx, opened_rx) = std::sync::mpsc::channel();
        let thread = {
            let inbox = inbox.clone();
            let namespace = namespace.to_string();
            let topics: Vec<Topic> = routes.iter().map(|r| r.topic).collect();
            std::thread::Builder::new()
                .name("bridge-in".into())
                .spawn(move || publish_loop(&namespace, &topics, &inbox, opened_tx))?
        };
        match opened_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                let _ = thread.join();
                return Err(anyhow::anyhow!(e));
            }
            Err(_) => {
                return Err(match thread.join() {
                    Ok(Err(e)) => e,
                    _ => anyhow::anyhow!("the bridge's publishing thread ended at start"),
                });
            }
        }
        let mut subscribers = Vec::new();
        for (i, r) in routes.iter().enumerate() {
            let key = key_expr(&r.from_namespace, r.topic);
            let tag = with_message_type!(r.topic, M => TypeTag::of::<M>());
            let inbox = inbox.clone();
            let warn = Mutex::new(Throttle::per_second());
            let shown = key.clone();
            let sub = session
                .declare_subscriber(key.clone())
                // Never this session's own samples (a bridge that sends a
                // topic out under another key cannot hear itself anyway).
                .allowed_origin(Locality::Remote)
                .callback(move |sample| {
                    let payload = sample.payload();
                    let attachment = sample.attachment().map(|a| a.to_bytes());
                    if let Err(e) = tag.check(attachment.as_deref(), payload.len()) {
                        inbox.count(i, |c| c.wrong_type += 1);
                        let w = warn.lock().unwrap_or_else(|p| p.into_inner());
                        if let Some(suppressed) = w.admit() {
                            tracing::warn!(key = %shown, suppressed, "sample refused: {e}");
                        }
                        return;
                    }
                    inbox.push(i, payload.to_bytes().into_owned());
                })
                .wait()
                .map_err(|e| anyhow::anyhow!("cannot declare the Zenoh subscriber {key}: {e}"))?;
            subscribers.push(sub);
        }
        Ok(Self {
            inbox,
            subscribers,
            thread: Some(thread),
        })
    }

    /// The counters of every route, in route order.
    pub fn counts(&self) -> Vec<InCounts> {
        self.inbox.counts()
    }

    /// Undeclares the subscribers, ends the thread and reports its result.
    pub fn stop(mut self) -> anyhow::Result<()> {
        self.subscribers.clear();
        self.inbox.stop();
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(anyhow::anyhow!("the bridge's publishing thread panicked")),
            None => Ok(()),
        }
    }
}

impl Drop for Incoming {
    fn drop(&mut self) {
        self.inbox.stop();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A local publisher of some topic, fed with received bytes.
trait Republish {
    /// Publishes `bytes` (a message of the checked length) unless it fails
    /// `validate`: the inner `Err` names why, and nothing was sent.
    fn republish(&self, bytes: &[u8]) -> Result<Result<(), String>, PlumbingError>;
}

impl<M: Message> Republish for Publisher<M> {
    fn republish(&self, bytes: &[u8]) -> Result<Result<(), String>, PlumbingError> {
        let sent = self.try_publish_with(|m| {
            // In place in shared memory: a particle set never touches the stack.
            bytemuck::bytes_of_mut(m).copy_from_slice(bytes);
            m.validate().map_err(|e| e.to_string())?;
            // Keep the sender's numbering (the publish stamps `next_seq`).
            self.set_next_seq(m.header().seq);
            Ok(())
        })?;
        Ok(sent.map(|_| ()))
    }
}

fn publish_loop(
    namespace: &str,
    topics: &[Topic],
    inbox: &Inbox,
    opened: std::sync::mpsc::Sender<Result<(), String>>,
) -> anyhow::Result<()> {
    let setup = || -> anyhow::Result<(Stack, Vec<Box<dyn Republish>>)> {
        let stack = Stack::open(
            namespace,
            &format!("mfnav-bridge-in-{}", std::process::id()),
        )?;
        let mut publishers: Vec<Box<dyn Republish>> = Vec::new();
        for t in topics {
            publishers.push(with_message_type!(*t, M => Box::new(stack.publisher::<M>()?)));
        }
        Ok((stack, publishers))
    };
    let (_stack, publishers) = match setup() {
        Ok(p) => {
            let _ = opened.send(Ok(()));
            p
        }
        Err(e) => {
            let _ = opened.send(Err(format!("{e:#}")));
            return Ok(());
        }
    };
    let warn = Throttle::per_second();
    let mut batch: Vec<(usize, VecDeque<Vec<u8>>)> = Vec::new();
    loop {
        {
            let mut slots = inbox.slots.lock().unwrap_or_else(|p| p.into_inner());
            while !inbox.stop.load(Ordering::SeqCst) && slots.iter().all(|s| s.queue.is_empty()) {
                // The timeout only bounds how long a lost wake-up could
                // delay the stop; samples always notify.
                slots = inbox
                    .ready
                    .wait_timeout(slots, Duration::from_millis(200))
                    .unwrap_or_else(|p| p.into_inner())
                    .0;
            }
            if inbox.stop.load(Ordering::SeqCst) {
                return Ok(());
            }
            for (i, s) in slots.iter_mut().enumerate() {
                if !s.queue.is_empty() {
                    batch.push((i, std::mem::take(&mut s.queue)));
                }
            }
        }
        for (i, queue) in batch.drain(..) {
            for bytes in queue {
                match publishers[i].republish(&bytes)? {
                    Ok(()) => inbox.count(i, |c| c.published += 1),
                    Err(e) => {
                        inbox.count(i, |c| c.malformed += 1);
                        if let Some(suppressed) = warn.admit() {
                            tracing::warn!(
                                topic = topics[i].as_str(),
                                suppressed,
                                "malformed sample from the network dropped: {e}"
                            );
                        }
                    }
                }
            }
        }
    }
}
