"""rebuild_benchmark: what a restarted fbet_frontier pays to rejoin a large map, and what an
update costs on it.

Each world's exact map (every cell of its bounds free, or occupied when its centre is in a box) is
written as a .bt file by fbet_boxes_to_bt and loaded by fbet_server. Then, --runs times, a fresh
process does what a restarted fbet_frontier without bounds does: one full get_changes (leaves,
with their sizes) and FrontierTracker.rebuild; then --batches incremental updates of 2,000 changed
cells each (cells beside frontier cells turned free: cells_to_check, get_neighbors, apply). Printed
per run: the leaves, the call's and the rebuild's time, the update's median, and the peak resident
memory of the client and of fbet_server.

Worlds: office (7 x 6 x 3 m, the reference), floor (40 x 20 x 3 m), building (100 x 100 x 10.5 m,
3 storeys, generated) and yard (300 x 300 x 30 m, generated: containers, sheds, trees).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from fbet.bench import common
from fbet.core import frontier
from fbet.sim import large_worlds, world as world_mod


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


WORLDS = ("office", "floor", "building", "yard")
BATCH_CELLS = 2000


def load(name):
    """A world by name: a built-in one, or a large generated one (seed 1)."""
    rng = np.random.default_rng(1)
    if name == "building":
        return _world(large_worlds.building(rng, 100.0, 100.0, 3))
    if name == "yard":
        return _world(large_worlds.yard(rng, 300.0, 300.0, 30.0))
    return world_mod.load_world(name)


def _world(d):
    return world_mod.World(d["bounds"], d["start"], d["boxes"], d["starts"])


def write_boxes(world, resolution, path):
    """The world's exact map as a .bt file (fbet_boxes_to_bt); its leaf count."""
    text = path + ".txt"
    with open(text, "w") as f:
        f.write("resolution %r\nbounds %s\n" % (resolution, " ".join(repr(float(v)) for v in world.bounds)))
        for box in world.boxes:
            f.write("box %s\n" % " ".join(repr(float(v)) for v in box))
    out = subprocess.run(
        ["rosrun", "fbet", "fbet_boxes_to_bt", text, path], check=True, capture_output=True, text=True
    ).stdout
    os.remove(text)
    return int(out.split()[0])


def peak_mib(pid="self"):
    with open("/proc/%s/status" % pid) as f:
        return next(int(line.split()[1]) / 1024.0 for line in f if line.startswith("VmHWM:"))


