"""`mfnav view` against a real realtime stack, checked with an independent
Foxglove WebSocket client (tests/foxglove_ws.py, written from the protocol's
specification, not the Rust SDK the view uses)."""

import math
import os
import shutil
import socket
import tempfile
import time

import pytest

from conftest import (
    WORLD, reaches_map, rust_bin, stack_args, unique_namespace, wait_for_subscribers,
)
from foxglove_ws import FoxgloveClient

SCHEMAS = {
    "/map": "foxglove.Grid",
    "/scan": "foxglove.LaserScan",
    "/tf": "foxglove.FrameTransforms",
    "/tf_static": "foxglove.FrameTransforms",
    "/pose": "foxglove.PoseInFrame",
    "/pose/covariance": "foxglove.SceneUpdate",
    "/ground_truth": "foxglove.PoseInFrame",
    "/particles": "foxglove.PosesInFrame",
    "/waypoint_particles": "foxglove.PosesInFrame",
    "/waypoints": "foxglove.SceneUpdate",
    "/path": "foxglove.PosesInFrame",
    "/path_truth": "foxglove.PosesInFrame",
    "/odom": "mfnav.Odometry",
    "/gnss": "mfnav.GnssFix",
    "/cmd_vel": "mfnav.VelocityCommand",
    "/nav_status": "mfnav.NavStatus",
    "/waypoint_states": "mfnav.WaypointStates",
}
# The simulator has no GNSS receiver: everything else must flow.
SILENT = {"/gnss"}
WINDOW_S = 8.0


def map_yaml():
    fields = {}
    for line in (WORLD / "map.yaml").read_text().splitlines():
        if ":" in line and not line.lstrip().startswith("#"):
            k, v = line.split(":", 1)
            fields[k.strip()] = v.strip()
    return fields


def collect(client, seconds):
    """Per topic: log times and the decoded messages, for ``seconds``."""
    got = {}
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        f = client.recv(max(0.01, end - time.monotonic()))
        if f and f[0] == "message":
            _, ch, log_time, payload = f
            got.setdefault(ch.topic, []).append((log_time, time.monotonic(), ch.decode(payload)))
    return got


def start_view(procs, ns, env=None):
    """`mfnav view` of namespace ``ns`` with the world's map and waypoints;
    returns the WebSocket URL it says it serves on."""
    view = procs("view", [
        rust_bin("mfnav"), "view", "--namespace", ns, "--port", "0",
        "--map", WORLD / "map.yaml", "--waypoints", WORLD / "waypoints.yaml",
    ], env=env)
    line = view.wait_for_line(lambda l: l.startswith("mfnav view: ws://"), 60)
    assert line, "mfnav view did not say where it serves"
    return line.split()[2]


def test_mfnav_view_serves_the_stack_to_an_independent_foxglove_client(procs):
    ns = unique_namespace("view")
    url = start_view(procs, ns)
    estimator, navigator, sim = stack_args(ns, mode="realtime")
    procs("estimator", estimator)
    procs("navigator", navigator)
    # The estimator and the view take odometry before the world starts.
    wait_for_subscribers(ns, "odom", 2)
    wait_for_subscribers(ns, "scan", 3)
    procs("sim", sim + ["--time-limit-s", "120"])

    with FoxgloveClient(url) as client:
        assert client.subprotocol == "foxglove.sdk.v1"
        client.wait_for_channels(SCHEMAS, 10)
        for c in client.channels.values():
            assert SCHEMAS[c.topic] == c.schema_name, c.topic
            expected = "json" if c.schema_name.startswith("mfnav.") else "protobuf"
            assert c.encoding == expected, c.topic
        client.subscribe(set(SCHEMAS))
        got = collect(client, WINDOW_S)

    for topic in set(SCHEMAS) - SILENT:
        assert topic in got, f"nothing on {topic}; got {sorted(got)}"

    def rate(topic):
        # Arrivals at the client, first to last (the client's own clock).
        t = [r for _, r, _ in got[topic]]
        return (len(t) - 1) / (t[-1] - t[0])

    print({t: f"{rate(t):.1f} Hz" for t in got if len(got[t]) > 1})
    for topic, least in [("/scan", 35.0), ("/pose", 35.0), ("/particles", 3.0)]:
        assert rate(topic) >= least, f"{topic}: {rate(topic):.1f} Hz < {least}"

    # The map came once, on connect, and is the world's map.
    maps = got["/map"]
    assert len(maps) == 1, f"{len(maps)} maps"
    grid = maps[0][2]
    meta = map_yaml()
    assert math.isclose(grid.cell_size.x, float(meta["resolution"]))
    assert grid.cell_stride == 1 and grid.row_stride == grid.column_count
    rows = len(grid.data) // grid.row_stride
    assert rows * grid.row_stride == len(grid.data) and rows > 10
    assert set(grid.data) <= {0, 100, 255}
    assert grid.fields[0].name == "occupancy"

    scan = got["/scan"][-1][2]
    assert scan.frame_id == "laser" and len(scan.ranges) > 100
    assert scan.end_angle > scan.start_angle

    # Every frame a message is drawn in reaches `map` through the transforms.
    parents = {}
    for topic in ("/tf", "/tf_static"):
        for _, _, m in got[topic]:
            for t in m.transforms:
                parents[t.child_frame_id] = t.parent_frame_id
    assert parents.get("laser") == "base_link"
    frames = {scan.frame_id} | {"base_link", "base_link_truth", "odom"}
    for topic in ("/pose", "/particles", "/waypoints", "/path", "/map"):
        m = got[topic][-1][2]
        frames.add(m.entities[0].frame_id if topic == "/waypoints" else m.frame_id)
    for f in frames:
        assert reaches_map(f, parents), f"{f} does not reach map: {parents}"

    # Particles downsampled to the view's default of 500; the course's ten
    # waypoints with the walls they are measured from.
    particles = got["/particles"][-1][2]
    assert 0 < len(particles.poses) <= 500
    scene = got["/waypoints"][-1][2]
    assert len(scene.entities) == 10
    walled = [e for e in scene.entities if len(e.lines) == 2]
    assert len(walled) >= 5, "most of the course's waypoints have a wall drawn"
    status = got["/nav_status"][-1][2]
    assert "active_waypoint" in status

    # A second viewer gets the map too, on its own connect.
    with FoxgloveClient(url) as late:
        late.wait_for_channels(["/map"], 10)
        late.subscribe({"/map"})
        again = collect(late, 2.0)
    assert len(again.get("/map", [])) == 1


