"""Topic names, service names and per-topic buffer settings.

Mirrors ``ipc-types/src/topics.rs``: every service is ``<namespace>/<topic>``,
publish-subscribe with safe overflow (a full subscriber buffer drops its oldest
sample, so a slow or stopped Python script never blocks a Rust publisher),
and a paired event service of the same name. A Python port opening a service
must ask for the same limits as the Rust processes, or iceoryx2 refuses it.
"""

from dataclasses import dataclass

DEFAULT_NAMESPACE = "mfnav"
#: Nodes that may open one service at once (plumbing's MAX_NODES_PER_SERVICE).
MAX_NODES_PER_SERVICE = 32


@dataclass(frozen=True)
class Qos:
    subscriber_buffer: int
    #: The service's largest subscriber buffer (what a recorder asks for).
    max_subscriber_buffer: int
    history: int
    max_publishers: int
    max_subscribers: int


_DEFAULT = Qos(
    subscriber_buffer=16, max_subscriber_buffer=64, history=0, max_publishers=2, max_subscribers=8
)

QOS = {
    "scan": _DEFAULT,
    "odom": Qos(64, 128, 0, 2, 8),
    "gnss": _DEFAULT,
    "ground_truth": _DEFAULT,
    "pose": Qos(16, 64, 1, 2, 8),
    "waypoints": Qos(16, 64, 1, 2, 8),
    "particles": Qos(2, 2, 1, 2, 8),
    "cmd_vel": _DEFAULT,
    "nav_status": Qos(8, 8, 1, 2, 8),
}

#: All topics, in pipeline order (``Topic::ALL``).
ALL_TOPICS = list(QOS)

#: The settings of a topic of one's own (not one of the stack's).
OTHER_TOPIC_QOS = _DEFAULT


def qos_of(topic: str) -> Qos:
    """The buffer settings of ``topic``: the stack's for its own topics,
    :data:`OTHER_TOPIC_QOS` for any other."""
    return QOS.get(topic, OTHER_TOPIC_QOS)


def service_name(namespace: str, topic: str) -> str:
    """The iceoryx2 service name of ``topic`` in ``namespace``: any topic
    name (letters, digits, ``_``, ``-``, ``.``), not only the stack's."""
    if not topic or not all(c.isalnum() or c in "_-." for c in topic):
        raise ValueError(
            f"bad topic name {topic!r}: letters, digits, '_', '-' and '.' "
            f"(the stack's topics: {', '.join(QOS)})"
        )
    if not namespace or "/" in namespace:
        raise ValueError(f"bad namespace {namespace!r}: a non-empty name without '/'")
    return f"{namespace}/{topic}"
