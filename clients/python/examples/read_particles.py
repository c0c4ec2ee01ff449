#!/usr/bin/env python3
"""Reads the estimator's particle clouds and summarises them.

    python examples/read_particles.py --namespace mfnav [--json] [--count N]

For each cloud: the number of pose particles, their weighted mean and
standard deviations, the sum of the weights, and the same for the particles
of the active waypoint. The cloud is large (about 250 KiB), published every
few scans, and its service keeps only the newest two per subscriber: a
viewer that falls behind skips clouds, it never slows the estimator.
"""

import argparse
import json
import math

from mfnav_client import DEFAULT_NAMESPACE, ParticleCloud, Subscriber, WaitLoop, open_node


def weighted_stats(particles, keys):
    total = sum(p.weight for p in particles)
    if not particles or total <= 0:
        return total, {k: float("nan") for k in keys}, {k: float("nan") for k in keys}
    mean = {k: sum(getattr(p, k) * p.weight for p in particles) / total for k in keys}
    std = {
        k: math.sqrt(sum((getattr(p, k) - mean[k]) ** 2 * p.weight for p in particles) / total)
        for k in keys
    }
    return total, mean, std


def summarise(c):
    pose = list(c.pose_particles[: c.pose_count])
    wp = list(c.waypoint_particles[: c.waypoint_count])
    pw, pmean, pstd = weighted_stats(pose, ("x", "y"))
    ww, wmean, wstd = weighted_stats(wp, ("x", "y"))
    return {
        "seq": c.header.seq, "stamp_ns": c.header.stamp_ns,
        "pose_count": c.pose_count, "pose_weight_sum": pw, "pose_mean": pmean, "pose_std": pstd,
        "waypoint_index": c.waypoint_index, "waypoint_count": c.waypoint_count,
        "waypoint_weight_sum": ww, "waypoint_mean": wmean, "waypoint_std": wstd,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--namespace", default=DEFAULT_NAMESPACE)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--count", type=int, default=0, help="stop after N clouds (0: never)")
    args = ap.parse_args()

    node = open_node("py-read-particles")
    clouds = Subscriber(node, args.namespace, ParticleCloud)
    loop = WaitLoop()
    loop.input(clouds)
    print("ready", flush=True)
    seen = 0
    while loop.wait() is not None:
        for c in clouds.drain():
            s = summarise(c)
            seen += 1
            if args.json:
                print(json.dumps(s), flush=True)
            else:
                print(f"cloud {s['seq']}: {s['pose_count']} pose particles, mean "
                      f"({s['pose_mean']['x']:.3f}, {s['pose_mean']['y']:.3f}) std "
                      f"({s['pose_std']['x']:.3f}, {s['pose_std']['y']:.3f}); waypoint "
                      f"{s['waypoint_index']}: {s['waypoint_count']} particles", flush=True)
        if args.count and seen >= args.count:
            break


if __name__ == "__main__":
    main()
