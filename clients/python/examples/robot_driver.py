#!/usr/bin/env python3
"""A robot's drivers in Python: odometry and LIDAR scans from outside the stack.

``deploy/external-driver.toml`` runs only the estimator and the navigator
and expects ``<ns>/odom`` and ``<ns>/scan`` from a process of someone
else's. This is such a process, standing in for a real robot: a unicycle
base that follows ``<ns>/cmd_vel`` and a 270-degree LIDAR ray-cast in a
map_server map, both in plain Python (no package besides mfnav-client).

    mfnav up deploy/external-driver.toml --namespace NS &
    python examples/robot_driver.py --namespace NS \\
        --map deploy/worlds/fmt-course/map.yaml --start 0,0,1.5707963267948966

It publishes, on its own clock (nanoseconds since it started, which thereby
becomes the stack's clock):

- ``odom`` at 50 Hz: the base's dead reckoning, the true motion with
  wheel noise (each step's distance and turn scaled by a factor of
  standard deviation 1 %; a robot's odometry is never exact);
- ``scan`` at 40 Hz: 271 beams over 270 degrees from a sensor 0.45 m ahead
  of the base, 2 cm range noise, 30 m range;
- ``ground_truth`` at 50 Hz: the true pose, which only a simulated robot
  knows (``mfnav up`` reports the localisation error from it).

``--scan-only`` is the other half of the same idea, for
``deploy/external-lidar.toml``: the stack's simulator drives the base and
publishes odometry and ground truth, and this process is only the LIDAR,
ray-casting each scan from the simulator's true pose.

The ray cast steps along each beam by the distance to the nearest wall
(a chessboard distance transform of the map, computed once at start), so
a scan costs a few thousand steps however long the corridors are. Ctrl-C
or SIGTERM end it.
"""

import argparse
import math
import random
import sys
import time
from pathlib import Path

from mfnav_client import (
    DEFAULT_NAMESPACE, GroundTruth, LaserScan, Odometry, Publisher, Subscriber,
    VelocityCommand, WaitLoop, open_node,
)
from mfnav_client.messages import MAX_BEAMS

BEAMS = 271
FOV = math.radians(270.0)
RANGE_MAX = 30.0
RANGE_SIGMA = 0.02
MOUNT_X = 0.45
ODOM_STEP_NOISE = 0.01
ODOM_PERIOD = 0.02
SCAN_PERIOD = 0.025


class Map:
    """A map_server map (YAML + PGM, trinary), with the chessboard distance
    (in cells) from every cell to the nearest occupied one."""

    def __init__(self, yaml_path: Path):
        keys = {}
        for line in yaml_path.read_text().splitlines():
            if ":" in line and not line.lstrip().startswith("#"):
                k, v = line.split(":", 1)
                keys[k.strip()] = v.strip()
        try:
            image = yaml_path.parent / keys["image"]
            self.resolution = float(keys["resolution"])
            origin = [float(v) for v in keys["origin"].strip("[]").split(",")]
            negate = keys.get("negate", "0") in ("1", "true")
            occupied = float(keys["occupied_thresh"])
        except (KeyError, ValueError) as e:
            sys.exit(f"{yaml_path}: not a map_server map this example reads ({e})")
        self.x0, self.y0 = origin[0], origin[1]
        self.width, self.height, pixels = read_pgm(image)
        # Row 0 at the bottom of the map, as the grid convention has it.
        occ = bytearray(self.width * self.height)
        for r in range(self.height):
            top = (self.height - 1 - r) * self.width
            for c in range(self.width):
                v = pixels[top + c]
                p = v / 255.0 if negate else (255 - v) / 255.0
                occ[r * self.width + c] = 1 if p > occupied else 0
        self.dist = chessboard_distance(occ, self.width, self.height)

    def cast(self, x: float, y: float, angle: float) -> float:
        """The range to the first occupied cell from (x, y) along ``angle``;
        ``RANGE_MAX + 1`` (no return) when there is none in range."""
        c, s = math.cos(angle), math.sin(angle)
        res, w, h, dist = self.resolution, self.width, self.height, self.dist
        t = 0.0
        while t < RANGE_MAX:
            col = int((x + t * c - self.x0) / res)
            row = int((y + t * s - self.y0) / res)
            if not (0 <= col < w and 0 <= row < h):
                break
            d = dist[row * w + col]
            if d == 0:
                return t
            # Cells closer than d are all free: step over them.
            t += max(d - 1, 0.5) * res
        return RANGE_MAX + 1.0


