#!/usr/bin/env python3
"""A third-party LIDAR driver in Python: publishes the stack's scans.

The stack runs with ``mfnav-sim-driver --no-scan`` (the sim publishes
odometry and ground truth only) and this process publishes ``<ns>/scan``.
Its "sensor" is a scan log: the exact scans of an earlier run, recorded by this
same script. That is what a replayed or hardware-in-the-loop LIDAR looks like
to the stack, and it makes the result checkable: with the same seed the
estimator sees bit-identical scans, so it must produce bit-identical poses.

    # 1. record the scans of a normal run
    python examples/scan_publisher.py record --namespace NS --output scans.bin
    # 2. drive a --no-scan run with them
    python examples/scan_publisher.py publish --namespace NS --scans scans.bin

Publishing follows the lockstep contract: exactly one scan per ground-truth
tick, after the tick's odometry (the driver sends odometry, then ground
truth), numbered with the tick's sequence number (scan k answers tick k;
the sim driver matches commands to ticks by it). In realtime mode the same
holds: the scan follows each tick. The scan's stamp must equal the tick's.

File format: one text line ``mfnav-scans <type name> <size>\\n`` followed by
the raw ``LaserScan`` structs back to back.
"""

import argparse
import ctypes
import sys

from mfnav_client import (
    DEFAULT_NAMESPACE, GroundTruth, LaserScan, Publisher, Subscriber, WaitLoop, open_node,
)

MAGIC = "mfnav-scans"


def header_line() -> bytes:
    return f"{MAGIC} {LaserScan.type_name()} {ctypes.sizeof(LaserScan)}\n".encode()


def read_scans(path):
    with open(path, "rb") as f:
        head = f.readline()
        if head != header_line():
            sys.exit(f"{path}: not a {LaserScan.type_name()} scan log (header {head!r})")
        size = ctypes.sizeof(LaserScan)
        while True:
            raw = f.read(size)
            if not raw:
                return
            if len(raw) != size:
                sys.exit(f"{path}: truncated scan record")
            yield LaserScan.from_bytes(raw)


def record(args):
    node = open_node("py-scan-recorder")
    scans = Subscriber(node, args.namespace, LaserScan)
    loop = WaitLoop()
    loop.input(scans)
    n = 0
    with open(args.out, "wb") as f:
        f.write(header_line())
        print("ready", flush=True)
        while loop.wait() is not None:
            for s in scans.drain():
                f.write(s.to_bytes())
                n += 1
            f.flush()
    print(f"recorded {n} scans", flush=True)


def publish(args):
    log = {s.header.seq: s for s in read_scans(args.scans)}
    node = open_node("py-lidar")
    truth = Subscriber(node, args.namespace, GroundTruth)
    scan_pub = Publisher(node, args.namespace, LaserScan)
    loop = WaitLoop()
    loop.input(truth)
    print("ready", flush=True)
    sent = 0
    while True:
        events = loop.wait()
        if events is None:
            break
        for tick in truth.drain():
            k = tick.header.seq
            scan = log.get(k)
            if scan is None:
                print(f"no scan for tick {k}: end of the scan log", file=sys.stderr, flush=True)
                continue
            if scan.header.stamp_ns != tick.header.stamp_ns:
                print(f"tick {k}: scan stamp {scan.header.stamp_ns} != tick stamp "
                      f"{tick.header.stamp_ns}", file=sys.stderr, flush=True)
            scan.header.seq = k
            scan_pub.publish(scan)
            sent += 1
            if args.verbose:
                print(f"scan {k} stamp_ns={scan.header.stamp_ns}", flush=True)
    print(f"published {sent} scans", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record", help="record the scans of a running stack")
    r.add_argument("--namespace", default=DEFAULT_NAMESPACE)
    r.add_argument("--output", "--out", dest="out", required=True)
    p = sub.add_parser("publish", help="publish one logged scan per ground-truth tick")
    p.add_argument("--namespace", default=DEFAULT_NAMESPACE)
    p.add_argument("--scans", required=True)
    p.add_argument("--verbose", action="store_true")
    args = ap.parse_args()
    (record if args.cmd == "record" else publish)(args)


if __name__ == "__main__":
    main()
