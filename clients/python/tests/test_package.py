"""The installed package: its version is the Rust workspace's, iceoryx2
stays quiet, and any topic name can be opened with a message type. (The
limits against the services Rust creates: test_ports.py.)"""

import re
import subprocess
import sys

from conftest import REPO, unique_namespace
from mfnav_client import (
    OTHER_TOPIC_QOS, QOS, LaserScan, PoseEstimate, Publisher, Subscriber, WaitLoop,
    open_node, qos_of, service_name,
)
import mfnav_client
import pytest


def test_version_is_the_rust_workspace_version():
    cargo = (REPO / "Cargo.toml").read_text()
    section = cargo.split("[workspace.package]", 1)[1]
    rust = re.search(r'^version\s*=\s*"([^"]+)"', section, re.M).group(1)
    assert mfnav_client.__version__ == rust


def test_importing_prints_no_iceoryx2_notice(tmp_path):
    # A fresh interpreter in an empty directory (no iceoryx2 config file
    # around): opening a node must print nothing.
    code = "import mfnav_client; mfnav_client.open_node('py-quiet')"
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
        check=True,
    )
    assert out.stdout == "" and out.stderr == "", (out.stdout, out.stderr)


def test_any_topic_name_with_a_message_type():
    ns = unique_namespace("free-topic")
    node = open_node("pytest-free-topic")
    pub = Publisher(node, ns, PoseEstimate, topic="pose_from_gps")
    sub = Subscriber(node, ns, PoseEstimate, topic="pose_from_gps")
    assert pub.service == f"{ns}/pose_from_gps"
    loop = WaitLoop()
    loop.input(sub)
    msg = PoseEstimate()
    msg.header.seq = 7
    msg.pose.x = 1.5
    pub.publish(msg)
    events = loop.wait()
    assert ("ready", sub) in events
    got = sub.drain()
    assert [(m.header.seq, m.pose.x) for m in got] == [(7, 1.5)]
    assert qos_of("pose_from_gps") == OTHER_TOPIC_QOS
    # A stack topic keeps the stack's settings whatever type name it is
    # opened with.
    assert qos_of("scan") == QOS["scan"]
    # The same name with another message type is refused by iceoryx2.
    with pytest.raises(Exception):
        Subscriber(node, ns, LaserScan, topic="pose_from_gps")


@pytest.mark.parametrize("name", ["", "a/b", "sp ace"])
def test_bad_topic_names_are_refused(name):
    with pytest.raises(ValueError):
        service_name("ns", name)
