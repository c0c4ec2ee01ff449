"""`mfnav up` with a robot outside the descriptor: the Python example
`robot_driver.py` is the only process beside the stack (scan and odometry
from it, `deploy/external-driver.toml`), or only the LIDAR beside the
stack's simulator (`deploy/external-lidar.toml`). Either way the robot must
localise and reach the course's first waypoints."""

import math
import time

from conftest import REPO, START, WORLD, python_example, rust_bin, unique_namespace
import mfnav_client
from mfnav_client import GroundTruth, NavStatus, PoseEstimate, Subscriber, WaitLoop, open_node


def follow(ns, seconds, waypoints_wanted):
    """Watches poses, ground truth and the navigator for up to ``seconds``;
    returns (highest active waypoint, worst pose error, the errors when a
    waypoint was reached (m), poses seen)."""
    node = open_node("pytest-external")
    poses = Subscriber(node, ns, PoseEstimate)
    truths = Subscriber(node, ns, GroundTruth)
    status = Subscriber(node, ns, NavStatus)
    loop = WaitLoop()
    for s in (poses, truths, status):
        loop.input(s)
    loop.timer(0.5)
    truth_at = {}
    active, worst, seen, error = 0, 0.0, 0, None
    at_waypoints = []
    end = time.monotonic() + seconds
    while time.monotonic() < end and active < waypoints_wanted:
        if loop.wait() is None:
            break
        for t in truths.drain():
            truth_at[t.header.stamp_ns] = (t.pose.x, t.pose.y)
        for s in status.drain():
            if s.active_waypoint > active and active > 0 and error is not None:
                at_waypoints.append(error)
            active = max(active, s.active_waypoint)
        for p in poses.drain():
            seen += 1
            # The pose of a scan, against the truth at the nearest tick
            # (within one 20 ms tick) once the filter has settled.
            near = [k for k in truth_at if abs(k - p.header.stamp_ns) <= 20_000_000]
            if seen > 40 and near:
                k = min(near, key=lambda k: abs(k - p.header.stamp_ns))
                tx, ty = truth_at[k]
                error = math.hypot(p.pose.x - tx, p.pose.y - ty)
                worst = max(worst, error)
        if len(truth_at) > 500:
            for k in sorted(truth_at)[:-200]:
                del truth_at[k]
    return active, worst, at_waypoints, seen


def run(procs, descriptor, robot_args, ns, mfnav=None, env=None, world=WORLD, cwd=None):
    """``mfnav up DESCRIPTOR`` (the workspace's binary unless ``mfnav`` is
    given, with ``env``, in ``cwd``) and the Python robot beside it on
    ``world``."""
    up = procs("mfnav up", [mfnav or rust_bin("mfnav"), "up", descriptor,
                            "--namespace", ns, "--quiet"], env=env, cwd=cwd)
    map_yaml = world / "map.yaml"
    end = time.monotonic() + 60
    while not map_yaml.exists() and time.monotonic() < end:
        time.sleep(0.1)
    robot = procs("robot_driver", python_example("robot_driver.py")
                  + ["--namespace", ns, "--map", map_yaml] + robot_args)
    assert robot.wait_for_line(lambda l: l == "ready", 60), "the Python robot did not start"
    # Waypoint 3 is about 35 s into the course.
    active, worst, at_waypoints, seen = follow(ns, 90, 3)
    robot.terminate()
    up.terminate()
    assert seen > 200, f"only {seen} poses from the stack"
    assert active >= 3, f"the robot did not get past waypoint 2 (active {active})"
    # The estimator's default mode is odometry corrected at the waypoints
    # (the paper's method): the error grows along a corridor and is taken
    # out where a waypoint's wall constraint applies. Lost would be metres.
    assert worst < 1.5, f"pose error up to {worst:.2f} m"
    assert len(at_waypoints) >= 2 and max(at_waypoints) < 0.3, (
        f"errors when waypoints were reached: {at_waypoints}"
    )


def test_the_python_robot_drives_the_stack(procs):
    run(procs, REPO / "deploy" / "external-driver.toml", ["--start", START],
        unique_namespace("ext-robot"))


def test_the_python_lidar_on_the_stack_simulator(procs):
    run(procs, REPO / "deploy" / "external-lidar.toml", ["--scan-only"],
        unique_namespace("ext-lidar"))


def test_the_python_robot_drives_an_installed_stack(procs, tmp_path):
    """The new user's walk: ``cargo install --path clients/mfnav`` (one
    binary, the shipped descriptors inside), this package installed with pip
    (the test runner's venv), and the example beside ``mfnav up
    external-driver`` run from an empty folder with nothing of the build on
    the search path."""
    import os
    import subprocess
    prefix = tmp_path / "prefix"
    target = os.environ.get("CARGO_TARGET_DIR", str(REPO / "target"))
    built = subprocess.run(
        ["cargo", "install", "--locked", "--debug", "--path", "clients/mfnav",
         "--root", prefix],
        cwd=REPO, env={**os.environ, "CARGO_TARGET_DIR": target}, capture_output=True,
        text=True,
    )
    assert built.returncode == 0, f"cargo install failed:\n{built.stderr}"
    assert sorted(p.name for p in (prefix / "bin").iterdir()) == ["mfnav"]
    cache = tmp_path / "cache"
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "XDG_CACHE_HOME": str(cache)}
    version = mfnav_client.__version__
    world = cache / "mfnav" / version / "deploy" / "worlds" / "fmt-course"
    empty = tmp_path / "work"
    empty.mkdir()
    run(procs, "external-driver", ["--start", START], unique_namespace("ext-installed"),
        mfnav=prefix / "bin" / "mfnav", env=env, world=world, cwd=empty)
