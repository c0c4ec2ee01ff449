#!/usr/bin/env python3
"""Prints a robot's poses on another computer, through the mfnav bridge and Zenoh.

    # on the robot:   mfnav bridge --out pose --listen tcp/0.0.0.0:7447
    python examples/zenoh_poses.py --connect tcp/<robot>:7447 [--namespace mfnav] [--json]

Needs ``pip install eclipse-zenoh`` (the version of the Rust crate, 1.10) and
the ``mfnav_client`` package for the message mirrors; no iceoryx2 and no
shared memory on this side. Every sample's type tag is checked against the
mirror (``mfnav_client.wire``): a robot built against another layout is
refused with both tags named. Prints ``ready`` once subscribed.
"""

import argparse
import json
import sys

import zenoh

from mfnav_client import DEFAULT_NAMESPACE, PoseEstimate
from mfnav_client.wire import TagMismatch, decode, key_expr


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--namespace", default=DEFAULT_NAMESPACE)
    ap.add_argument("--connect", action="append", default=[],
                    help="Zenoh endpoint of a bridge or router (repeatable)")
    ap.add_argument("--mode", choices=["peer", "client"], default="peer")
    ap.add_argument("--no-multicast", action="store_true", help="no multicast scouting")
    ap.add_argument("--json", action="store_true", help="one JSON object per pose")
    ap.add_argument("--count", type=int, default=0, help="stop after N poses (0: never)")
    args = ap.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(args.mode))
    if args.connect:
        conf.insert_json5("connect/endpoints", json.dumps(args.connect))
    if args.no_multicast:
        conf.insert_json5("scouting/multicast/enabled", "false")
    refused = 0
    with zenoh.open(conf) as session:
        sub = session.declare_subscriber(key_expr(args.namespace, "pose"))
        print("ready", flush=True)
        n = 0
        try:
            for sample in sub:
                try:
                    m = decode(PoseEstimate, sample.payload.to_bytes(),
                               sample.attachment.to_bytes() if sample.attachment else None)
                except TagMismatch as e:
                    refused += 1
                    print(f"refused: {e}", file=sys.stderr, flush=True)
                    continue
                if args.json:
                    print(json.dumps({
                        "seq": m.header.seq, "stamp_ns": m.header.stamp_ns,
                        "pose": {"x": m.pose.x, "y": m.pose.y, "yaw": m.pose.yaw},
                        "covariance": list(m.covariance), "scan_seq": m.scan_seq,
                    }), flush=True)
                else:
                    print(f"{m.header.seq}: x {m.pose.x:.3f} y {m.pose.y:.3f} "
                          f"yaw {m.pose.yaw:.3f}", flush=True)
                n += 1
                if args.count and n >= args.count:
                    break
        except KeyboardInterrupt:
            pass
    if refused:
        print(f"{refused} samples refused", file=sys.stderr)


if __name__ == "__main__":
    main()
