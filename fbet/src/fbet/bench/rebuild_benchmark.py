"""rebuild_benchmark: what a restarted fbet_frontier pays to rebuild its frontiers from a large map.

The built-in floor (40 x 20 x 3 m) fully known at 0.05 m (19.2 million cells: each free, or
occupied inside a box) is written as a .bt file and loaded by fbet_server. Then, --runs times, a
fresh process does what a restarted fbet_frontier does: one full get_changes (leaves, with their
sizes) and FrontierTracker.rebuild over the floor's bounds. Printed per run: the leaves and bytes
of the answer, the time of the call and of the rebuild, and the process's peak resident memory.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from fbet.core import frontier
from fbet.sim import world as world_mod


def write_map(world, resolution, path):
    """The world's exact map: every cell of the bounds free, or occupied when its centre is in a box."""
    lo, hi = frontier.box_keys(world.bounds, resolution)
    shape = hi - lo + 1
    states = np.full(tuple(shape), frontier.FREE, dtype=np.uint8)
    for box in world.boxes:
        a, b = frontier.box_keys(box, resolution)
        a, b = np.maximum(a, lo) - lo, np.minimum(b, hi) - lo + 1
        if np.all(b > a):
            states[a[0] : b[0], a[1] : b[1], a[2] : b[2]] = frontier.OCCUPIED
    return int(np.prod(shape)), write_grids([(lo, states)], resolution, path)


def write_grids(grids, resolution, path):
    """Dense grids ((lowest key, uint8 states) each) as one pruned .bt file; its leaf count."""
    grid_file = path + ".grid"
    with open(grid_file, "wb") as f:
        for lo, states in grids:
            f.write(
                np.asarray(lo, dtype=np.int32).tobytes() + np.asarray(states.shape, dtype=np.int32).tobytes()
            )
            f.write(np.ascontiguousarray(states, dtype=np.uint8).tobytes())
    out = subprocess.run(
        ["rosrun", "fbet", "fbet_grid_to_bt", grid_file, str(resolution), path],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    os.remove(grid_file)
    return out.split()[0]


def child(bounds):
    """One restarted client: fetch the whole map and rebuild; prints its figures as JSON."""
    import rospy
    from fbet.srv import GetChanges

    from fbet.core import grid
    from fbet.nodes.map_client import Persistent

    rospy.init_node("rebuild_client", anonymous=True, disable_signals=True)
    call = Persistent("/fbet_server/get_changes", GetChanges)
    rospy.wait_for_service("/fbet_server/get_changes", 60.0)
    start = time.perf_counter()
    answer = call(all_known=True)
    fetched = time.perf_counter()
    keys, sizes = grid.leaves_of(answer.points, answer.sizes, answer.resolution)
    tracker = frontier.FrontierTracker(answer.resolution, bounds)
    tracker.rebuild(grid.codes_of(keys), np.frombuffer(answer.states, np.uint8), sizes)
    done = time.perf_counter()
    with open("/proc/self/status") as f:
        peak = next(int(line.split()[1]) / 1024.0 for line in f if line.startswith("VmHWM:"))
    print(
        json.dumps(
            {
                "leaves": len(sizes),
                "bytes": len(answer.points) * 4 + len(answer.sizes) * 4 + len(sizes),
                "cells": int(np.sum(sizes.astype(np.float64) ** 3)),
                "fetch_s": fetched - start,
                "rebuild_s": done - fetched,
                "frontiers": len(tracker.frontiers),
                "peak_mib": peak,
            }
        )
    )


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--resolution", type=float, default=0.05)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        return child(json.loads(args.child))
    world = world_mod.load_world("floor")
    folder = tempfile.mkdtemp(prefix="fbet_rebuild_")
    path = os.path.join(folder, "floor.bt")
    cells, leaves = write_map(world, args.resolution, path)
    print(
        "floor at %.2f m: %d cells in the bounds, %s leaves in %s (%.1f MB)"
        % (args.resolution, cells, leaves, path, os.path.getsize(path) / 1e6),
        flush=True,
    )
    master = subprocess.Popen(["roscore"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    server = None
    rows = []
    try:
        time.sleep(2.0)
        server = subprocess.Popen(
            ["rosrun", "fbet", "fbet_server", "_resolution:=%s" % args.resolution, "_map_file:=" + path],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        for k in range(args.runs):
            out = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "fbet.rebuild_benchmark",
                    "--child",
                    json.dumps([float(v) for v in world.bounds]),
                ],
                check=True,
                capture_output=True,
                text=True,
            ).stdout
            row = json.loads(out.strip().splitlines()[-1])
            rows.append(row)
            print(
                "  run %d: %d leaves (%d cells), %.1f MB answer; get_changes %.2f s, rebuild %.2f s, "
                "total %.2f s; %d frontier cells; peak resident memory %.0f MiB"
                % (
                    k + 1,
                    row["leaves"],
                    row["cells"],
                    row["bytes"] / 1e6,
                    row["fetch_s"],
                    row["rebuild_s"],
                    row["fetch_s"] + row["rebuild_s"],
                    row["frontiers"],
                    row["peak_mib"],
                ),
                flush=True,
            )
    finally:
        if server is not None:
            server.terminate()
            server.wait()
        master.terminate()
        master.wait()
    total = [r["fetch_s"] + r["rebuild_s"] for r in rows]
    peak = [r["peak_mib"] for r in rows]
    print(
        "\nrebuild from the whole floor at %.2f m (%s, %d cores): total median %.2f s (min %.2f, max %.2f); "
        "peak memory median %.0f MiB (max %.0f)"
        % (
            args.resolution,
            os.uname().machine,
            os.cpu_count(),
            np.median(total),
            min(total),
            max(total),
            np.median(peak),
            max(peak),
        )
    )


if __name__ == "__main__":
    main()
