"""Shared helpers of the Python client tests: where the Rust binaries are,
unique namespaces, and child processes that never outlive a test."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import pytest

PYTHON_DIR = Path(__file__).resolve().parents[1]
REPO = PYTHON_DIR.parents[1]
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target")) / "debug"
WORLD = REPO / "deploy" / "worlds" / "fmt-course"
START = "0,0,1.5707963267948966"
EXAMPLES = PYTHON_DIR / "examples"

# The tests use the installed package (run-tests.sh installs it with pip),
# never the checkout: an import from the source tree would hide a packaging
# mistake.
import mfnav_client  # noqa: E402

if Path(mfnav_client.__file__).resolve().parent == PYTHON_DIR / "mfnav_client":
    raise RuntimeError(
        "mfnav_client was imported from the source tree, not the installed package: "
        "run the tests with clients/python/run-tests.sh"
    )


def rust_bin(name: str) -> str:
    """Path of a workspace binary in target/debug. ``MFNAV_BIN`` overrides
    ``mfnav``; ``MFNAV_BIN_<NAME>`` any of them (``MFNAV_BIN_MFNAV_SIM_DRIVER``)."""
    if name == "mfnav" and os.environ.get("MFNAV_BIN"):
        return os.environ["MFNAV_BIN"]
    override = os.environ.get("MFNAV_BIN_" + name.upper().replace("-", "_"))
    if override:
        return override
    path = TARGET / name
    if not path.exists():
        pytest.fail(
            f"{path} is missing: build it first (clients/python/run-tests.sh does: "
            "cargo build -p mfnav -p mfnav-estimator -p mfnav-navigator -p mfnav-drivers)"
        )
    return str(path)


def unique_namespace(tag: str) -> str:
    return f"py{os.getpid()}-{uuid.uuid4().hex[:8]}-{tag}"


class Proc:
    """A child process whose stdout lines are collected by a thread."""

    def __init__(self, name, argv, env=None, cwd=None):
        self.name = name
        self.lines = []
        self._cond = threading.Condition()
        full_env = dict(os.environ)
        full_env.setdefault("RUST_LOG", "warn")
        full_env["PYTHONUNBUFFERED"] = "1"
        if env:
            full_env.update(env)
        self.p = subprocess.Popen(
            [str(a) for a in argv],
            stdout=subprocess.PIPE,
            stderr=None,
            text=True,
            env=full_env,
            cwd=cwd,
        )
        self._t = threading.Thread(target=self._read, daemon=True)
        self._t.start()

    def _read(self):
        for line in self.p.stdout:
            with self._cond:
                self.lines.append(line.rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    @property
    def pid(self):
        return self.p.pid

    def wait_for_line(self, pred, timeout):
        """The first line satisfying ``pred`` within ``timeout`` seconds, or None."""
        end = time.monotonic() + timeout
        seen = 0
        with self._cond:
            while True:
                for line in self.lines[seen:]:
                    if pred(line):
                        return line
                seen = len(self.lines)
                left = end - time.monotonic()
                if left <= 0 or (self.p.poll() is not None and not self._t.is_alive()):
                    return None
                self._cond.wait(min(left, 0.5))

    def wait(self, timeout):
        try:
            return self.p.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def terminate(self, grace=10.0):
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGTERM)
            if self.wait(grace) is None:
                print(f"{self.name} ignored SIGTERM; killing it", file=sys.stderr)
                self.p.kill()
                self.p.wait(10)
        self._t.join(10)
        return self.p.returncode

    def json_lines(self):
        out = []
        for line in list(self.lines):
            line = line.strip()
            if line.startswith("{"):
                out.append(json.loads(line))
        return out


@pytest.fixture
def procs():
    """Start processes with ``procs(name, argv)``; all are ended after the test."""
    started = []

    def start(name, argv, env=None, cwd=None):
        p = Proc(name, argv, env, cwd)
        started.append(p)
        return p

    yield start
    for p in reversed(started):
        if p.p.poll() is None:
            p.terminate()


def python_example(name):
    return [sys.executable, str(EXAMPLES / name)]


def stack_args(ns, seed=1, answer_timeout_ms=20000, mode="lockstep"):
    """Command lines of the lockstep stack in namespace ``ns``."""
    estimator = [
        rust_bin("mfnav-estimator"), "--namespace", ns,
        "--map", WORLD / "map.yaml", "--waypoints", WORLD / "waypoints.yaml",
        "--start", START, "--seed", str(seed),
    ]
    navigator = [rust_bin("mfnav-navigator"), "--namespace", ns, "--deadline-ms", "60000"]
    sim = [
        rust_bin("mfnav-sim-driver"), "--namespace", ns,
        "--map", WORLD / "map.yaml", "--start", START, "--seed", str(seed),
        "--mode", mode, "--answer-timeout-ms", str(answer_timeout_ms),
    ]
    return estimator, navigator, sim


def reaches_map(frame, parents):
    """Whether ``frame`` reaches ``map`` through ``parents`` (child frame id
    -> parent frame id, from received transforms), without a cycle."""
    seen = set()
    while frame != "map":
        if frame in seen or frame not in parents:
            return False
        seen.add(frame)
        frame = parents[frame]
    return True


def wait_for_subscribers(ns, topic, n, timeout=30.0):
    """Waits (test side) until ``n`` subscribers are connected to ``ns/topic``."""
    from mfnav_client import BY_TOPIC, Subscriber, open_node
    from mfnav_client.ports import _open_pair

    node = open_node("pytest-probe")
    pubsub, _, _ = _open_pair(node, ns, BY_TOPIC[topic])
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pubsub.dynamic_config.number_of_subscribers >= n:
            return
        time.sleep(0.05)
    pytest.fail(f"{ns}/{topic}: fewer than {n} subscribers after {timeout} s")
