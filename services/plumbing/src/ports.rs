//! The node of a process and its typed ports.

use crate::gaps::SequenceGaps;
use crate::{PlumbingError, Throttle};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::node::{Node, NodeView};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use ipc_types::{Message, Topic, service_name, validate_namespace};
use std::cell::{Cell, RefCell};
use std::collections::HashSet;

type PubSubPort<M> = iceoryx2::port::publisher::Publisher<ipc::Service, M, ()>;
type SubPort<M> = iceoryx2::port::subscriber::Subscriber<ipc::Service, M, ()>;
type RawSample<M> = iceoryx2::sample::Sample<ipc::Service, M, ()>;
type PubSubService<M> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, M, ()>;
type EventService = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// Nodes that may open one service at once (processes, viewers, recorders).
const MAX_NODES_PER_SERVICE: usize = 32;

/// One process's membership in a stack: its iceoryx2 node and namespace.
pub struct Stack {
    node: Node<ipc::Service>,
    namespace: String,
}

impl Stack {
    /// Joins the stack in `namespace` as node `node_name`.
    ///
    /// Before anything else, removes the stale resources of dead nodes (iceoryx2's
    /// own dead-node cleanup), so that a stack restarted after a crash or
    /// `kill -9` can create its services again.
    pub fn open(namespace: &str, node_name: &str) -> Result<Self, PlumbingError> {
        validate_namespace(namespace)?;
        crate::quiet_iceoryx2();
        crate::load_iceoryx2_config()?;
        // From here on SIGINT/SIGTERM are recorded, not fatal.
        crate::signals::install_termination_handler();
        let name = NodeName::new(node_name).map_err(|e| PlumbingError::Node {
            node: node_name.to_string(),
            reason: format!("{e:?}"),
        })?;
        let node = NodeBuilder::new()
            .name(&name)
            .create::<ipc::Service>()
            .map_err(|e| PlumbingError::Node {
                node: node_name.to_string(),
                reason: format!("{e:?}"),
            })?;
        let cleanup = node.try_cleanup_dead_nodes();
        if cleanup.cleanups > 0 {
            tracing::info!(
                nodes = cleanup.cleanups,
                "removed the stale resources of dead iceoryx2 nodes"
            );
        }
        if cleanup.failed_cleanups > 0 {
            // Another process may be cleaning them up at the same moment, or
            // they belong to another user; iceoryx2 retries on the next start.
            tracing::debug!(
                nodes = cleanup.failed_cleanups,
                "could not remove the stale resources of some dead iceoryx2 nodes"
            );
        }
        Ok(Self {
            node,
            namespace: namespace.to_string(),
        })
    }

    /// Joins the stack in `namespace` as its one node called `role` (a
    /// launcher: one per namespace). Refused, naming the process, when a
    /// live node of that role already is in the namespace.
    pub fn open_exclusive(namespace: &str, role: &str) -> Result<Self, PlumbingError> {
        let name = format!("{role}@{namespace}");
        let stack = Self::open(namespace, &name)?;
        let me = std::process::id();
        let mut other = None;
        let listed = Node::<ipc::Service>::list(Config::global_config(), |state| {
            if let iceoryx2::node::NodeState::Alive(view) = &state
                && let Some(details) = view.details()
                && details.name().as_str() == name
                && details.process_id().value() as u32 != me
            {
                other = Some(details.process_id().value() as u32);
                return CallbackProgression::Stop;
            }
            CallbackProgression::Continue
        });
        if let Err(e) = listed {
            return Err(PlumbingError::Node {
                node: name,
                reason: format!("cannot list the nodes: {e:?}"),
            });
        }
        match other {
            Some(pid) => Err(PlumbingError::Owned {
                namespace: namespace.to_string(),
                role: role.to_string(),
                pid,
            }),
            None => Ok(stack),
        }
    }

    /// The namespace all service names are prefixed with.
    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// The underlying iceoryx2 node, for ports outside the stack's topics
    /// (the latency benchmark's own services).
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// Opens (or creates) the publish-subscribe service of `M`'s topic and its
    /// event service, and creates a publisher with a notifier.
    pub fn publisher<M: Message>(&self) -> Result<Publisher<M>, PlumbingError> {
        self.publisher_on::<M>(&service_name(&self.namespace, M::TOPIC), M::TOPIC)
    }

