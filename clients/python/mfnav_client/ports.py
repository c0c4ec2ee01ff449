"""Opening mfnav services from Python, the way the Rust plumbing does.

- :func:`open_node` creates an iceoryx2 node and removes stale resources of
  dead nodes first.
- :class:`Publisher` sends a message and then notifies the paired event
  service; :class:`Subscriber` owns the listener that wakes the process.
- :class:`WaitLoop` waits on an iceoryx2 ``WaitSet`` (epoll) with optional
  deadlines and timers. SIGINT/SIGTERM end the wait. Nothing here sleeps or
  polls.
"""

import ctypes
import signal
import threading

import iceoryx2 as iox2

from .topics import MAX_NODES_PER_SERVICE, qos_of, service_name


def open_node(name: str):
    """An iceoryx2 IPC node named ``name``, after dead-node cleanup."""
    node = (
        iox2.NodeBuilder.new()
        .name(iox2.NodeName.new(name))
        .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
        .create(iox2.ServiceType.Ipc)
    )
    node.try_cleanup_dead_nodes()
    return node


def _topic(msg_type, topic):
    """``topic``, or the stack's topic of ``msg_type`` when it is None."""
    if topic is not None:
        return topic
    if msg_type.TOPIC is None:
        raise ValueError(
            f"{msg_type.__name__} has no topic of its own in the stack: name one (topic=...)"
        )
    return msg_type.TOPIC


def _builders(node, namespace: str, msg_type, topic=None):
    """The publish-subscribe and event service builders of ``topic`` (by
    default ``msg_type``'s topic in the stack), configured exactly as the
    Rust plumbing configures them."""
    topic = _topic(msg_type, topic)
    qos = qos_of(topic)
    name = iox2.ServiceName.new(service_name(namespace, topic))
    pubsub = (
        node.service_builder(name)
        .publish_subscribe(msg_type)
        .enable_safe_overflow(True)
        .subscriber_max_buffer_size(qos.max_subscriber_buffer)
        .history_size(qos.history)
        .max_publishers(qos.max_publishers)
        .max_subscribers(qos.max_subscribers)
        .max_nodes(MAX_NODES_PER_SERVICE)
    )
    event = (
        node.service_builder(name)
        .event()
        .max_notifiers(qos.max_publishers + 2)
        .max_listeners(qos.max_subscribers + 2)
        .max_nodes(MAX_NODES_PER_SERVICE)
    )
    return pubsub, event, qos


def _open_pair(node, namespace: str, msg_type, topic=None):
    pubsub, event, qos = _builders(node, namespace, msg_type, topic)
    return pubsub.open_or_create(), event.open_or_create(), qos


class Publisher:
    """A typed publisher on ``<namespace>/<topic>`` with its notifier;
    ``topic`` defaults to the stack's topic of ``msg_type``.

    Unlike the Rust publisher it does not renumber: the caller sets
    ``header.seq`` (a third-party driver numbers its own samples).
    """

    def __init__(self, node, namespace: str, msg_type, topic: str = None):
        self.msg_type = msg_type
        self.service = service_name(namespace, _topic(msg_type, topic))
        self._pubsub, self._event, _ = _open_pair(node, namespace, msg_type, topic)
        self._port = self._pubsub.publisher_builder().create()
        self._notifier = self._event.notifier_builder().create()

    def publish(self, msg) -> None:
        """Copies ``msg`` into shared memory, sends it, then notifies."""
        self._port.send_copy(msg)
        self._notifier.notify()

    def publish_with(self, fill) -> None:
        """Loans a zeroed sample, lets ``fill(payload)`` write it in place, sends, notifies."""
        uninit = self._port.loan_uninit()
        ctypes.memset(uninit.payload_ptr, 0, ctypes.sizeof(self.msg_type))
        fill(uninit.payload().contents)
        uninit.assume_init().send()
        self._notifier.notify()

    def subscriber_count(self) -> int:
        return self._pubsub.dynamic_config.number_of_subscribers


class SequenceGaps:
    """The last ``header.seq`` seen from each recent publisher and the
    samples skipped between consecutive ones (the Rust plumbing's
    ``gaps::SequenceGaps``): a number at or below the previous one is a new
    start, the first one heard from a publisher is not a loss."""

    KEPT = 16

    def __init__(self):
        self._last = {}  # publisher id -> last seq, most recently heard last
        self.missed = 0

    def observe(self, publisher, seq: int) -> int:
        prev = self._last.pop(publisher, None)
        skipped = 0 if prev is None else max(seq - prev - 1, 0)
        if prev is None and len(self._last) == self.KEPT:
            self._last.pop(next(iter(self._last)))
        self._last[publisher] = seq
        self.missed += skipped
        return skipped