def child(batches):
    """One restarted client: fetch the whole map, rebuild, then incremental updates; prints its
    figures as JSON."""
    import rospy
    from fbet.srv import GetChanges

    from fbet.core import grid
    from fbet.nodes.map_client import MapClient, Persistent

    rospy.init_node("rebuild_client", anonymous=True, disable_signals=True)
    call = Persistent("/fbet_server/get_changes", GetChanges)
    rospy.wait_for_service("/fbet_server/get_changes", 60.0)
    start = time.perf_counter()
    answer = call(all_known=True)
    fetched = time.perf_counter()
    keys, sizes = grid.leaves_of(answer.points, answer.sizes, answer.resolution)
    tracker = frontier.FrontierTracker(answer.resolution)
    tracker.rebuild(grid.codes_of(keys), np.frombuffer(answer.states, np.uint8), sizes)
    done = time.perf_counter()
    rebuild_peak = peak_mib()
    server, update_ms = MapClient("fbet_server"), []
    rng = np.random.default_rng(0)
    for _ in range(batches):
        front = tracker.codes()
        # Cells beside frontier cells turn free, as when a scan sees past the frontier.
        around = np.unique(frontier.neighbor_codes(rng.choice(front, min(len(front), BATCH_CELLS // 4))))
        codes = rng.choice(around, min(len(around), BATCH_CELLS), replace=False)
        states = np.full(len(codes), frontier.FREE, dtype=np.uint8)
        t0 = time.perf_counter()
        check = tracker.cells_to_check(codes, states)
        neighbors = server.neighbor_states(
            grid.centers_of(frontier.keys_from_codes(check), tracker.resolution)
        )
        tracker.apply(codes, states, check, neighbors)
        update_ms.append(1e3 * (time.perf_counter() - t0))
    print(
        json.dumps(
            {
                "leaves": len(sizes),
                "cells": int(np.sum(sizes.astype(np.float64) ** 3)),
                "fetch_s": fetched - start,
                "rebuild_s": done - fetched,
                "frontiers": len(tracker.frontiers),
                "peak_mib": rebuild_peak,
                "update_ms": float(np.median(update_ms)),
            }
        )
    )


def run_world(name, resolution, runs, batches):
    world = load(name)
    folder = tempfile.mkdtemp(prefix="fbet_rebuild_")
    path = os.path.join(folder, name + ".bt")
    t0 = time.perf_counter()
    leaves = write_boxes(world, resolution, path)
    b = world.bounds
    print(
        "%s (%.0f x %.0f x %.0f m) at %.2f m: %d leaves, %.1f MB (written in %.1f s)"
        % (
            name,
            b[3] - b[0],
            b[4] - b[1],
            b[5] - b[2],
            resolution,
            leaves,
            os.path.getsize(path) / 1e6,
            time.perf_counter() - t0,
        ),
        flush=True,
    )
    server = subprocess.Popen(
        ["rosrun", "fbet", "fbet_server", "_resolution:=%s" % resolution, "_map_file:=" + path],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    rows = []
    try:
        for k in range(runs):
            out = subprocess.run(
                [sys.executable, "-m", "fbet.bench.rebuild_benchmark", "--child", str(batches)],
                check=True,
                capture_output=True,
                text=True,
            ).stdout
            row = json.loads(out.strip().splitlines()[-1])
            row["server_peak_mib"] = _server_peak()
            rows.append(row)
            print(
                "  run %d: %d leaves (%.3g cells), get_changes %.2f s, rebuild %.2f s, total %.2f s; "
                "%d frontier cells; update of %d cells %.1f ms (median); peak memory %.0f MiB, "
                "fbet_server %.0f MiB"
                % (
                    k + 1,
                    row["leaves"],
                    row["cells"],
                    row["fetch_s"],
                    row["rebuild_s"],
                    row["fetch_s"] + row["rebuild_s"],
                    row["frontiers"],
                    BATCH_CELLS,
                    row["update_ms"],
                    row["peak_mib"],
                    row["server_peak_mib"],
                ),
                flush=True,
            )
    finally:
        server.terminate()
        server.wait()
        os.remove(path)
    return rows


def _server_peak():
    pid = subprocess.run(["pgrep", "-n", "-f", "lib/fbet/fbet_server"], capture_output=True, text=True).stdout
    return peak_mib(pid.split()[0]) if pid.split() else float("nan")


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--worlds", nargs="+", choices=WORLDS, default=list(WORLDS))
    parser.add_argument("--resolution", type=float, nargs="+", default=[0.1, 0.05])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--batches", type=int, default=20, help="incremental updates per run")
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:
        return child(args.child)
    table = []
    with common.master("rebuild_benchmark"):
        for name in args.worlds:
            for resolution in args.resolution:
                rows = run_world(name, resolution, args.runs, args.batches)
                table.append((name, resolution, rows))
    print(
        "\nrebuild_benchmark (%s, %d cores): medians of %d runs (min-max)"
        % (os.uname().machine, os.cpu_count(), args.runs)
    )
    print(
        "| world | res (m) | leaves | full answer + rebuild (s) | peak memory (MiB) | fbet_server (MiB) "
        "| update of %d cells (ms) |" % BATCH_CELLS
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, resolution, rows in table:
        total = [r["fetch_s"] + r["rebuild_s"] for r in rows]
        peak = [r["peak_mib"] for r in rows]
        update = [r["update_ms"] for r in rows]
        print(
            "| %s | %.2f | %d | %.2f (%.2f-%.2f) | %.0f (%.0f-%.0f) | %.0f | %.1f (%.1f-%.1f) |"
            % (
                name,
                resolution,
                rows[0]["leaves"],
                np.median(total),
                min(total),
                max(total),
                np.median(peak),
                min(peak),
                max(peak),
                max(r["server_peak_mib"] for r in rows),
                np.median(update),
                min(update),
                max(update),
            )
        )


if __name__ == "__main__":
    main()