    /// Like [`Stack::publisher`] on an explicit service name (used by the
    /// benchmark for its own payload types), with the QoS of `qos_of`.
    pub fn publisher_on<M: Message>(
        &self,
        service: &str,
        qos_of: Topic,
    ) -> Result<Publisher<M>, PlumbingError> {
        let (pubsub, event) = self.open_pair::<M>(service, qos_of)?;
        let port = pubsub
            .publisher_builder()
            .create()
            .map_err(|e| open_error(service, "publisher", e))?;
        let notifier = event
            .notifier_builder()
            .create()
            .map_err(|e| open_error(service, "notifier", e))?;
        Ok(Publisher {
            service: service.to_string(),
            factory: pubsub,
            port,
            notifier,
            next_seq: Cell::new(0),
            initialized: RefCell::new(HashSet::new()),
        })
    }

    /// Opens (or creates) the publish-subscribe service of `M`'s topic and its
    /// event service, and creates a subscriber with a listener.
    pub fn subscriber<M: Message>(&self) -> Result<Subscriber<M>, PlumbingError> {
        self.subscriber_on::<M>(&service_name(&self.namespace, M::TOPIC), M::TOPIC)
    }

    /// Like [`Stack::subscriber`] on an explicit service name.
    pub fn subscriber_on<M: Message>(
        &self,
        service: &str,
        qos_of: Topic,
    ) -> Result<Subscriber<M>, PlumbingError> {
        self.subscriber_with_buffer(service, qos_of, qos_of.qos().subscriber_buffer)
    }

    /// A subscriber of `M`'s topic with the deepest buffer its service
    /// allows (`Qos::max_subscriber_buffer`): for a recorder, which must
    /// keep every sample while the stack runs faster than it is scheduled.
    pub fn deep_subscriber<M: Message>(&self) -> Result<Subscriber<M>, PlumbingError> {
        let service = service_name(&self.namespace, M::TOPIC);
        self.subscriber_with_buffer(&service, M::TOPIC, M::TOPIC.qos().max_subscriber_buffer)
    }

    fn subscriber_with_buffer<M: Message>(
        &self,
        service: &str,
        qos_of: Topic,
        buffer: usize,
    ) -> Result<Subscriber<M>, PlumbingError> {
        let (pubsub, event) = self.open_pair::<M>(service, qos_of)?;
        let port = pubsub
            .subscriber_builder()
            .buffer_size(buffer)
            .create()
            .map_err(|e| open_error(service, "subscriber", e))?;
        let listener = event
            .listener_builder()
            .create()
            .map_err(|e| open_error(service, "listener", e))?;
        Ok(Subscriber {
            service: service.to_string(),
            factory: pubsub,
            port,
            listener,
            taken: RefCell::new(None),
            dropped: Cell::new(0),
            received: Cell::new(0),
            gaps: RefCell::new(SequenceGaps::new()),
            warnings: Throttle::per_second(),
        })
    }

    fn open_pair<M: Message>(
        &self,
        service: &str,
        qos_of: Topic,
    ) -> Result<(PubSubService<M>, EventService), PlumbingError> {
        let name = ServiceName::new(service).map_err(|e| open_error(service, "service name", e))?;
        let qos = qos_of.qos();
        let pubsub = self
            .node
            .service_builder(&name)
            .publish_subscribe::<M>()
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(qos.max_subscriber_buffer)
            .history_size(qos.history)
            .max_publishers(qos.max_publishers)
            .max_subscribers(qos.max_subscribers)
            .max_nodes(MAX_NODES_PER_SERVICE)
            .open_or_create()
            .map_err(|e| match e {
                PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                    iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError::IncompatibleTypes,
                ) => PlumbingError::IncompatibleType {
                    service: service.to_string(),
                    expected: <M as Message>::type_name(),
                    existing: existing_type_name(&name)
                        .unwrap_or_else(|| "an unknown type".to_string()),
                },
                other => open_error(service, "publish-subscribe service", other),
            })?;
        let event = self
            .node
            .service_builder(&name)
            .event()
            .max_notifiers(qos.max_publishers + 2)
            .max_listeners(qos.max_subscribers + 2)
            .max_nodes(MAX_NODES_PER_SERVICE)
            .open_or_create()
            .map_err(|e| open_error(service, "event service", e))?;
        Ok((pubsub, event))
    }
}

