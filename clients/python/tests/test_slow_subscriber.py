"""A paused Python subscriber never slows the stack.

A realtime run (the sim driver paced by the wall clock at the LIDAR's 40 Hz);
two Python subscribers (``print_poses.py`` on pose and waypoints, and the
scan logger of ``scan_publisher.py`` on the 16 KiB scans) are stopped with
SIGSTOP for six seconds. An observer process measures the pose rate and the
scan -> pose delay before, during and after: they must stay as they were
(safe overflow: a full buffer of a stopped subscriber drops its oldest
sample instead of blocking the publisher). After SIGCONT the stopped
processes go on receiving new samples.
"""

import json
import sys
from pathlib import Path
import signal
import time

from conftest import python_example, stack_args, unique_namespace, wait_for_subscribers

STOP_AT, RESUME_AT, END_AT = 5.0, 11.0, 14.0


def window(obs, a, b):
    scans = {o["seq"]: o["t"] for o in obs if o["topic"] == "scan"}
    poses = [o for o in obs if o["topic"] == "pose" and a <= o["t"] < b]
    rate = len(poses) / (b - a)
    delays = sorted((p["t"] - scans[p["scan_seq"]]) * 1e3 for p in poses if p["scan_seq"] in scans)
    return rate, delays, poses


def pct(v, p):
    return v[round((len(v) - 1) * p)] if v else float("nan")


def last_pose_seq(proc):
    seqs = [j["seq"] for j in proc.json_lines() if j.get("topic") == "pose"]
    return max(seqs) if seqs else None



def settled_after_stop(victims, measure):
    """What the stopped victims have output, once it is all in: each is in
    the stopped state (`T` in /proc/PID/stat) and the measure has not changed
    for half a second (lines written just before the stop may still be in a
    pipe or a reader thread; under CI load that took more than 0.3 s)."""
    deadline = time.monotonic() + 10
    for v in victims:
        while time.monotonic() < deadline:
            with open(f"/proc/{v.p.pid}/stat") as f:
                if f.read().rsplit(")", 1)[1].split()[0] == "T":
                    break
            time.sleep(0.01)
    last, since = measure(), time.monotonic()
    while time.monotonic() - since < 0.5 and time.monotonic() < deadline:
        time.sleep(0.05)
        now = measure()
        if now != last:
            last, since = now, time.monotonic()
    return last

def test_a_stopped_python_subscriber_does_not_slow_the_pipeline(procs, tmp_path):
    ns = unique_namespace("sigstop")
    estimator, navigator, sim = stack_args(ns, mode="realtime")
    procs("estimator", estimator)
    procs("navigator", navigator)
    observer = procs("observer", [sys.executable,
                                  str(Path(__file__).parent / "observer.py"), ns])
    assert observer.wait_for_line(lambda l: l == "ready", 30)
    poses_victim = procs("print_poses", python_example("print_poses.py") + ["--namespace", ns, "--json"])
    scan_log = tmp_path / "scans.bin"
    scans_victim = procs("scan_logger", python_example("scan_publisher.py")
                         + ["record", "--namespace", ns, "--out", str(scan_log)])
    victims = [poses_victim, scans_victim]
    for v in victims:
        assert v.wait_for_line(lambda l: l == "ready", 30)
    wait_for_subscribers(ns, "odom", 1)
    procs("sim", sim + ["--time-limit-s", "18"])

    first = observer.wait_for_line(lambda l: '"pose"' in l, 30)
    assert first, "no pose within 30 s"
    t0 = json.loads(first)["t"]

    def sleep_until(s):
        time.sleep(max(0.0, t0 + s - time.monotonic()))

    sleep_until(STOP_AT)
    for v in victims:
        v.p.send_signal(signal.SIGSTOP)
    at_stop = settled_after_stop(victims, lambda: (len(poses_victim.lines), scan_log.stat().st_size))
    sleep_until(RESUME_AT)
    at_resume = (len(poses_victim.lines), scan_log.stat().st_size)
    newest_at_resume = max(o["seq"] for o in observer.json_lines() if o["topic"] == "pose")
    for v in victims:
        v.p.send_signal(signal.SIGCONT)
    sleep_until(END_AT)

    obs = observer.json_lines()
    base_rate, base_delay, _ = window(obs, t0 + 1.0, t0 + STOP_AT)
    stop_rate, stop_delay, stopped = window(obs, t0 + STOP_AT + 0.5, t0 + RESUME_AT)
    after_rate, after_delay, _ = window(obs, t0 + RESUME_AT + 0.5, t0 + END_AT)
    print(f"pose rate Hz: before {base_rate:.1f}, stopped {stop_rate:.1f}, resumed {after_rate:.1f}; "
          f"scan->pose delay ms p50/p95: before {pct(base_delay, .5):.2f}/{pct(base_delay, .95):.2f}, "
          f"stopped {pct(stop_delay, .5):.2f}/{pct(stop_delay, .95):.2f}, "
          f"resumed {pct(after_delay, .5):.2f}/{pct(after_delay, .95):.2f}")
    assert base_rate > 30, f"the realtime stack should run near 40 Hz, got {base_rate:.1f}"
    assert abs(stop_rate - base_rate) <= 0.1 * base_rate, "pose rate changed while stopped"
    assert abs(after_rate - base_rate) <= 0.1 * base_rate, "pose rate changed after resuming"

    def limit(b):
        return max(2 * b, b + 10.0)

    assert pct(stop_delay, .5) <= limit(pct(base_delay, .5)), "median scan->pose delay grew"
    assert pct(stop_delay, .95) <= limit(pct(base_delay, .95)), "p95 scan->pose delay grew"
    seqs = [p["seq"] for p in stopped]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs))), "poses lost while a subscriber was stopped"

    # Stopped means stopped; resumed, they go on with new samples.
    assert at_resume == at_stop, "a stopped subscriber kept working"
    for v in victims:
        assert v.p.poll() is None, f"{v.name} exited after SIGCONT"
    poses_victim.wait_for_line(lambda l: False, 1.0)
    assert last_pose_seq(poses_victim) > newest_at_resume, "print_poses.py got no new pose after SIGCONT"
    assert scan_log.stat().st_size > at_resume[1], "the scan logger got no scan after SIGCONT"