@pytest.fixture
def short_dir():
    """A directory with a short path, removed after the test's processes end
    (it is set up before ``procs``, so torn down after it). iceoryx2 names
    Unix sockets under a root, and a socket's path has at most 107 bytes."""
    d = tempfile.mkdtemp(prefix="mfrv")
    yield d
    shutil.rmtree(d, ignore_errors=True)


def test_mfnav_view_on_a_remote_host_shows_what_its_bridge_brings(short_dir, procs):
    """The operator's side: `mfnav view` in an iceoryx2 root of its own (a
    second "host"), fed only by a bridge from the stack's root."""
    ns = unique_namespace("rview")
    root = f"{short_dir}/i2b"
    config = f"{short_dir}/i2b.toml"
    os.makedirs(root)
    with open(config, "w") as f:
        f.write(f'[global]\nroot-path = "{root}/"\nprefix = "mfrv{os.getpid()}_"\n')
    remote = {"MFNAV_ICEORYX2_CONFIG": config}
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"

    topics = ["pose", "scan", "particles"]
    out = sum((["--out", t] for t in topics), [])
    procs("bridge A", [rust_bin("mfnav"), "bridge", "--namespace", ns, *out,
                       "--listen", endpoint, "--no-multicast", "--report-s", "0"])
    into = sum((["--in", t] for t in topics), [])
    procs("bridge B", [rust_bin("mfnav"), "bridge", "--namespace", ns, *into,
                       "--connect", endpoint, "--no-multicast", "--report-s", "0"], env=remote)
    url = start_view(procs, ns, env=remote)
    estimator, navigator, sim = stack_args(ns, mode="realtime")
    procs("estimator", estimator)
    procs("navigator", navigator)
    # Bridge A subscribes to the stack's topics before the world starts.
    wait_for_subscribers(ns, "scan", 3)
    wait_for_subscribers(ns, "pose", 2)
    procs("sim", sim + ["--time-limit-s", "120"])

    with FoxgloveClient(url) as client:
        client.wait_for_channels(SCHEMAS, 10)
        client.subscribe(set(SCHEMAS))
        # Until Zenoh's routes are up the view has nothing to send.
        collect(client, 2.0)
        got = collect(client, WINDOW_S)

    def rate(topic):
        t = [r for _, r, _ in got[topic]]
        return (len(t) - 1) / (t[-1] - t[0])

    print({t: f"{rate(t):.1f} Hz" for t in got if len(got[t]) > 1})
    for topic, least in [("/scan", 35.0), ("/pose", 35.0), ("/particles", 1.5)]:
        assert topic in got and len(got[topic]) > 1, f"nothing on {topic}; got {sorted(got)}"
        assert rate(topic) >= least, f"{topic}: {rate(topic):.1f} Hz < {least}"
    # Only what the bridge brings: the stack's other topics never reach
    # the remote root.
    for topic in ("/odom", "/cmd_vel", "/ground_truth"):
        assert topic not in got, f"{topic} reached the remote view without a bridge"
    scan = got["/scan"][-1][2]
    assert scan.frame_id == "laser" and len(scan.ranges) > 100