fn open_error(service: &str, what: &'static str, e: impl std::fmt::Debug) -> PlumbingError {
    PlumbingError::Open {
        service: service.to_string(),
        what,
        reason: format!("{e:?}"),
    }
}

/// The payload type name an existing publish-subscribe service was created with.
fn existing_type_name(name: &ServiceName) -> Option<String> {
    let details = <ipc::Service as iceoryx2::service::Service>::details(
        name,
        Config::global_config(),
        MessagingPattern::PublishSubscribe,
    )
    .ok()??;
    Some(
        details
            .static_details
            .publish_subscribe()
            .message_type_details()
            .payload
            .type_name()
            .to_string(),
    )
}

/// Names of all services that currently exist in `namespace` (both messaging
/// patterns; a name appears once per pattern).
pub fn list_services(namespace: &str) -> Result<Vec<String>, PlumbingError> {
    crate::load_iceoryx2_config()?;
    let prefix = format!("{namespace}/");
    let mut names = Vec::new();
    <ipc::Service as iceoryx2::service::Service>::list(Config::global_config(), |s| {
        let n = s.static_details.name().to_string();
        if n.starts_with(&prefix) {
            names.push(n);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| PlumbingError::Wait(format!("cannot list services: {e:?}")))?;
    names.sort();
    Ok(names)
}

/// What `mfnav list` shows of one publish-subscribe service.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceInfo {
    /// The service name, `<namespace>/<topic>`.
    pub name: String,
    /// The part after the namespace.
    pub topic: String,
    /// The payload's versioned type name (`mfnav::LaserScan.v1`).
    pub type_name: String,
    /// Bytes per sample.
    pub payload_size: usize,
    /// The largest buffer a subscriber may take (samples before the oldest
    /// is overwritten): the topic's `Qos::max_subscriber_buffer`.
    pub subscriber_buffer: usize,
    /// Samples a late subscriber receives.
    pub history: usize,
    /// Publishers allowed at once.
    pub max_publishers: usize,
    /// Subscribers allowed at once.
    pub max_subscribers: usize,
    /// Processes (nodes) that have the service open.
    pub nodes: usize,
    /// Publishers now: the notifiers of the paired event service (every
    /// publisher of the stack and of its Python client has one).
    pub publishers: Option<usize>,
    /// Subscribers now: the listeners of the paired event service.
    pub subscribers: Option<usize>,
}

/// The publish-subscribe services of `stack`'s namespace that exist now, by
/// name, with their settings and port counts. Opens nothing of the data
/// path (the counts come from the paired event services, opened by
/// `stack`'s node and closed again).
pub fn service_infos(stack: &Stack) -> Result<Vec<ServiceInfo>, PlumbingError> {
    let prefix = format!("{}/", stack.namespace());
    let mut infos = Vec::new();
    <ipc::Service as iceoryx2::service::Service>::list(Config::global_config(), |s| {
        let name = s.static_details.name().to_string();
        let is_pubsub = matches!(
            s.static_details.messaging_pattern(),
            iceoryx2::service::static_config::messaging_pattern::MessagingPattern::PublishSubscribe(
                _
            )
        );
        if !name.starts_with(&prefix) || !is_pubsub {
            return CallbackProgression::Continue;
        }
        let ps = s.static_details.publish_subscribe();
        let payload = &ps.message_type_details().payload;
        infos.push(ServiceInfo {
            topic: name[prefix.len()..].to_string(),
            name,
            type_name: payload.type_name().to_string(),
            payload_size: payload.size(),
            subscriber_buffer: ps.subscriber_max_buffer_size(),
            history: ps.history_size(),
            max_publishers: ps.max_publishers(),
            max_subscribers: ps.max_subscribers(),
            nodes: s.dynamic_details.as_ref().map_or(0, |d| d.nodes.len()),
            publishers: None,
            subscribers: None,
        });
        CallbackProgression::Continue
    })
    .map_err(|e| PlumbingError::Wait(format!("cannot list services: {e:?}")))?;
    infos.sort_by(|a, b| a.name.cmp(&b.name));
    for info in &mut infos {
        let Ok(name) = ServiceName::new(&info.name) else {
            continue;
        };
        if let Ok(event) = stack.node().service_builder(&name).event().open() {
            let d = event.dynamic_config();
            info.publishers = Some(d.number_of_notifiers());
            info.subscribers = Some(d.number_of_listeners());
        }
    }
    Ok(infos)
}

/// A typed publisher with its paired notifier.
pub struct Publisher<M: Message> {
    service: String,
    factory: PubSubService<M>,
    port: PubSubPort<M>,
    notifier: Notifier<ipc::Service>,
    next_seq: Cell<u64>,
    /// Chunk addresses this publisher has initialised (see `publish_overwrite`).
    initialized: RefCell<HashSet<usize>>,
}

impl<M: Message> Publisher<M> {
    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }

    /// Loans a zeroed sample in shared memory, lets `fill` write it in place
    /// (large messages never touch the stack), stamps the header's sequence
    /// number, sends it and notifies the listeners. Returns the sequence
    /// number used.
    pub fn publish_with(&self, fill: impl FnOnce(&mut M)) -> Result<u64, PlumbingError> {
        self.publish_inner(true, |m| {
            fill(m);
            Ok::<(), std::convert::Infallible>(())
        })
        .map(|sent| sent.expect("an infallible fill always sends"))
    }

    /// Like [`Publisher::publish_with`] for a `fill` that can fail: on `Err`
    /// the loaned sample is returned to the pool unsent (no subscriber ever
    /// sees a half-filled sample) and the error is handed back.
    pub fn try_publish_with<E>(
        &self,
        fill: impl FnOnce(&mut M) -> Result<(), E>,
    ) -> Result<Result<u64, E>, PlumbingError> {
        self.publish_inner(true, fill)
    }

    /// Like [`Publisher::publish_with`], but without zero-filling a sample
    /// memory that this publisher has filled before: `fill` finds the content
    /// of an earlier sample (a valid `M`, zeroed on the memory's first use)
    /// and must write every field it publishes, counts included. For large
    /// payloads (point clouds, particle sets, the benchmark's blobs) this
    /// saves a write of the whole sample per publish: the cost of a publish
    /// then no longer grows with the payload size.
    pub fn publish_overwrite(&self, fill: impl FnOnce(&mut M)) -> Result<u64, PlumbingError> {
        self.publish_inner(false, |m| {
            fill(m);
            Ok::<(), std::convert::Infallible>(())
        })
        .map(|sent| sent.expect("an infallible fill always sends"))
    }

    #[allow(unsafe_code)]
    fn publish_inner<E>(
        &self,
        always_zero: bool,
        fill: impl FnOnce(&mut M) -> Result<(), E>,
    ) -> Result<Result<u64, E>, PlumbingError> {
        let send_err = |e: &dyn std::fmt::Debug| PlumbingError::Send {
            service: self.service.clone(),
            reason: format!("{e:?}"),
        };
        let mut sample = self.port.loan_uninit().map_err(|e| send_err(&e))?;
        let address = sample.payload().as_ptr() as usize;
        // A chunk this publisher already initialised still holds that valid
        // `M`: only this publisher writes its data segment, and iceoryx2 does
        // not clear chunks when it recycles them.
        let first_use = self.initialized.borrow_mut().insert(address);
        // SAFETY: a `Message` is `bytemuck::Pod`, so all-zero bytes are a
        // valid `M`; a chunk seen before holds a fully written `M` (see above).
        // Zeroing in place keeps large messages off the stack.
        let mut sample = unsafe {
            if always_zero || first_use {
                core::ptr::write_bytes(sample.payload_mut().as_mut_ptr(), 0, 1);
            }
            sample.assume_init()
        };
        if let Err(e) = fill(sample.payload_mut()) {
            // Dropping an unsent sample returns its chunk to the pool.
            return Ok(Err(e));
        }
        let seq = self.next_seq.get();
        sample.payload_mut().header_mut().seq = seq;
        sample.send().map_err(|e| send_err(&e))?;
        self.next_seq.set(seq + 1);
        self.notifier.notify().map_err(|e| send_err(&e))?;
        Ok(Ok(seq))
    }

    /// Publishes a copy of `msg` (its sequence number is replaced).
    pub fn publish(&self, msg: &M) -> Result<u64, PlumbingError>
    where
        M: Copy,
    {
        self.publish_with(|m| *m = *msg)
    }

    /// Subscribers currently connected to the service.
    pub fn subscriber_count(&self) -> usize {
        self.factory.dynamic_config().number_of_subscribers()
    }

    /// Sequence number the next sample will get.
    pub fn next_seq(&self) -> u64 {
        self.next_seq.get()
    }

    /// Continues numbering at `seq` (a restarted process resumes its count).
    pub fn set_next_seq(&self, seq: u64) {
        self.next_seq.set(seq);
    }
}

