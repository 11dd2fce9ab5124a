"""frontier_benchmark: prints fbet_frontier's figures on this machine, through the real nodes.

Frames of the simulated 640 x 480 camera along a scripted flight go to fbet_server and
fbet_frontier one at a time (each frame's decision arrives before the next frame is sent). Per frame:
the node's own stage times (its ~stats topic), the end-to-end time from publishing the cloud to
receiving its decision (the ~stats of the update that chose the goal), and, for comparison, a full
recomputation of the frontiers over the whole map (every known cell fetched, every free cell
checked), as a tool without change detection must do.

1. the paper's Table I: frontier cells extracted versus extraction time, beside the paper's;
2. incremental versus full recomputation, first and last part of the flight (office at 0.1 m,
   the large floor at 0.05 m), with the map's growth;
3. end to end, cloud to decision, at 0.1 m: median and 95th percentile.
"""
import argparse
import json
import os
import threading
import time

import numpy as np
import rospy
import tf2_ros
from fbet.msg import FrontierStats
from fbet.srv import GetChanges
from std_msgs.msg import Header

from fbet.core import frontier, grid
from fbet.nodes import conversions
from fbet.nodes.map_client import Persistent
from fbet.sim import camera, trajectory, world as world_mod
from fbet.bench import common
from fbet.bench.common import fmt, stats

# Table I of the paper: (frontier cells, extraction time in s) on the authors' EPIA-P910.
PAPER_TABLE_I = [
    (6, 0.000198522),
    (11, 0.000479162),
    (22, 0.000711354),
    (35, 0.00101569),
    (45, 0.00207981),
    (57, 0.00671504),
    (68, 0.00245926),
    (78, 0.00624603),
    (86, 0.0107626),
    (96, 0.0106371),
    (117, 0.0146942),
    (133, 0.016315),
    (169, 0.0194044),
    (215, 0.0155885),
]


class Run:
    """fbet_server and fbet_frontier started with roslaunch, fed one frame at a time."""

    def __init__(self, world, resolution):
        b = world.bounds
        self.launch = common.fbet_launch(resolution, b)
        self.bounds = b
        rospy.wait_for_service("/fbet_frontier/blacklist", 120.0)
        self.get_changes = Persistent("/fbet_server/get_changes", GetChanges)
        self.pub = rospy.Publisher(common.CLOUD_TOPIC, conversions.PointCloud2, queue_size=1)
        self.tf = tf2_ros.TransformBroadcaster()
        self.cond = threading.Condition()
        self.stats = {}  # stamp -> (FrontierStats, arrival time)
        self.subs = [rospy.Subscriber("/fbet_frontier/stats", FrontierStats, self._on_stats, queue_size=50)]
        while self.pub.get_num_connections() == 0 or not common.subscribed(
            "/fbet_server/map_updates", "/fbet_frontier"
        ):
            # fbet_frontier starts once it knows where the robot is.
            self.tf.sendTransform(
                conversions.transform(
                    "map",
                    "bench_base",
                    rospy.Time.now(),
                    world.start[:3],
                    conversions.yaw_quaternion(world.start[3]),
                )
            )
            time.sleep(0.1)

    def _on_stats(self, msg):
        with self.cond:
            self.stats.setdefault(msg.header.stamp, (msg, time.perf_counter()))  # not a later idle update
            self.cond.notify_all()

    def frame(self, pose, points, width, height):
        """Publishes one frame; returns (its FrontierStats, cloud-to-decision seconds)."""
        stamp = rospy.Time.now()
        self.tf.sendTransform(
            [
                conversions.transform(
                    "map", "bench_base", stamp, pose[:3], conversions.yaw_quaternion(pose[3])
                ),
                conversions.transform("bench_base", "bench_optical", stamp, (0, 0, 0), camera.Q_BODY_OPTICAL),
            ]
        )
        time.sleep(0.01)  # let tf arrive first, as a camera driver's would
        cloud = conversions.xyz_to_cloud(points, Header(stamp=stamp, frame_id="bench_optical"), width, height)
        sent = time.perf_counter()
        self.pub.publish(cloud)
        with self.cond:
            self.cond.wait_for(lambda: stamp in self.stats, timeout=30.0)
            msg, arrived = self.stats.pop(stamp, (None, None))
        if msg is None:
            raise RuntimeError("fbet_frontier did not report the frame at %.3f" % stamp.to_sec())
        return msg, arrived - sent

    def full_recomputation(self):
        """Seconds to fetch the whole map and recompute its frontiers; and the known cells."""
        start = time.perf_counter()
        answer = self.get_changes(all_known=True)
        keys, sizes = grid.leaves_of(answer.points, answer.sizes, answer.resolution)
        frontier.full_frontiers(
            grid.codes_of(keys),
            np.frombuffer(answer.states, np.uint8),
            answer.resolution,
            self.bounds,
            sizes=sizes,
        )
        return time.perf_counter() - start, int(np.sum(sizes**3))

    def close(self):
        for s in self.subs:
            s.unregister()
        self.launch.terminate()
        self.launch.wait()