def read_pgm(path: Path):
    data = path.read_bytes()
    tokens, pos = [], 0
    while len(tokens) < 4:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos)
            continue
        start = pos
        while not data[pos:pos + 1].isspace():
            pos += 1
        tokens.append(data[start:pos])
    if tokens[0] != b"P5" or int(tokens[3]) != 255:
        sys.exit(f"{path}: this example reads 8-bit binary PGM (P5) maps only")
    w, h = int(tokens[1]), int(tokens[2])
    return w, h, data[pos + 1:pos + 1 + w * h]


def chessboard_distance(occ: bytearray, w: int, h: int) -> list:
    """Two-pass distance transform, 8-neighbourhood, unit steps (a lower
    bound of the Euclidean distance in cells, so stepping by it never
    crosses a wall)."""
    big = w + h
    d = [0 if o else big for o in occ]
    for r in range(h):
        base = r * w
        for c in range(w):
            i = base + c
            v = d[i]
            if v == 0:
                continue
            if c > 0:
                v = min(v, d[i - 1] + 1)
            if r > 0:
                j = i - w
                v = min(v, d[j] + 1)
                if c > 0:
                    v = min(v, d[j - 1] + 1)
                if c + 1 < w:
                    v = min(v, d[j + 1] + 1)
            d[i] = v
    for r in range(h - 1, -1, -1):
        base = r * w
        for c in range(w - 1, -1, -1):
            i = base + c
            v = d[i]
            if v == 0:
                continue
            if c + 1 < w:
                v = min(v, d[i + 1] + 1)
            if r + 1 < h:
                j = i + w
                v = min(v, d[j] + 1)
                if c > 0:
                    v = min(v, d[j - 1] + 1)
                if c + 1 < w:
                    v = min(v, d[j + 1] + 1)
            d[i] = v
    return d


def fill_scan(scan, world: Map, pose, seq: int, stamp_ns: int, rng: random.Random):
    x, y, yaw = pose
    sx, sy = x + MOUNT_X * math.cos(yaw), y + MOUNT_X * math.sin(yaw)
    scan.header.seq, scan.header.stamp_ns = seq, stamp_ns
    scan.mount.x, scan.mount.y, scan.mount.yaw = MOUNT_X, 0.0, 0.0
    step = FOV / (BEAMS - 1)
    scan.angle_min, scan.angle_max, scan.angle_increment = -FOV / 2, FOV / 2, step
    scan.time_increment, scan.scan_time = SCAN_PERIOD / BEAMS, SCAN_PERIOD
    scan.range_min, scan.range_max = 0.05, RANGE_MAX
    scan.beam_count, scan.has_intensities = BEAMS, 0
    for k in range(BEAMS):
        r = world.cast(sx, sy, yaw - FOV / 2 + k * step)
        if r <= RANGE_MAX:
            r = min(max(r + rng.gauss(0.0, RANGE_SIGMA), 0.05), RANGE_MAX)
        scan.ranges[k] = r


def parse_pose(text: str):
    try:
        x, y, yaw = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected x,y,yaw")
    return x, y, yaw


