#!/usr/bin/env python3
"""Prints the estimator's poses and waypoints as the robot drives.

    python examples/print_poses.py --namespace mfnav [--json] [--count N]

Text mode prints one line per pose and a line whenever the active waypoint
changes; ``--json`` prints one JSON object per sample (``"topic": "pose"`` or
``"waypoints"``) with the full-precision values, which the tests compare with
``mfnav echo pose --json``. Waits on the paired event services (no polling);
Ctrl-C ends it.
"""

import argparse
import json
import sys

from mfnav_client import (
    DEFAULT_NAMESPACE, PoseEstimate, Subscriber, WaitLoop, WaypointStates, open_node,
)
from mfnav_client.messages import WaypointStatus


def pose_json(m):
    return {
        "topic": "pose", "seq": m.header.seq, "stamp_ns": m.header.stamp_ns,
        "pose": {"x": m.pose.x, "y": m.pose.y, "yaw": m.pose.yaw},
        "covariance": list(m.covariance), "effective_sample_size": m.effective_sample_size,
        "particle_count": m.particle_count, "scan_seq": m.scan_seq, "odom_seq": m.odom_seq,
        "flags": m.flags,
    }


def waypoints_json(m):
    return {
        "topic": "waypoints", "seq": m.header.seq, "stamp_ns": m.header.stamp_ns,
        "pose_seq": m.pose_seq, "active_index": m.active_index, "count": m.count,
        "waypoints": [
            {"nominal": [w.nominal_x, w.nominal_y], "corrected": [w.corrected_x, w.corrected_y],
             "status": WaypointStatus.NAMES.get(w.status, str(w.status))}
            for w in m.valid()
        ],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--namespace", default=DEFAULT_NAMESPACE)
    ap.add_argument("--json", action="store_true", help="JSON lines")
    ap.add_argument("--count", type=int, default=0, help="stop after N poses (0: never)")
    args = ap.parse_args()

    node = open_node("py-print-poses")
    poses = Subscriber(node, args.namespace, PoseEstimate)
    waypoints = Subscriber(node, args.namespace, WaypointStates)
    loop = WaitLoop()
    loop.input(poses)
    loop.input(waypoints)
    print("ready", flush=True)

    seen = 0
    active = None
    while True:
        events = loop.wait()
        if events is None:
            break
        # Waypoints first: the estimator publishes them just before the pose.
        for w in waypoints.drain():
            if args.json:
                print(json.dumps(waypoints_json(w)))
            elif w.active_index != active:
                active = w.active_index
                if active < w.count:
                    wp = w.waypoints[active]
                    print(f"waypoint {active}/{w.count}: corrected "
                          f"({wp.corrected_x:.3f}, {wp.corrected_y:.3f})")
                else:
                    print(f"course finished ({w.count} waypoints)")
        for p in poses.drain():
            seen += 1
            if args.json:
                print(json.dumps(pose_json(p)))
            else:
                print(f"pose {p.header.seq}: x={p.pose.x:.3f} y={p.pose.y:.3f} "
                      f"yaw={p.pose.yaw:.3f} ess={p.effective_sample_size:.0f}")
        sys.stdout.flush()
        if args.count and seen >= args.count:
            break


if __name__ == "__main__":
    main()
