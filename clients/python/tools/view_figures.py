#!/usr/bin/env python3
"""Figures of the live view and the recorder on a realtime stack (the
README's "Watching a stack" table).

Starts the paper's course in realtime (estimator, navigator, simulator as
separate processes, in a namespace of its own), `mfnav view` with one client
subscribed to every channel (the protocol client of tests/foxglove_ws.py),
and `mfnav record` with every channel; after ``--seconds`` it reports the
view's CPU use (user + system time from /proc over wall time, % of one
core), the rate of every channel at the client, and the recording's size per
second and per minute.

    cargo build --release --bins
    clients/python/run-tests.sh -k view   # makes the venv with websockets/protobuf
    clients/python/.venv/bin/python clients/python/tools/view_figures.py --seconds 60
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
sys.path.insert(0, str(HERE.parent / "tests"))
from foxglove_ws import FoxgloveClient  # noqa: E402

WORLD = REPO / "deploy" / "worlds" / "fmt-course"
START = "0,0,1.5707963267948966"


def cpu_seconds(pid):
    stat = Path(f"/proc/{pid}/stat").read_text()
    fields = stat[stat.rfind(")") + 1:].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--bin-dir", type=Path, default=REPO / "target" / "release")
    ap.add_argument("--json", action="store_true", help="one JSON object instead of text")
    args = ap.parse_args()
    b = lambda name: str(args.bin_dir / name)  # noqa: E731
    ns = f"figures-{uuid.uuid4().hex[:8]}"
    tmp = Path(tempfile.mkdtemp(prefix="mfnav-view-figures-"))
    rec_file = tmp / "run.mcap"
    procs = []

    def start(argv, **kw):
        p = subprocess.Popen([str(a) for a in argv], **kw)
        procs.append(p)
        return p

    try:
        start([b("mfnav-estimator"), "--namespace", ns, "--map", WORLD / "map.yaml",
               "--waypoints", WORLD / "waypoints.yaml", "--start", START, "--seed", "1"])
        start([b("mfnav-navigator"), "--namespace", ns, "--mode", "realtime"])
        view = start([b("mfnav"), "view", "--namespace", ns, "--port", "0",
                      "--map", WORLD / "map.yaml", "--waypoints", WORLD / "waypoints.yaml"],
                     stdout=subprocess.PIPE, text=True)
        line = view.stdout.readline()
        url = line.split()[2]
        recorder = start([b("mfnav"), "record", "-o", rec_file, "--namespace", ns,
                          "--map", WORLD / "map.yaml", "--waypoints", WORLD / "waypoints.yaml"])
        time.sleep(2.0)  # subscribers up before the world clock starts
        sim_started = time.monotonic()
        start([b("mfnav-sim-driver"), "--namespace", ns, "--map", WORLD / "map.yaml",
               "--start", START, "--seed", "1", "--mode", "realtime"])
        with FoxgloveClient(url) as client:
            client.wait_for_channels(["/scan", "/pose", "/particles", "/map"], 10)
            client.subscribe({c.topic for c in client.channels.values()})
            # Measure once the stack is running.
            counts = {}
            warm_end = time.monotonic() + 2.0
            while time.monotonic() < warm_end:
                client.recv(0.1)
            cpu0, wall0 = cpu_seconds(view.pid), time.monotonic()
            end = wall0 + args.seconds
            while time.monotonic() < end:
                f = client.recv(0.1)
                if f and f[0] == "message":
                    counts[f[1].topic] = counts.get(f[1].topic, 0) + 1
            cpu1, wall1 = cpu_seconds(view.pid), time.monotonic()
        recorder.send_signal(signal.SIGINT)
        recorded_s = time.monotonic() - sim_started
        recorder.wait(30)
        size = rec_file.stat().st_size
        wall = wall1 - wall0
        result = {
            "seconds": round(wall, 1),
            "view_cpu_percent_of_one_core": round(100.0 * (cpu1 - cpu0) / wall, 2),
            "client_rates_hz": {t: round(n / wall, 1) for t, n in sorted(counts.items())},
            # The whole file (map, attachments, index) over the run recorded.
            "recording_mb_per_s": round(size / recorded_s / 1e6, 3),
            "recording_mb_per_min": round(size / recorded_s * 60 / 1e6, 1),
        }
        if args.json:
            print(json.dumps(result))
        else:
            print(f"over {result['seconds']} s of the paper's course, realtime:")
            print(f"  mfnav view CPU, one client on every channel: "
                  f"{result['view_cpu_percent_of_one_core']} % of one core")
            for t, hz in result["client_rates_hz"].items():
                print(f"  {t:<22} {hz:>6} Hz at the client")
            print(f"  mfnav record (every channel, zstd): {result['recording_mb_per_s']} MB/s, "
                  f"{result['recording_mb_per_min']} MB per minute")
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
        for f in tmp.iterdir():
            f.unlink()
        tmp.rmdir()


if __name__ == "__main__":
    main()