def drive(args, world: Map):
    """The whole robot: base, odometry, LIDAR, ground truth."""
    node = open_node("py-robot-driver")
    odom_pub = Publisher(node, args.namespace, Odometry)
    scan_pub = Publisher(node, args.namespace, LaserScan)
    truth_pub = Publisher(node, args.namespace, GroundTruth)
    cmds = Subscriber(node, args.namespace, VelocityCommand)
    loop = WaitLoop()
    loop.input(cmds)
    odom_timer = loop.timer(ODOM_PERIOD)
    scan_timer = loop.timer(SCAN_PERIOD)
    rng = random.Random(args.seed)
    truth = list(args.start)
    odom = list(args.start)
    v = w = 0.0
    t0 = time.monotonic()
    last = 0.0
    odom_seq = scan_seq = 0
    print("ready", flush=True)
    while (events := loop.wait()) is not None:
        for c in cmds.drain():
            v, w = c.linear, c.angular
        now = time.monotonic() - t0
        dt, last = now - last, now
        # The base moves as commanded; its odometry sees the motion scaled
        # by this step's wheel noise.
        scale = 1.0 + rng.gauss(0.0, ODOM_STEP_NOISE)
        for p, k in ((truth, 1.0), (odom, scale)):
            p[0] += k * v * dt * math.cos(p[2] + 0.5 * k * w * dt)
            p[1] += k * v * dt * math.sin(p[2] + 0.5 * k * w * dt)
            p[2] = math.remainder(p[2] + k * w * dt, math.tau)
        stamp = int(now * 1e9)
        kinds = {e[1] for e in events if e[0] == "timer"}
        if odom_timer in kinds:
            odom_seq += 1

            def fill_odom(m, seq=odom_seq):
                m.header.seq, m.header.stamp_ns = seq, stamp
                m.pose.x, m.pose.y, m.pose.yaw = odom
                m.linear, m.angular = v, w

            odom_pub.publish_with(fill_odom)

            def fill_truth(m, seq=odom_seq):
                m.header.seq, m.header.stamp_ns = seq, stamp
                m.pose.x, m.pose.y, m.pose.yaw = truth

            truth_pub.publish_with(fill_truth)
        if scan_timer in kinds:
            scan_seq += 1
            pose = tuple(truth)
            scan_pub.publish_with(
                lambda m, seq=scan_seq: fill_scan(m, world, pose, seq, stamp, rng)
            )


def lidar_only(args, world: Map):
    """Only the LIDAR: scans ray-cast from the simulator's ground truth,
    stamped with its time, one per scan period."""
    node = open_node("py-lidar-driver")
    scan_pub = Publisher(node, args.namespace, LaserScan)
    truths = Subscriber(node, args.namespace, GroundTruth)
    loop = WaitLoop()
    loop.input(truths)
    rng = random.Random(args.seed)
    next_scan_ns = None
    seq = 0
    print("ready", flush=True)
    while loop.wait() is not None:
        for t in truths.drain():
            stamp = t.header.stamp_ns
            if next_scan_ns is None:
                next_scan_ns = stamp
            if stamp < next_scan_ns:
                continue
            next_scan_ns += int(SCAN_PERIOD * 1e9)
            if next_scan_ns <= stamp:
                # After a gap in the ground truth: on from now, no burst.
                next_scan_ns = stamp + int(SCAN_PERIOD * 1e9)
            seq += 1
            pose = (t.pose.x, t.pose.y, t.pose.yaw)
            scan_pub.publish_with(
                lambda m, seq=seq: fill_scan(m, world, pose, seq, stamp, rng)
            )


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--namespace", default=DEFAULT_NAMESPACE)
    ap.add_argument("--map", type=Path, required=True, help="map_server YAML (P5 PGM image)")
    ap.add_argument("--start", type=parse_pose, default=(0.0, 0.0, 0.0),
                    help="x,y,yaw of the robot at start (the descriptor's [world] start)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--scan-only", action="store_true",
                    help="only the LIDAR, following the simulator's ground truth")
    args = ap.parse_args()
    assert BEAMS <= MAX_BEAMS
    world = Map(args.map)
    if args.scan_only:
        lidar_only(args, world)
    else:
        drive(args, world)


if __name__ == "__main__":
    main()
