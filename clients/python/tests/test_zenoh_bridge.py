"""A Python process on the far side of the Zenoh bridge: the example
``zenoh_poses.py`` (eclipse-zenoh, no iceoryx2) receives a realtime stack's
poses through ``mfnav bridge`` and decodes them with the mirrors."""

import json
import socket
import subprocess

from conftest import (
    python_example, rust_bin, stack_args, unique_namespace, wait_for_subscribers,
)
from mfnav_client import BY_TOPIC, PoseEstimate
from mfnav_client.wire import TagMismatch, decode, type_tag


def test_the_python_tags_are_the_bridges():
    out = subprocess.run([rust_bin("mfnav"), "bridge", "--tags"], check=True,
                         capture_output=True, text=True).stdout
    rust = {line.split()[0]: line.split()[2] for line in out.splitlines()}
    assert set(rust) == set(BY_TOPIC)
    for topic, cls in BY_TOPIC.items():
        assert type_tag(cls) == rust[topic], topic


def test_a_sample_of_another_layout_is_refused_naming_both():
    good = PoseEstimate()
    tag = type_tag(PoseEstimate).encode()
    assert decode(PoseEstimate, good.to_bytes(), tag).header.seq == 0
    other = tag.replace(b".v2;", b".v1;")
    for attachment, payload in [(other, good.to_bytes()), (None, good.to_bytes()),
                                (tag, good.to_bytes()[:-8])]:
        try:
            decode(PoseEstimate, payload, attachment)
        except TagMismatch as e:
            if attachment is other:
                assert "PoseEstimate.v1" in str(e) and "PoseEstimate.v2" in str(e), e
        else:
            raise AssertionError(f"accepted {attachment!r} with {len(payload)} bytes")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_python_zenoh_subscriber_gets_every_pose_through_the_bridge(procs):
    ns = unique_namespace("zenoh")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    bridge = procs("bridge", [rust_bin("mfnav"), "bridge", "--namespace", ns, "--out", "pose",
                              "--listen", endpoint, "--no-multicast", "--report-s", "0",
                              "--json"])
    remote = procs("zenoh_poses", python_example("zenoh_poses.py")
                   + ["--namespace", ns, "--connect", endpoint, "--no-multicast", "--json"])
    assert remote.wait_for_line(lambda l: l == "ready", 30), "the Zenoh example did not start"
    echo = procs("echo", [rust_bin("mfnav"), "echo", "pose", "--json", "--namespace", ns])
    estimator, navigator, sim = stack_args(ns, mode="realtime")
    procs("estimator", estimator)
    procs("navigator", navigator)
    # The bridge, echo and the navigator listen before the world starts.
    wait_for_subscribers(ns, "pose", 3)
    wait_for_subscribers(ns, "odom", 1)
    driver = procs("sim", sim + ["--time-limit-s", "4"])
    assert driver.wait(120) == 5, "the sim driver should stop at its time limit (exit 5)"

    echo.wait_for_line(lambda l: False, 1.0)
    rust = {j["seq"]: j for j in echo.json_lines()}
    last = max(rust)
    assert last >= 100, f"too few poses from the stack: {last}"
    remote.wait_for_line(lambda l: l.startswith("{") and json.loads(l)["seq"] == last, 10)
    remote.terminate()
    bridge.terminate()
    python = {j["seq"]: j for j in remote.json_lines()}
    missing = sorted(set(rust) - set(python))
    # Zenoh drops under congestion by design; on loopback at 40 Hz nothing
    # should be lost, a few at worst on a loaded machine.
    assert len(missing) <= len(rust) // 50, f"the Zenoh side missed {len(missing)}: {missing[:10]}"
    for seq, p in python.items():
        r = rust[seq]
        for key in ("stamp_ns", "scan_seq", "covariance", "pose"):
            assert p[key] == r[key], f"pose {seq}: {key} {p[key]} != {r[key]}"
    status = [j for j in bridge.json_lines() if j.get("final")]
    assert status and status[-1]["out"]["pose"]["sent"] >= len(python), status
