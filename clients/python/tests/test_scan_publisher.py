"""The stack runs with the Python scan publisher instead of the simulated LIDAR.

Run 1 (normal) records its scans with ``scan_publisher.py record``; run 2 has
the sim driver's ``--no-scan`` and ``scan_publisher.py publish`` feeding those
scans back, one per ground-truth tick. Same seed, bit-identical scans: the
estimator must answer every scan and give the very same poses as run 1.
"""

import pytest

from conftest import python_example, rust_bin, stack_args, unique_namespace, wait_for_subscribers

SIM_TIME_S = "4"


def run(procs, ns, extra_sim, python_argv, python_subscribes):
    py = procs("python-" + ns, python_example("scan_publisher.py") + python_argv + ["--namespace", ns])
    assert py.wait_for_line(lambda l: l == "ready", 30), "scan_publisher.py did not start"
    echo = procs("echo-" + ns, [rust_bin("mfnav"), "echo", "pose", "--json", "--namespace", ns])
    estimator, navigator, sim = stack_args(ns)
    procs("estimator-" + ns, estimator)
    procs("navigator-" + ns, navigator)
    wait_for_subscribers(ns, "pose", 2)
    wait_for_subscribers(ns, "odom", 1)
    wait_for_subscribers(ns, python_subscribes, 1)
    driver = procs("sim-" + ns, sim + ["--time-limit-s", SIM_TIME_S] + extra_sim)
    code = driver.wait(120)
    echo.wait_for_line(lambda l: False, 1.0)
    py.terminate()
    echo.terminate()
    return code, {j["seq"]: j for j in echo.json_lines()}, py


def test_stack_runs_on_scans_from_the_python_publisher(procs, tmp_path):
    log = tmp_path / "scans.bin"
    code, live, rec = run(procs, unique_namespace("scan-rec"), [],
                          ["record", "--out", str(log)], "scan")
    assert code == 5, f"normal run: sim exit {code}"
    assert len(live) >= 100
    assert any(l.startswith("recorded ") for l in rec.lines)

    code, external, pub = run(procs, unique_namespace("scan-ext"), ["--no-scan"],
                              ["publish", "--scans", str(log)], "ground_truth")
    assert code == 5, f"--no-scan run with the Python LIDAR: sim exit {code} (see its stderr)"
    published = [l for l in pub.lines if l.startswith("published ")]
    assert published, pub.lines[-5:]
    assert sorted(external) == sorted(live), "the --no-scan run answered other scans"
    for seq in live:
        assert external[seq] == live[seq], f"pose {seq} differs with the Python LIDAR"