/// Counts of one [`Subscriber::drain`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Drained {
    /// Valid samples handed to the callback.
    pub delivered: usize,
    /// Samples that failed `validate()` and were dropped.
    pub dropped: usize,
}

/// A received, validated sample, read in place in shared memory. While it is
/// held, the publisher cannot reuse its memory (iceoryx2 counts the loan), so
/// holding one per subscriber is safe; drop it to return it.
pub struct Received<M: Message> {
    sample: RawSample<M>,
}

impl<M: Message> std::ops::Deref for Received<M> {
    type Target = M;
    fn deref(&self) -> &M {
        self.sample.payload()
    }
}

impl<M: Message> std::fmt::Debug for Received<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Received")
            .field(self.sample.payload())
            .finish()
    }
}

/// A typed subscriber with the listener that wakes its process.
pub struct Subscriber<M: Message> {
    service: String,
    factory: PubSubService<M>,
    port: SubPort<M>,
    listener: Listener<ipc::Service>,
    /// A sample [`Subscriber::poll`] took from the buffer and no receive has
    /// handed out yet (at most one: with the one a process holds, iceoryx2's
    /// borrow limit of two is kept).
    taken: RefCell<Option<RawSample<M>>>,
    dropped: Cell<u64>,
    received: Cell<u64>,
    /// Sequence numbers per publisher: what the full buffer overwrote.
    gaps: RefCell<SequenceGaps<UniquePublisherId>>,
    warnings: Throttle,
}

