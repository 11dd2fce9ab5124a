"""realtime_benchmark: fbet under a camera that does not wait, on this machine.

640 x 480 clouds of the simulated camera flying a world's path (--world, --path: the office by
default) are published at 30 Hz on the wall clock (from this process, on the same machine as the
nodes) into fbet_server, with fbet_frontier running (or not: --server-only), for --seconds. The
frames are rendered before the run (--frames of them, kept as float16 depth), so that rendering
costs the run nothing; fewer frames than the run needs are replayed forwards and backwards, which
re-sees known space. --new-space renders one frame for every cloud of the run, along the path
from its start, with the camera's range at 60 m: in a closed world every pixel returns a depth,
rays longer than fbet_server's max_range included, and the map keeps growing to the end.
With --vehicles N, N vehicles (frames mavk/base and mavk/optical, each at a different point of
the path) publish at --rate each, taking turns, into one fbet_server, each with its own
fbet_frontier (namespace mavk, sharing goals on /team_goals).

Printed per run: clouds sent, received by fbet_server, inserted and skipped by reason (its own
counters in ~map_updates), the latency from a cloud's stamp to its map update and to the
fbet_frontier decision that includes it (median, 95th percentile, worst), and the decision rate.
Several runs (--runs) give the spread.
"""
import argparse
import os
import subprocess
import time

import numpy as np
import rospy
import tf2_ros
from fbet.msg import FrontierStats, MapUpdate
from std_msgs.msg import Header

from fbet.nodes import conversions
from fbet.sim import camera, trajectory, world as world_mod
from fbet.bench import common
from fbet.bench.common import fmt, stats


def render_frames(world, path, count, width, height, camera_max_range_m):
    """(poses, depths): count frames along the path at 0.5 m/s (and 0.75 rad/s), each frame's
    depth along the rays as float16 (NaN: no return)."""
    cam = camera.DepthCamera(width=width, height=height, max_range=camera_max_range_m)
    poses = trajectory.sample_path(trajectory.load_waypoints(world_mod.world_path(path)), 0.5, 0.75, 1 / 30.0)
    if len(poses) < count:
        raise ValueError("the path %s gives %d frames at 30 Hz, fewer than %d" % (path, len(poses), count))
    poses = poses[:count]
    depths = [cam.render(world, p[:3], p[3])[:, 2].astype(np.float16) for p in poses]
    return poses, (cam.rays.astype(np.float32), depths)