def flight(world_name, resolution, frames, full_every, width=640, height=480):
    world = world_mod.load_world(world_name)
    cam = camera.DepthCamera(width=width, height=height)
    poses = trajectory.sample_path(
        trajectory.load_waypoints(world_mod.world_path(world_name + "_path")), 0.5, 0.75, 1 / 30.0
    )
    poses = poses[np.linspace(0, len(poses) - 1, frames).astype(int)]
    run = Run(world, resolution)
    rows = []
    try:
        for i, pose in enumerate(poses):
            msg, latency = run.frame(pose, cam.render(world, pose[:3], pose[3]), width, height)
            row = {
                "new": msg.new_frontier_cells,
                "frontier_cells": msg.frontier_cells,
                "changed": msg.changed_cells,
                "fetch_ms": msg.fetch_ms,
                "frontier_ms": msg.frontier_ms,
                "clustering_ms": msg.clustering_ms,
                "evaluation_ms": msg.evaluation_ms,
                "publish_ms": msg.publish_ms,
                "incremental_ms": msg.fetch_ms + msg.frontier_ms,
                "latency_ms": 1e3 * latency,
            }
            if i % full_every == 0 or i == len(poses) - 1:
                full_s, known = run.full_recomputation()
                row.update(full_ms=1e3 * full_s, known=known)
            rows.append(row)
            print(
                "  %s %3d/%d  changed %6d  frontier %6d  incremental %7.2f ms%s"
                % (
                    world_name,
                    i + 1,
                    len(poses),
                    row["changed"],
                    row["frontier_cells"],
                    row["incremental_ms"],
                    "  full %8.1f ms (%d known)" % (row["full_ms"], row["known"]) if "full_ms" in row else "",
                ),
                flush=True,
            )
    finally:
        run.close()
    return rows


def compare(rows, part=0.2):
    """Incremental and full times over the first and last `part` of the flight."""
    measured = [r for r in rows if "full_ms" in r]
    k = max(1, int(round(len(measured) * part)))
    out = {}
    for name, sel in (("first", measured[:k]), ("last", measured[-k:])):
        inc = [r["incremental_ms"] for r in sel]
        full = [r["full_ms"] for r in sel]
        out[name] = {
            "incremental": stats(inc),
            "full": stats(full),
            "ratio": stats(np.array(full) / np.array(inc)),
            "known": stats([r["known"] for r in sel]),
        }
    return out


def table_i(rows):
    """Per Table I row: our frontier-extraction times of updates that extracted about as many
    frontier cells (within 25 %)."""
    new = np.array([r["new"] for r in rows])
    ms = np.array([r["frontier_ms"] for r in rows])
    out = []
    for n, paper_s in PAPER_TABLE_I:
        sel = (new >= n / 1.25) & (new <= n * 1.25)
        out.append((n, 1e3 * paper_s, int(sel.sum()), float(np.median(ms[sel])) if sel.any() else None))
    return out


def main():
    rospy_args = rospy.myargv()
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--office-frames", type=int, default=120)
    parser.add_argument("--floor-frames", type=int, default=150)
    parser.add_argument("--full-every", type=int, default=5, help="full recomputation every N frames")
    parser.add_argument("--json", help="also write the figures to this file")
    args = parser.parse_args(rospy_args[1:])
    with common.master("frontier_benchmark"):
        print("Office at 0.1 m, %d frames:" % args.office_frames, flush=True)
        office = flight("office", 0.1, args.office_frames, args.full_every)
        print("Office at 0.05 m, %d frames:" % args.office_frames, flush=True)
        office_fine = flight("office", 0.05, args.office_frames, args.full_every)
        print("Floor (40 x 20 m) at 0.05 m, %d frames:" % args.floor_frames, flush=True)
        floor = flight("floor", 0.05, args.floor_frames, args.full_every)

    results = {
        "table_i": table_i(office + office_fine + floor),
        "office_0.1": compare(office),
        "office_0.05": compare(office_fine),
        "floor_0.05": compare(floor),
        "latency_0.1": stats([r["latency_ms"] for r in office]),
        "stages_0.1": {
            k: stats([r[k] for r in office])
            for k in ("fetch_ms", "frontier_ms", "clustering_ms", "evaluation_ms", "publish_ms")
        },
    }
    print("\nfbet_frontier benchmark (%s, %d cores)" % (os.uname().machine, os.cpu_count()))
    print("\n1. Table I: frontier cells extracted in an update versus extraction time")
    print("   n_fron   paper (EPIA-P910)   fbet here (updates, median)")
    for n, paper_ms, count, ours in results["table_i"]:
        print(
            "   %5d   %10.3f ms       %s"
            % (n, paper_ms, "%8.3f ms  (%d)" % (ours, count) if ours is not None else "      -     (0)")
        )
    for name in ("office_0.1", "office_0.05", "floor_0.05"):
        r = results[name]
        print("\n2. Incremental versus full recomputation per update, %s" % name.replace("_", " at ") + " m")
        for part in ("first", "last"):
            p = r[part]
            print(
                "   %-5s fifth: known cells %9.0f  incremental %s"
                % (part, p["known"]["median"], fmt(p["incremental"]))
            )
            print("                                    full        %s" % fmt(p["full"]))
            print("                                    ratio       %s" % fmt(p["ratio"], "x "))
        growth = r["last"]["known"]["median"] / max(r["first"]["known"]["median"], 1.0)
        cost = r["last"]["incremental"]["median"] / max(r["first"]["incremental"]["median"], 1e-9)
        print("   map growth %.1fx, incremental cost last/first %.2fx" % (growth, cost))
    print("\n3. End to end at 0.1 m, from publishing a 640 x 480 cloud to receiving its decision")
    print("   " + fmt(results["latency_0.1"]) + "   p95 is the 95th percentile")
    print(
        "   stages of fbet_frontier: "
        + ", ".join("%s %.2f" % (k[:-3], v["median"]) for k, v in results["stages_0.1"].items())
        + " (ms, medians)"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)
