"""planner_benchmark: what sim_mav's planner pays for a plan on the built-in floor, and for one
that fails because the MAV is shut in a room.

The floor (40 x 20 x 3 m) fully known at --resolution (each cell free, or occupied when its
centre lies in a box), planned over cells of --plan-resolution-m with sim_mav's default
clearance (radius_m + clearance_margin_m, 0.3 m) and views (0.8-2 m, the camera's vertical
field less 20 %, goal tolerance 1 m). "open": --plans plans from random free cells to views
of random free cells. "shut in": the door of the south-west room closed, --plans plans from
inside it to views of random cells outside. Printed per case: median and 10th-90th percentile
of the time per plan (ms), how many found a path, and the ratio of the medians.
"""
import argparse
import math
import time

import numpy as np

from fbet.core import frontier
from fbet.sim import planner, world as world_mod

RADIUS_M = 0.3
VIEW_MIN_M, VIEW_MAX_M, HALF_VFOV_RAD, TOLERANCE_M = 0.8, 2.0, math.radians(45.0) / 2.0 * 0.8, 1.0
ROOM = (np.array([0.3, 0.3, 0.4]), np.array([4.7, 8.1, 2.6]))  # inside the south-west room
DOOR = (np.array([1.9, 8.4, 0.0]), np.array([3.1, 8.5, 2.1]))


def known_floor(resolution):
    w = world_mod.load_world("floor")
    m = planner.LocalMap(w.bounds, resolution)
    m.states[:] = frontier.OCCUPIED
    idx, inside = m.index(w.free_cell_centers(resolution))
    idx = idx[inside]
    m.states[idx[:, 0], idx[:, 1], idx[:, 2]] = frontier.FREE
    return m


def in_box(points, box):
    return np.all((points >= box[0]) & (points <= box[1]), axis=1)


def timed(p, pairs):
    times, found = [], 0
    for start, goal in pairs:
        t = time.perf_counter()
        found += p.plan(start, goal, VIEW_MIN_M, VIEW_MAX_M, HALF_VFOV_RAD, TOLERANCE_M) is not None
        times.append(1e3 * (time.perf_counter() - t))
    return np.array(times), found


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--resolution", type=float, default=0.1)
    parser.add_argument("--plan-resolution-m", type=float, default=0.2)
    parser.add_argument("--plans", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.plans < 1 or args.resolution <= 0 or args.plan_resolution_m < args.resolution:
        parser.error("--plans must be >= 1, --resolution > 0 and --plan-resolution-m >= --resolution")
    rng = np.random.default_rng(args.seed)
    m = known_floor(args.resolution)
    stride = max(1, int(round(args.plan_resolution_m / args.resolution)))
    p = planner.Planner(m, RADIUS_M, stride)
    free = m.center(np.argwhere(m.states == frontier.FREE))
    # Starts the MAV can be at: its clearance from every occupied cell.
    clear = p.map_clearance_at(free) >= RADIUS_M
    starts, goals = (
        free[clear & (free[:, 2] > 0.5) & (free[:, 2] < 2.5)],
        free[(free[:, 2] > 0.3) & (free[:, 2] < 2.7)],
    )

    def pick(points, n):
        return points[rng.integers(len(points), size=n)]

    results = {"open": timed(p, zip(pick(starts, args.plans), pick(goals, args.plans)))}
    (a, b), _ = m.index(np.array(DOOR))
    m.states[a[0] : b[0] + 1, a[1] : b[1] + 1, a[2] : b[2] + 1] = frontier.OCCUPIED
    inside = starts[in_box(starts, ROOM)]
    outside = goals[~in_box(goals, (ROOM[0] - 0.5, ROOM[1] + 0.5))]
    results["shut in"] = timed(p, zip(pick(inside, args.plans), pick(outside, args.plans)))
    print(
        "planner on the floor, %g m map, %g m planning cells, %d plans per case (seed %d)"
        % (args.resolution, stride * args.resolution, args.plans, args.seed)
    )
    for name, (times, found) in results.items():
        print(
            "  %-8s median %7.1f ms (10-90 %%: %.1f-%.1f ms), %d of %d found a path"
            % (name, np.median(times), *np.percentile(times, [10, 90]), found, len(times))
        )
    print(
        "  shut in / open (median): %.2f" % (np.median(results["shut in"][0]) / np.median(results["open"][0]))
    )


if __name__ == "__main__":
    main()
