"""map_benchmark: prints fbet_server's figures on this machine (median and spread).

1. insertion of 640 x 480 office frames at 0.1 m and 0.05 m, fbet's batch insertion beside
   octomap_server's per-point ray casting (ratio);
2. sphere statistics at radius 4 m on the office mapped at 0.05 m, per centre;
3. the TUM RGB-D fr3/cabinet sequence per frame (when its folder is given);
4. peak memory;
5. through a live ROS graph: a change set plus a neighbour query for 10,000 cells.
"""
import argparse
import json
import os
import struct
import subprocess
import tempfile
import threading
import time

import numpy as np

from fbet.bench.common import fmt, stats
from fbet.sim import camera, trajectory, world as world_mod
from fbet.sim.tum import TumSequence


def office_frames(count, width=640, height=480):
    """(origin, camera-frame points, yaw, map-frame points) along the scripted office flight."""
    world = world_mod.load_world("office")
    cam = camera.DepthCamera(width=width, height=height)
    poses = trajectory.sample_path(
        trajectory.load_waypoints(world_mod.world_path("office_path")), 0.5, 0.75, 1 / 30.0
    )
    frames = []
    for pose in poses[np.linspace(0, len(poses) - 1, count).astype(int)]:
        local = cam.render(world, pose[:3], pose[3])
        r = camera.yaw_matrix(pose[3]) @ camera.R_BODY_OPTICAL
        frames.append((pose[:3], local, pose[3], local @ r.T + pose[:3]))
    return frames


def tum_frames(directory):
    seq = TumSequence(directory)
    frames = []
    for i in range(len(seq)):
        _, t, q = seq.pose(i)
        r = camera.quaternion_matrix(q)
        points, _ = seq.points(i)
        frames.append((t, points @ r.T + t))
    return frames


def write_frames(path, frames):
    with open(path, "wb") as f:
        f.write(struct.pack("<I", len(frames)))
        for origin, points in frames:
            pts = np.ascontiguousarray(points, dtype="<f4")
            f.write(np.asarray(origin, dtype="<f4").tobytes())
            f.write(struct.pack("<I", len(pts)))
            f.write(pts.tobytes())


def run_cpp(frames_file, resolution, method, sphere=None):
    cmd = ["rosrun", "fbet", "fbet_map_benchmark", frames_file, str(resolution), method]
    if sphere:
        cmd += [str(sphere[0]), str(sphere[1])]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.split("\n")
    frame_ms = [float(line.split()[1]) for line in out if line.startswith("frame ")]
    sphere_ms = [float(line.split()[1]) for line in out if line.startswith("sphere ")]
    mem = next(line.split() for line in out if line.startswith("memory "))
    memory = {"tree_mib": int(mem[2]) / 2**20, "leaves": int(mem[4]), "map_rss_mib": int(mem[6]) / 1024.0}
    return frame_ms, sphere_ms, memory