class Subscriber:
    """A typed subscriber on ``<namespace>/<topic>`` with its listener;
    ``topic`` defaults to the stack's topic of ``msg_type``."""

    def __init__(self, node, namespace: str, msg_type, topic: str = None):
        self.msg_type = msg_type
        self.service = service_name(namespace, _topic(msg_type, topic))
        self._pubsub, self._event, qos = _open_pair(node, namespace, msg_type, topic)
        self._port = (
            self._pubsub.subscriber_builder()
            .buffer_size(qos.subscriber_buffer)
            .create()
        )
        self.listener = self._event.listener_builder().create()
        self._gaps = SequenceGaps()

    def drain(self):
        """Every pending sample, oldest first, as copies (the shared-memory
        samples are released at once, so a slow script holds none)."""
        out = []
        while True:
            sample = self._port.receive()
            if sample is None:
                return out
            msg = self.msg_type()
            ctypes.memmove(
                ctypes.addressof(msg), sample.payload_ptr, ctypes.sizeof(msg)
            )
            self._gaps.observe(sample.header.publisher_id.value, msg.header.seq)
            sample.delete()
            out.append(msg)

    @property
    def missed(self) -> int:
        """Samples overwritten in this subscriber's full buffer before it
        took them (the publishers never wait), from the jumps in each
        publisher's ``header.seq`` after its first sample received here: the
        Rust ``Subscriber::missed``."""
        return self._gaps.missed

    def publisher_count(self) -> int:
        return self._pubsub.dynamic_config.number_of_publishers


_stop_requested = threading.Event()
_handlers_installed = False


def _request_stop(signum, frame):
    _stop_requested.set()


def _install_signal_handlers():
    """SIGINT/SIGTERM end the wait; SIGCONT (after SIGSTOP) does not."""
    global _handlers_installed
    if _handlers_installed or threading.current_thread() is not threading.main_thread():
        return
    signal.signal(signal.SIGINT, _request_stop)
    signal.signal(signal.SIGTERM, _request_stop)
    # A handler (doing nothing) so that SIGCONT is seen as what it is.
    signal.signal(signal.SIGCONT, lambda signum, frame: None)
    _handlers_installed = True


def stop_requested() -> bool:
    """True once SIGINT or SIGTERM arrived (after a :class:`WaitLoop` was made)."""
    return _stop_requested.is_set()


class WaitLoop:
    """An iceoryx2 ``WaitSet`` over subscribers' listeners and timers.

    ``wait()`` blocks until something happens and returns a list of events
    ``("ready", sub)``, ``("deadline", sub)`` or ``("timer", index)``; it
    returns ``None`` on SIGINT/SIGTERM. A ready subscriber's listener is
    already drained; its samples wait in :meth:`Subscriber.drain`.

    A process stopped with SIGSTOP and resumed with SIGCONT goes on waiting.
    (Linux ends a pending ``epoll_wait`` with EINTR on SIGCONT, which
    iceoryx2's own signal handling reports as an interrupt; so the wait set
    runs with its signal handling disabled and Python's handlers for SIGINT
    and SIGTERM decide.)
    """

    def __init__(self):
        _install_signal_handlers()
        self._waitset = (
            iox2.WaitSetBuilder.new()
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
        self._inputs = []  # (guard, subscriber)
        self._timers = []

    def input(self, sub: Subscriber, deadline_s: float = None) -> None:
        if deadline_s is None:
            guard = self._waitset.attach_notification(sub.listener)
        else:
            guard = self._waitset.attach_deadline(
                sub.listener, iox2.Duration.from_secs_f64(deadline_s)
            )
        self._inputs.append((guard, sub))

    def timer(self, period_s: float) -> int:
        guard = self._waitset.attach_interval(iox2.Duration.from_secs_f64(period_s))
        self._timers.append(guard)
        return len(self._timers) - 1

    def wait(self):
        while True:
            if _stop_requested.is_set():
                return None
            ids, result = self._waitset.wait_and_process()
            if _stop_requested.is_set():
                return None
            if ids or result not in (
                iox2.WaitSetRunResult.Interrupt,
                iox2.WaitSetRunResult.TerminationRequest,
            ):
                break
            # EINTR without a stop request (SIGCONT, another signal): wait on.
        events = []
        for attachment in ids:
            for guard, sub in self._inputs:
                if attachment.has_event_from(guard):
                    sub.listener.try_wait()
                    events.append(("ready", sub))
                elif attachment.has_missed_deadline(guard):
                    events.append(("deadline", sub))
            for i, guard in enumerate(self._timers):
                if attachment.has_event_from(guard):
                    events.append(("timer", i))
        return events
