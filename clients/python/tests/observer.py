"""Test helper: prints the receipt time (CLOCK_MONOTONIC) of every scan and pose."""

import json
import sys
import time

from mfnav_client import LaserScan, PoseEstimate, Subscriber, WaitLoop, open_node

ns = sys.argv[1]
node = open_node("py-observer")
scans = Subscriber(node, ns, LaserScan)
poses = Subscriber(node, ns, PoseEstimate)
loop = WaitLoop()
loop.input(scans)
loop.input(poses)
print("ready", flush=True)
while loop.wait() is not None:
    now = time.monotonic()
    for s in scans.drain():
        print(json.dumps({"t": now, "topic": "scan", "seq": s.header.seq}))
    for p in poses.drain():
        print(json.dumps({"t": now, "topic": "pose", "seq": p.header.seq, "scan_seq": p.scan_seq}))
    sys.stdout.flush()
