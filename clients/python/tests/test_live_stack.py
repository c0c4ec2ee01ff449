"""The Python client against a real lockstep stack (estimator, navigator and
sim driver as separate processes)."""

import json

from conftest import (
    python_example, rust_bin, stack_args, unique_namespace, wait_for_subscribers,
)

SIM_TIME_S = "5"


def test_python_subscriber_receives_the_poses_the_stack_published(procs):
    ns = unique_namespace("poses")
    py = procs("print_poses", python_example("print_poses.py") + ["--namespace", ns, "--json"])
    assert py.wait_for_line(lambda l: l == "ready", 30), "the Python subscriber did not start"
    particles = procs("read_particles", python_example("read_particles.py")
                      + ["--namespace", ns, "--json", "--count", "3"])
    assert particles.wait_for_line(lambda l: l == "ready", 30)
    echo = procs("echo", [rust_bin("mfnav"), "echo", "pose", "--json", "--namespace", ns])
    estimator, navigator, sim = stack_args(ns)
    procs("estimator", estimator)
    procs("navigator", navigator)
    # Python, echo and the navigator listen to the pose before the world starts.
    wait_for_subscribers(ns, "pose", 3)
    wait_for_subscribers(ns, "odom", 1)
    driver = procs("sim", sim + ["--time-limit-s", SIM_TIME_S])
    assert driver.wait(120) == 5, "the sim driver should stop at its time limit (exit 5)"

    # Both subscribers have had everything once the last pose shows up in each.
    def last_seq(p):
        seqs = [j["seq"] for j in p.json_lines() if j.get("topic", "pose") == "pose"]
        return max(seqs) if seqs else None

    # Let the readers hand over the last lines.
    echo.wait_for_line(lambda l: False, 1.0)
    rust_last = last_seq(echo)
    assert rust_last is not None and rust_last >= 100, f"too few poses from the stack: {rust_last}"
    py.wait_for_line(lambda l: l.startswith("{") and json.loads(l).get("seq") == rust_last
                     and json.loads(l).get("topic") == "pose", 10)
    # The subscriber wakes for poses and waypoints separately: the last
    # cycle's waypoints may be printed after its pose.
    py.wait_for_line(lambda l: l.startswith("{") and json.loads(l).get("topic") == "waypoints"
                     and json.loads(l).get("pose_seq") == rust_last, 10)
    py.terminate()
    echo.terminate()

    rust = {j["seq"]: j for j in echo.json_lines()}
    python = {j["seq"]: j for j in py.json_lines() if j["topic"] == "pose"}
    waypoints = [j for j in py.json_lines() if j["topic"] == "waypoints"]
    assert sorted(rust) == list(range(rust_last + 1)), "mfnav echo missed poses"
    assert sorted(python) == sorted(rust), (
        f"the Python subscriber missed {sorted(set(rust) - set(python))[:10]}"
    )
    for seq, r in rust.items():
        p = python[seq]
        for key in ("stamp_ns", "scan_seq", "odom_seq", "particle_count",
                    "effective_sample_size", "covariance"):
            assert p[key] == r[key], f"pose {seq}: {key} {p[key]} != {r[key]}"
        assert p["pose"] == r["pose"], f"pose {seq}: {p['pose']} != {r['pose']}"
        assert bool(p["flags"] & 1) == r["feedback_applied"]
        assert p["scan_seq"] == seq  # lockstep: pose k answers scan k
    # The particle reader saw clouds of the configured size with normalised weights.
    assert particles.wait(10) == 0, "read_particles.py --count 3 should end by itself"
    clouds = particles.json_lines()
    assert len(clouds) == 3
    for c in clouds:
        assert c["pose_count"] == python[0]["particle_count"]
        assert abs(c["pose_weight_sum"] - 1.0) < 1e-6
        assert c["pose_std"]["x"] < 1.0 and c["pose_std"]["y"] < 1.0
    # The waypoints came along, one per pose, and name the course.
    # Both topics have the same buffer depth, so a reader that kept every
    # pose kept every waypoint state too.
    missing = sorted(set(python) - {w["pose_seq"] for w in waypoints})
    assert not missing, f"waypoint states missing for poses {missing[:10]}"
    assert len(waypoints) == len(python)
    assert waypoints[-1]["count"] == 10 and waypoints[-1]["pose_seq"] == rust_last