def round_trips(frames, resolution, cells=10000):
    """Starts fbet_server, feeds it the frames over ROS, and times get_changes plus get_neighbors
    for `cells` cells after each frame."""
    import rospy
    import tf2_ros
    from fbet.msg import MapUpdate
    from fbet.srv import GetChanges, GetNeighbors
    from std_msgs.msg import Header

    from fbet.nodes import conversions
    from fbet.nodes.map_client import Persistent

    server = subprocess.Popen(
        ["roslaunch", "fbet", "fbet_server.launch", "resolution:=%s" % resolution, "cloud_in:=/bench/points"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        rospy.init_node("map_benchmark", disable_signals=True)
        rospy.wait_for_service("/fbet_server/get_changes", 60.0)
        get_changes = Persistent("/fbet_server/get_changes", GetChanges)
        get_neighbors = rospy.ServiceProxy(
            "/fbet_server/get_neighbors", conversions.numpy_service(GetNeighbors), persistent=True
        )
        pub = rospy.Publisher("/bench/points", conversions.PointCloud2, queue_size=1)
        tf_pub = tf2_ros.TransformBroadcaster()
        updated = threading.Event()
        rospy.Subscriber("/fbet_server/map_updates", MapUpdate, lambda m: updated.set())
        while pub.get_num_connections() == 0:
            time.sleep(0.05)
        get_changes(all_known=True)
        known = np.zeros((0, 3), np.float32)
        changes_ms, neighbors_ms, changed = [], [], []
        for origin, local, yaw, _ in frames:
            stamp = rospy.Time.now()
            tf_pub.sendTransform(
                conversions.transform(
                    "map",
                    "bench_optical",
                    stamp,
                    origin,
                    _quaternion(camera.yaw_matrix(yaw) @ camera.R_BODY_OPTICAL),
                )
            )
            time.sleep(0.02)
            updated.clear()
            pub.publish(
                conversions.xyz_to_cloud(local, Header(stamp=stamp, frame_id="bench_optical"), 640, 480)
            )
            if not updated.wait(10.0):
                raise RuntimeError("fbet_server did not insert a frame")
            t0 = time.perf_counter()
            answer = get_changes(all_known=False)
            points = answer.points.reshape(-1, 3)
            t1 = time.perf_counter()
            known = np.concatenate([points, known])[:cells]
            query = np.resize(known, (cells, 3)) if len(known) else known
            reply = get_neighbors(points=query.astype(np.float32).ravel())
            t2 = time.perf_counter()
            assert reply.success and len(reply.states) == 26 * len(query)
            changes_ms.append(1e3 * (t1 - t0))
            neighbors_ms.append(1e3 * (t2 - t1))
            changed.append(len(points))
        return changes_ms, neighbors_ms, changed, _peak_rss_mib("__name:=fbet_server")
    finally:
        server.terminate()
        server.wait()


def _peak_rss_mib(cmdline_part):
    """VmHWM (peak resident memory) of the process whose command line contains cmdline_part."""
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open("/proc/%s/cmdline" % pid, "rb") as f:
                if cmdline_part.encode() not in f.read():
                    continue
            with open("/proc/%s/status" % pid) as f:
                return next(int(line.split()[1]) / 1024.0 for line in f if line.startswith("VmHWM:"))
        except (OSError, StopIteration):
            continue
    return float("nan")


def _quaternion(m):
    w = np.sqrt(max(0.0, 1 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
    x = np.copysign(np.sqrt(max(0.0, 1 + m[0, 0] - m[1, 1] - m[2, 2])) / 2, m[2, 1] - m[1, 2])
    y = np.copysign(np.sqrt(max(0.0, 1 - m[0, 0] + m[1, 1] - m[2, 2])) / 2, m[0, 2] - m[2, 0])
    z = np.copysign(np.sqrt(max(0.0, 1 - m[0, 0] - m[1, 1] + m[2, 2])) / 2, m[1, 0] - m[0, 1])
    return x, y, z, w


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--frames", type=int, default=30, help="office frames along the flight")
    parser.add_argument("--tum", default=os.environ.get("FBET_TUM_DIR", ""), help="TUM RGB-D sequence folder")
    parser.add_argument("--sphere-centres", type=int, default=200)
    parser.add_argument("--no-ros", action="store_true", help="skip the round trips through a live ROS graph")
    parser.add_argument("--json", help="also write the figures to this file")
    args = parser.parse_args()

    results = {}
    print("Rendering %d office frames of 640 x 480 ..." % args.frames, flush=True)
    frames = office_frames(args.frames)
    with tempfile.TemporaryDirectory() as tmp:
        office_file = os.path.join(tmp, "office.bin")
        write_frames(office_file, [(f[0], f[3]) for f in frames])
        for res in (0.1, 0.05):
            ours, sphere, mem = run_cpp(
                office_file, res, "fbet", (4.0, args.sphere_centres) if res == 0.05 else None
            )
            theirs, _, mem_theirs = run_cpp(office_file, res, "octomap")
            ratio = np.asarray(theirs) / np.asarray(ours)
            results["insert_%g" % res] = {
                "fbet": stats(ours),
                "octomap_server": stats(theirs),
                "ratio": stats(ratio),
                "memory": mem,
                "memory_octomap_server": mem_theirs,
            }
            if sphere:
                results["sphere_r4_0.05"] = stats(sphere)
        if args.tum:
            tum_file = os.path.join(tmp, "tum.bin")
            write_frames(tum_file, tum_frames(args.tum))
            ours, _, mem = run_cpp(tum_file, 0.05, "fbet")
            theirs, _, _ = run_cpp(tum_file, 0.05, "octomap")
            results["tum_0.05"] = {
                "fbet": stats(ours),
                "octomap_server": stats(theirs),
                "ratio": stats(np.asarray(theirs) / np.asarray(ours)),
                "memory": mem,
            }
    if not args.no_ros:
        changes_ms, neighbors_ms, changed, peak = round_trips(frames, 0.1)
        total = np.asarray(changes_ms) + np.asarray(neighbors_ms)
        results["round_trip_0.1"] = {
            "get_changes": stats(changes_ms),
            "get_neighbors_10000": stats(neighbors_ms),
            "both": stats(total),
            "changed_cells": stats(changed),
            "server_peak_rss_mib": peak,
        }

    print("\nfbet_server benchmark (%s, %d cores)" % (os.uname().machine, os.cpu_count()))
    for res in (0.1, 0.05):
        r = results["insert_%g" % res]
        print("\nInsertion of a 640 x 480 office frame at %g m" % res)
        print("  fbet (batch, per end cell)   " + fmt(r["fbet"]))
        print("  octomap_server (per point)   " + fmt(r["octomap_server"]))
        print("  speed-up, per frame          " + fmt(r["ratio"], "x "))
        print(
            "  map memory after %d frames: octree %.1f MiB (%d leaves), resident %.1f MiB;"
            " octomap_server's octree %.1f MiB"
            % (
                r["fbet"]["n"],
                r["memory"]["tree_mib"],
                r["memory"]["leaves"],
                r["memory"]["map_rss_mib"],
                r["memory_octomap_server"]["tree_mib"],
            )
        )
    print("\nSphere statistics, radius 4 m, office mapped at 0.05 m, per centre")
    print("  " + fmt(results["sphere_r4_0.05"]))
    if "tum_0.05" in results:
        r = results["tum_0.05"]
        print("\nTUM RGB-D fr3/cabinet at 0.05 m (640 x 480 real Kinect frames), per frame")
        print("  fbet (batch, per end cell)   " + fmt(r["fbet"]))
        print("  octomap_server (per point)   " + fmt(r["octomap_server"]))
        print("  speed-up, per frame          " + fmt(r["ratio"], "x "))
    if "round_trip_0.1" in results:
        r = results["round_trip_0.1"]
        print(
            "\nThrough ROS at 0.1 m, after each office frame (changed cells: %s)"
            % fmt(r["changed_cells"], "  ")
        )
        print("  get_changes                  " + fmt(r["get_changes"]))
        print("  get_neighbors, 10,000 cells  " + fmt(r["get_neighbors_10000"]))
        print("  both round trips             " + fmt(r["both"]))
        print("  fbet_server peak resident memory (VmHWM): %.1f MiB" % r["server_peak_rss_mib"])
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)
