"""oracle: how long a MAV that knew the world in advance would take to see 95 % of it, a reference
for the exploration times (benchmarks only; no ROS).

The same camera model as the simulation (at a coarser image: 40 x 30 rays over the same field of
view) looks from candidate views on a grid over the world's free space (--spacing-m apart, at
heights every 1.2 m from 1.2 m, 8 yaws, each at least 0.5 m from every box); a view sees the free
cells along each ray up to its first hit or fbet_server's max_range (what the map would mark).
Views are chosen greedily (lazy greedy set cover), each the one that sees most cells not seen yet,
until 95 % of the free cells that any view sees are seen; then the open tour from the start
through them that takes least time (strategies.open_tour, the tour strategy's solver: exact on
most small instances, within 5 % on 90 % of them, 30 % at worst, pytest), with path lengths through
the world's true free space at max_speed_mps and turns at yaw_rate_radps. Its time is a reference,
not a bound: a planner that knew the map would choose its views better than greedily, and the
simulated MAV accelerates, plans on a grid and dwells at goals, which this does not count.
"""
import argparse
import heapq

import numpy as np

from fbet.core import frontier, grid, paths, strategies
from fbet.sim import camera, world as world_mod

YAWS = 8
HEIGHT_STEP_M = 1.2
CLEARANCE_M = 0.5


def candidate_views(world, spacing_m):
    """(positions k x 3, yaws k) on a grid over the free space."""
    b = world.bounds
    xs = np.arange(b[0] + spacing_m / 2, b[3], spacing_m)
    ys = np.arange(b[1] + spacing_m / 2, b[4], spacing_m)
    zs = np.arange(b[2] + HEIGHT_STEP_M, b[5] - 0.3, HEIGHT_STEP_M)
    points = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
    points = points[[world.distance(p) >= CLEARANCE_M for p in points]]
    yaws = np.arange(YAWS) * 2 * np.pi / YAWS
    return np.repeat(points, YAWS, axis=0), np.tile(yaws, len(points))


def seen_cells(world, cam, position, yaw, max_range_m, resolution, free_codes):
    """Indices into free_codes (sorted) of the free cells seen from the pose."""
    directions = cam.rays @ (camera.yaw_matrix(yaw) @ camera.R_BODY_OPTICAL).T
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    hit = world.raycast(np.asarray(position, dtype=np.float32), directions.astype(np.float32), max_range_m)
    length = np.minimum(hit, max_range_m)
    t = np.arange(0.0, max_range_m, resolution / 2)
    along = t[None, :] < length[:, None]
    points = position + directions[:, None, :] * t[None, :, None]
    codes = np.unique(grid.codes_of(grid.keys_of(points[along], resolution)))
    i = np.minimum(np.searchsorted(free_codes, codes), len(free_codes) - 1)
    return i[free_codes[i] == codes]


def choose_views(seen, share):
    """Lazy greedy set cover: views (indices) until `share` of the cells any view sees are seen."""
    cells = np.unique(np.concatenate(seen)) if seen else np.zeros(0, np.int64)
    covered = np.zeros(int(cells.max()) + 1 if len(cells) else 0, dtype=bool)
    goal, count, chosen = share * len(cells), 0, []
    heap = [(-len(s), k) for k, s in enumerate(seen)]
    heapq.heapify(heap)
    while count < goal and heap:
        _, k = heapq.heappop(heap)
        gain = int(np.count_nonzero(~covered[seen[k]]))
        if heap and gain < -heap[0][0]:  # no longer the best: back with its true gain
            heapq.heappush(heap, (-gain, k))
            continue
        covered[seen[k]] = True
        count += gain
        chosen.append(k)
    return chosen, count / max(len(cells), 1)


def true_free_space(world, resolution, step_m=0.4):
    """paths.FreeSpace painted with the world's true cells (free, or occupied in a box)."""
    lo, hi = frontier.box_keys(world.bounds, resolution)
    keys = np.argwhere(np.ones(tuple(hi - lo + 1), dtype=bool)) + lo
    centres = grid.centers_of(keys, resolution)
    states = np.full(len(keys), frontier.FREE, dtype=np.uint8)
    for box in world.boxes:
        states[np.all((centres >= box[:3]) & (centres <= box[3:]), axis=1)] = frontier.OCCUPIED
    space = paths.FreeSpace(resolution, world.bounds, step_m)
    space.paint(keys, np.ones(len(keys), dtype=np.int64), states, full=True)
    return space


def oracle(
    world, resolution=0.1, max_range_m=4.0, spacing_m=1.0, share=0.95, speed_mps=0.5, yaw_rate_radps=0.75
):
    """A dict: the time (s) of the tour through the chosen views, their number, the share of the
    visible free cells they see, and the candidates looked at."""
    cam = camera.DepthCamera(width=40, height=30, max_range=max_range_m)
    free_codes = np.sort(grid.codes_of(grid.keys_of(world.free_cell_centers(resolution), resolution)))
    positions, yaws = candidate_views(world, spacing_m)
    seen = [
        seen_cells(world, cam, p, y, max_range_m, resolution, free_codes) for p, y in zip(positions, yaws)
    ]
    chosen, covered = choose_views(seen, share)
    views, view_yaws = positions[chosen], yaws[chosen]
    space = true_free_space(world, resolution)
    start = np.asarray(world.start[:3], dtype=float)
    lengths = np.array([space.distances(v, views) for v in views])
    lengths = (lengths + lengths.T) / 2  # path lengths either way, on the coarse grid
    between = strategies.travel_times(views, view_yaws, speed_mps, yaw_rate_radps)
    between = np.maximum(between, lengths / speed_mps)
    turn = np.abs(np.angle(np.exp(1j * (view_yaws - world.start[3])))) / yaw_rate_radps
    first = np.maximum(space.distances(start, views) / speed_mps, turn)
    tour = strategies.open_tour(first, between)
    time_s = first[tour[0]] + float(sum(between[a, b] for a, b in zip(tour[:-1], tour[1:])))
    return {"time_s": time_s, "views": len(chosen), "covered": covered, "candidates": len(positions)}


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("worlds", nargs="+", help="built-in world names or world files")
    parser.add_argument("--resolution", type=float, default=0.1)
    parser.add_argument("--max-range-m", type=float, default=4.0, help="fbet_server's sensor_model/max_range")
    parser.add_argument("--spacing-m", type=float, default=1.0)
    args = parser.parse_args()
    print("| world | oracle time to 95 % (s) | views | candidates |")
    print("| --- | --- | --- | --- |")
    for name in args.worlds:
        r = oracle(world_mod.load_world(name), args.resolution, args.max_range_m, args.spacing_m)
        print("| %s | %.0f | %d | %d |" % (name, r["time_s"], r["views"], r["candidates"]), flush=True)


if __name__ == "__main__":
    main()
