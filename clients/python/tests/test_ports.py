"""The Python ports: in-process round trip, and services created by the Rust
side have exactly the buffer settings the Python side asks for."""

import time

import iceoryx2 as iox2

from conftest import rust_bin, unique_namespace
from mfnav_client import BY_TOPIC, QOS, LaserScan, Publisher, Subscriber, open_node
from mfnav_client.ports import _builders
from mfnav_client.topics import MAX_NODES_PER_SERVICE


def test_publish_and_drain_in_process():
    node = open_node("pytest-ports")
    ns = unique_namespace("ports")
    sub = Subscriber(node, ns, LaserScan)
    pub = Publisher(node, ns, LaserScan)

    def fill(m):
        m.header.seq = 5
        m.beam_count = 3
        m.ranges[1] = 2.5

    pub.publish_with(fill)
    m = LaserScan()
    m.header.seq = 6
    pub.publish(m)
    got = sub.drain()
    assert [(g.header.seq, g.beam_count, g.ranges[1]) for g in got] == [(5, 3, 2.5), (6, 0, 0.0)]
    assert pub.subscriber_count() == 1 and sub.publisher_count() == 1
    assert sub.drain() == []


def test_samples_overwritten_in_a_full_buffer_are_counted_as_missed():
    node = open_node("pytest-missed")
    ns = unique_namespace("missed")
    sub = Subscriber(node, ns, LaserScan)
    pub = Publisher(node, ns, LaserScan)
    buffer = QOS["scan"].subscriber_buffer

    def numbered(k):
        def fill(m):
            m.header.seq = k

        return fill

    pub.publish_with(numbered(0))
    assert len(sub.drain()) == 1
    for k in range(1, buffer + 26):
        pub.publish_with(numbered(k))
    got = sub.drain()
    # iceoryx2 keeps the newest samples; the 25 oldest were overwritten.
    assert [m.header.seq for m in got] == list(range(26, buffer + 26))
    assert sub.missed == 25
    pub.publish_with(numbered(buffer + 26))
    sub.drain()
    assert sub.missed == 25


def test_services_made_by_rust_have_the_python_qos(procs):
    ns = unique_namespace("qos")
    echoes = {t: procs(f"echo-{t}", [rust_bin("mfnav"), "echo", t, "--namespace", ns])
              for t in QOS}
    node = open_node("pytest-qos")
    # Each echo creates its topic's services with the Rust settings; opening
    # them (never creating) from Python reads the settings they were made with.
    end = time.monotonic() + 30
    for topic, msg_type in BY_TOPIC.items():
        while True:
            ps_builder, ev_builder, qos = _builders(node, ns, msg_type)
            try:
                pubsub, event = ps_builder.open(), ev_builder.open()
                break
            except (iox2.PublishSubscribeOpenError, iox2.EventOpenError):
                assert time.monotonic() < end, f"mfnav echo {topic} created no service"
                time.sleep(0.05)
        s = pubsub.static_config
        assert s.has_safe_overflow, topic
        assert s.subscriber_max_buffer_size == qos.max_subscriber_buffer, topic
        assert s.history_size == qos.history, topic
        assert s.max_publishers == qos.max_publishers, topic
        assert s.max_subscribers == qos.max_subscribers, topic
        assert s.max_nodes == MAX_NODES_PER_SERVICE, topic
        e = event.static_config
        assert e.max_notifiers == qos.max_publishers + 2, topic
        assert e.max_listeners == qos.max_subscribers + 2, topic
    assert all(e.p.poll() is None for e in echoes.values())