def run(world, poses, frames_, resolution, seconds, rate_hz, frontier, vehicles=1):
    rays, depths = frames_
    bounds = "[%s]" % ", ".join("%g" % v for v in world.bounds)
    frames = (
        [("bench_base", "bench_optical")]
        if vehicles == 1
        else [("mav%d/base" % k, "mav%d/optical" % k) for k in range(vehicles)]
    )
    nodes = ["/fbet_frontier"] if vehicles == 1 else ["/mav%d/fbet_frontier" % k for k in range(vehicles)]
    launch = [
        common.fbet_launch(resolution, world.bounds, "frontier:=%s" % str(frontier and vehicles == 1).lower())
    ]
    if frontier and vehicles > 1:
        launch += [
            subprocess.Popen(
                [
                    "rosrun",
                    "fbet",
                    "fbet_frontier",
                    "__ns:=" + node.rsplit("/", 1)[0],
                    "_server:=/fbet_server",
                    "_robot_frame:=" + base,
                    "_team_goals_topic:=/team_goals",
                    "_bounds:=" + bounds,
                ],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            for node, (base, _) in zip(nodes, frames)
        ]
    pub = rospy.Publisher(common.CLOUD_TOPIC, conversions.PointCloud2, queue_size=10)
    tf = tf2_ros.TransformBroadcaster()
    map_lat, decision_lat, insert_ms, last = [], [], [], {}

    def on_update(msg):
        map_lat.append((rospy.Time.now() - msg.header.stamp).to_sec())
        insert_ms.append(msg.insert_ms)
        last["update"] = msg

    def on_stats(msg, node):
        if msg.header.stamp.to_sec() > last.get(node, 0.0):  # idle updates repeat a stamp
            last[node] = msg.header.stamp.to_sec()
            decision_lat.append((rospy.Time.now() - msg.header.stamp).to_sec())

    subs = [rospy.Subscriber("/fbet_server/map_updates", MapUpdate, on_update, queue_size=100)] + [
        rospy.Subscriber(node + "/stats", FrontierStats, on_stats, node, queue_size=100) for node in nodes
    ]
    # Forwards and backwards along the rendered frames; vehicle k starts k / vehicles of the way along.
    order = np.concatenate([np.arange(len(depths)), np.arange(len(depths) - 2, 0, -1)])
    offsets = [k * len(order) // vehicles for k in range(vehicles)]
    try:
        while pub.get_num_connections() == 0 or (
            frontier and not all(common.subscribed("/fbet_server/map_updates", node) for node in nodes)
        ):
            tf.sendTransform(
                [
                    conversions.transform(
                        "map",
                        base,
                        rospy.Time.now(),
                        poses[order[o]][:3],
                        conversions.yaw_quaternion(poses[order[o]][3]),
                    )
                    for (base, _), o in zip(frames, offsets)
                ]
            )
            time.sleep(0.1)
        time.sleep(1.0)
        # The vehicles take turns, one cloud every 1 / (vehicles * rate_hz) s of wall time.
        start, sent = time.perf_counter(), 0
        while time.perf_counter() - start < seconds:
            k = sent % vehicles
            i = order[(sent // vehicles + offsets[k]) % len(order)]
            (base, optical), stamp = frames[k], rospy.Time.now()
            tf.sendTransform(
                [
                    conversions.transform(
                        "map", base, stamp, poses[i][:3], conversions.yaw_quaternion(poses[i][3])
                    ),
                    conversions.transform(base, optical, stamp, (0, 0, 0), camera.Q_BODY_OPTICAL),
                ]
            )
            points = rays * depths[i].astype(np.float32)[:, None]
            pub.publish(conversions.xyz_to_cloud(points, Header(stamp=stamp, frame_id=optical), 640, 480))
            sent += 1
            time.sleep(max(0.0, start + sent / (vehicles * rate_hz) - time.perf_counter()))
        time.sleep(2.0)  # the last clouds' updates
        u = last.get("update")
    finally:
        for s in subs:
            s.unregister()
        for p in launch:
            p.terminate()
        for p in launch:
            p.wait()
    return {
        "sent": sent,
        "received": u.clouds_received,
        "inserted": u.clouds_inserted,
        "bad_layout": u.clouds_bad_layout,
        "no_transform": u.clouds_no_transform,
        "overtaken": u.clouds_overtaken,
        "failed": u.clouds_failed,
        "map_ms": stats(1e3 * np.array(map_lat)),
        "insert_ms": stats(insert_ms),
        "decision_ms": stats(1e3 * np.array(decision_lat)) if decision_lat else None,
        "decisions_hz": len(decision_lat) / seconds,
    }


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--resolution", type=float, nargs="+", default=[0.05, 0.1])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--rate", type=float, default=30.0, help="clouds per second (per vehicle)")
    parser.add_argument("--vehicles", type=int, default=1, help="vehicles publishing, taking turns")
    parser.add_argument("--frames", type=int, default=300, help="distinct frames rendered (10 s at 30 Hz)")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--server-only", action="store_true", help="without fbet_frontier")
    parser.add_argument("--world", default="office", help="a built-in world or a world file")
    parser.add_argument("--path", default="office_path", help="its waypoints file (built-in name or path)")
    parser.add_argument(
        "--new-space", action="store_true", help="a new frame for every cloud, every pixel valid"
    )
    args = parser.parse_args(rospy.myargv()[1:])
    if args.vehicles < 1:
        parser.error("--vehicles must be >= 1")
    world = world_mod.load_world(args.world)
    frames = int(np.ceil(args.seconds * args.rate * args.vehicles)) + 90 if args.new_space else args.frames
    print("Rendering %d frames of 640 x 480 along %s..." % (frames, args.path), flush=True)
    poses, rendered = render_frames(world, args.path, frames, 640, 480, 60.0 if args.new_space else 4.0)
    results = []
    with common.master("realtime_benchmark"):
        for resolution in args.resolution:
            for k in range(args.runs):
                r = run(
                    world,
                    poses,
                    rendered,
                    resolution,
                    args.seconds,
                    args.rate,
                    not args.server_only,
                    args.vehicles,
                )
                r["resolution"] = resolution
                results.append(r)
                print(
                    "  %.2f m run %d: %d sent, %d received, %d inserted (%.1f %%), overtaken %d, "
                    "no transform %d, bad %d, failed %d; insertion %s; cloud to map %s; cloud to decision %s"
                    % (
                        resolution,
                        k + 1,
                        r["sent"],
                        r["received"],
                        r["inserted"],
                        100.0 * r["inserted"] / r["sent"],
                        r["overtaken"],
                        r["no_transform"],
                        r["bad_layout"],
                        r["failed"],
                        fmt(r["insert_ms"]),
                        fmt(r["map_ms"]),
                        fmt(r["decision_ms"]) if r["decision_ms"] else "-",
                    ),
                    flush=True,
                )
    print(
        "\nfbet real-time benchmark (%s, %d cores): 640 x 480 at %.0f Hz%s for %.0f s, %s"
        % (
            os.uname().machine,
            os.cpu_count(),
            args.rate,
            "" if args.vehicles == 1 else " from each of %d vehicles" % args.vehicles,
            args.seconds,
            "fbet_server only"
            if args.server_only
            else "fbet_server and fbet_frontier" + ("" if args.vehicles == 1 else " per vehicle"),
        )
    )
    print(
        "   res     inserted (median, worst run)   cloud to map p50 / p95 (median of runs)   "
        "cloud to decision p50 / p95"
    )
    for resolution in args.resolution:
        rs = [r for r in results if r["resolution"] == resolution]
        share = [100.0 * r["inserted"] / r["sent"] for r in rs]
        line = "   %.2f m  %5.1f %%, %5.1f %%   uncounted %d" % (
            resolution,
            np.median(share),
            np.min(share),
            sum(r["sent"] - r["received"] for r in rs),
        )
        line += "   %6.1f / %6.1f ms" % (
            np.median([r["map_ms"]["median"] for r in rs]),
            np.median([r["map_ms"]["p95"] for r in rs]),
        )
        if all(r["decision_ms"] for r in rs):
            line += "   %6.1f / %6.1f ms" % (
                np.median([r["decision_ms"]["median"] for r in rs]),
                np.median([r["decision_ms"]["p95"] for r in rs]),
            )
        print(line)
    print(
        "   'uncounted': clouds sent that fbet_server never saw (dropped in transport, before its counters)"
    )