impl<M: Message> Subscriber<M> {
    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }

    /// The listener the [`crate::WaitLoop`] waits on.
    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }

    /// Hands every pending valid sample, oldest first, to `on_sample`.
    /// Samples that fail `validate()` are dropped, counted, and logged at
    /// most once per second.
    pub fn drain(&self, mut on_sample: impl FnMut(&M)) -> Result<Drained, PlumbingError> {
        let mut counts = Drained::default();
        while let Some(sample) = self.receive_raw()? {
            match sample.payload().validate() {
                Ok(()) => {
                    counts.delivered += 1;
                    on_sample(sample.payload());
                }
                Err(e) => {
                    counts.dropped += 1;
                    self.dropped.set(self.dropped.get() + 1);
                    self.warn_rate_limited(&e);
                }
            }
        }
        Ok(counts)
    }

    /// The oldest pending valid sample, held in shared memory (no copy) until
    /// the returned guard is dropped; malformed samples before it are dropped
    /// and counted as in [`Subscriber::drain`].
    pub fn next(&self) -> Result<Option<Received<M>>, PlumbingError> {
        while let Some(sample) = self.receive_raw()? {
            match sample.payload().validate() {
                Ok(()) => return Ok(Some(Received { sample })),
                Err(e) => {
                    self.dropped.set(self.dropped.get() + 1);
                    self.warn_rate_limited(&e);
                }
            }
        }
        Ok(None)
    }

    /// Drains all pending samples and keeps the newest valid one in shared
    /// memory (no copy); `None` when nothing valid was pending.
    pub fn take_latest(&self) -> Result<Option<Received<M>>, PlumbingError> {
        let mut last = None;
        while let Some(s) = self.next()? {
            // The older sample goes back to the publisher's pool here.
            last = Some(s);
        }
        Ok(last)
    }

    /// Replaces `held` with the newest pending valid sample, if any (true
    /// then). Unlike `*held = take_latest()?`, at most one sample beside
    /// `held` is borrowed at a time: iceoryx2 lets a subscriber hold two, and
    /// a process that keeps its last sample while two more are queued would
    /// otherwise fail with `ExceedsMaxBorrows`.
    pub fn replace_with_latest(
        &self,
        held: &mut Option<Received<M>>,
    ) -> Result<bool, PlumbingError> {
        let mut replaced = false;
        while let Some(s) = self.next()? {
            // The sample held until now goes back to the publisher here.
            *held = Some(s);
            replaced = true;
        }
        Ok(replaced)
    }

    /// Drains all pending samples and returns a copy of the newest valid one.
    pub fn latest(&self) -> Result<Option<M>, PlumbingError>
    where
        M: Copy,
    {
        let mut last = None;
        self.drain(|m| last = Some(*m))?;
        Ok(last)
    }

    /// True when samples (valid or not) wait in the buffer: a few loads from
    /// shared memory, no syscall. A connection failure also answers true, so
    /// that the caller's `drain` reports it.
    pub fn has_samples(&self) -> bool {
        self.taken.borrow().is_some() || self.port.has_samples().unwrap_or(true)
    }

    /// Like [`Subscriber::has_samples`], for a process that polls its
    /// buffer (the wait loop's poll windows): the oldest pending sample is
    /// taken from the buffer already and kept for the next `drain`, `next`
    /// or `replace_with_latest`. Polling by receiving keeps the receive path
    /// in this core's caches while the process waits, so the sample is
    /// handed over at once when it comes; found by `has_samples`, the
    /// receive that follows took 2-6 us on this machine class from a core
    /// woken shortly before (`mfnav bench`, periodic runs).
    pub fn poll(&self) -> bool {
        if self.taken.borrow().is_some() {
            return true;
        }
        match self.port.receive() {
            Ok(Some(sample)) => {
                *self.taken.borrow_mut() = Some(sample);
                true
            }
            Ok(None) => false,
            // The next receive reports it.
            Err(_) => true,
        }
    }

    /// The sample [`Subscriber::poll`] took, else the oldest in the buffer;
    /// counted as received.
    fn receive_raw(&self) -> Result<Option<RawSample<M>>, PlumbingError> {
        let sample = match self.taken.borrow_mut().take() {
            Some(s) => Some(s),
            None => self.port.receive().map_err(|e| PlumbingError::Receive {
                service: self.service.clone(),
                reason: format!("{e:?}"),
            })?,
        };
        if let Some(s) = &sample {
            self.received.set(self.received.get() + 1);
            // The header is plain data, readable in a sample that fails
            // validation too (a malformed sample is not a lost one).
            self.gaps
                .borrow_mut()
                .observe(s.header().publisher_id(), s.payload().header().seq);
        }
        Ok(sample)
    }

    /// Busy-polls until a valid sample arrives and hands it to `on_sample`.
    /// Only for the latency benchmark's floor: it burns a core.
    pub fn spin_receive(&self, on_sample: impl FnOnce(&M)) -> Result<(), PlumbingError> {
        let mut on_sample = Some(on_sample);
        loop {
            let got = self.drain(|m| {
                if let Some(f) = on_sample.take() {
                    f(m);
                }
            })?;
            if got.delivered > 0 {
                return Ok(());
            }
            std::hint::spin_loop();
        }
    }

    /// Publishers currently connected to the service.
    pub fn publisher_count(&self) -> usize {
        self.factory.dynamic_config().number_of_publishers()
    }

    /// Subscribers currently connected to the service, this one included.
    pub fn subscriber_count(&self) -> usize {
        self.factory.dynamic_config().number_of_subscribers()
    }

    /// Samples dropped as malformed since the port was created.
    pub fn dropped(&self) -> u64 {
        self.dropped.get()
    }

    /// Samples this subscriber never received: overwritten in its full
    /// buffer before it took them (iceoryx2 keeps the newest), counted from
    /// the jumps in each publisher's sequence numbers after the first sample
    /// this port received from it (what a publisher sent before that is not
    /// counted: the port may not have existed yet).
    pub fn missed(&self) -> u64 {
        self.gaps.borrow().missed()
    }

    /// Samples received (valid or not) since the port was created.
    pub fn received(&self) -> u64 {
        self.received.get()
    }

    fn warn_rate_limited(&self, e: &ipc_types::ValidationError) {
        if let Some(held_back) = self.warnings.admit() {
            tracing::warn!(
                service = %self.service,
                dropped_total = self.dropped.get(),
                held_back,
                "dropped a malformed sample: {e}"
            );
        }
    }
}
