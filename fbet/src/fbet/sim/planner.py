"""Path planning for the simulated MAV through the space the map knows to be free, inflated by
the MAV's radius. numpy in, numpy out.
"""
import numpy as np
from scipy import ndimage
from scipy.sparse.csgraph import dijkstra

from fbet.core import frontier, grid
from fbet.core.neighbor_graph import neighbor_graph


class LocalMap:
    """A dense copy of the map's cell states over a box, kept from fbet_server's change sets, plus
    the space the MAV's body has swept (free by construction, though no camera saw it: the
    camera sees nothing closer than its minimum range), and how often each cell became occupied:
    one that did `obstacle_sightings` times stays an obstacle once the map clears it (rays that
    graze a thin desk top clear the cell it lies in, seen from elsewhere), one that did fewer
    times is passable again (with depth noise, a speck in free space becomes occupied once and
    the next rays through it clear it). With forget_detached, a remembered obstacle is passable
    again once none of its 26 neighbours is a cell the map shows occupied: the specks that depth
    noise scatters in front of a wall seen from afar, chained to it but a cell or more off it, are
    forgotten, while the cleared rim of a desk top or of a wall stays."""

    def __init__(self, bounds, resolution, obstacle_sightings=1, forget_detached=False):
        self.resolution = resolution
        self.obstacle_sightings = obstacle_sightings
        self.forget_detached = forget_detached
        self.bounds = np.asarray(bounds, dtype=float)
        lo = grid.keys_of(np.asarray(bounds[:3], dtype=float), resolution)[0] - 1
        hi = grid.keys_of(np.asarray(bounds[3:], dtype=float), resolution)[0] + 1
        self.lo = lo
        self.shape = tuple(int(v) for v in hi - lo + 1)
        self.states = np.zeros(self.shape, dtype=np.uint8)
        self.swept = np.zeros(self.shape, dtype=bool)
        self.occupied_sightings = np.zeros(self.shape, dtype=np.uint8)
        self.tracked, self.tracked_total, self.tracked_known = np.zeros(self.shape, dtype=bool), 0, 0

    def track(self, idx):
        """Counts from now on how many of these cells (grid indices, N x 3) are known: recounting
        a large world at every frame would cost more than the frame."""
        self.tracked[idx[:, 0], idx[:, 1], idx[:, 2]] = True
        self.tracked_total = int(np.count_nonzero(self.tracked))
        self.tracked_known = int(np.count_nonzero(self.tracked & (self.states != frontier.UNKNOWN)))

    def coverage(self):
        """The fraction of the tracked cells that are known."""
        return self.tracked_known / self.tracked_total if self.tracked_total else 1.0

    def index(self, points):
        """Grid indices (N x 3) of points, and which lie inside the grid."""
        idx = grid.keys_of(points, self.resolution) - self.lo
        inside = np.all((idx >= 0) & (idx < np.array(self.shape)), axis=1)
        return idx, inside

    def apply(self, points, states, full, sizes=()):
        """Applies a get_changes answer: cell centres and states, and in a full answer the edge in
        cells of each leaf (a whole new map: earlier states and sightings go)."""
        if full:
            self.states[:] = frontier.UNKNOWN
            keys, sizes = grid.leaves_of(points, sizes, self.resolution)
            grid.paint_leaves(self.states, self.lo, keys, sizes, np.asarray(states, dtype=np.uint8))
            self.occupied_sightings = (self.states == frontier.OCCUPIED).astype(np.uint8)
            self.tracked_known = int(np.count_nonzero(self.tracked & (self.states != frontier.UNKNOWN)))
            return
        idx, inside = self.index(points)
        idx = idx[inside]
        states = np.asarray(states)[inside]
        cells = idx[:, 0], idx[:, 1], idx[:, 2]
        tracked, was_known, known = (
            self.tracked[cells],
            self.states[cells] != frontier.UNKNOWN,
            states != frontier.UNKNOWN,
        )
        self.tracked_known += int(np.count_nonzero(tracked & known & ~was_known)) - int(
            np.count_nonzero(tracked & was_known & ~known)
        )
        self.states[cells] = states
        hit = idx[states == frontier.OCCUPIED]
        hit = hit[:, 0], hit[:, 1], hit[:, 2]
        self.occupied_sightings[hit] = (
            np.minimum(self.occupied_sightings[hit], self.obstacle_sightings - 1) + 1
        )

    def sweep(self, position, radius):
        """Marks the cells within radius of the MAV's position as free space it has been in."""
        r = int(np.ceil(radius / self.resolution))
        span = np.arange(-r, r + 1)
        offsets = np.stack(np.meshgrid(span, span, span, indexing="ij"), axis=-1).reshape(-1, 3)
        offsets = offsets[np.sum(offsets**2, axis=1) * self.resolution**2 <= radius**2]
        idx = self.index(np.asarray(position, dtype=float))[0] + offsets  # integers: no rounding holes
        idx = idx[np.all((idx >= 0) & (idx < np.array(self.shape)), axis=1)]
        self.swept[idx[:, 0], idx[:, 1], idx[:, 2]] = True

    def passable(self, window):
        """Which cells of window (a tuple of slices) the MAV may pass: swept, or known free and
        not remembered as an obstacle (become occupied obstacle_sightings times, and, with
        forget_detached, next to an occupied cell)."""
        free = self.states[window] == frontier.FREE
        remembered = free & (self.occupied_sightings[window] >= self.obstacle_sightings)
        if self.forget_detached and remembered.any():
            remembered &= self._attached(window)
        return (free & ~remembered) | self.swept[window]

    def obstacles(self, window):
        """Which cells of window block the MAV for what the map shows in them (occupied, or
        remembered as an obstacle), not for being unknown."""
        return ~self.passable(window) & (self.states[window] != frontier.UNKNOWN)

    def _attached(self, window):
        """Which cells of window have an occupied 26-neighbour (outside the map counts as none)."""
        box = tuple(slice(max(w.start - 1, 0), min(w.stop + 1, n)) for w, n in zip(window, self.shape))
        touching = ndimage.binary_dilation(
            self.states[box] == frontier.OCCUPIED, structure=np.ones((3, 3, 3), dtype=bool)
        )
        return touching[tuple(slice(w.start - b.start, w.stop - b.start) for w, b in zip(window, box))]

    def center(self, idx):
        return grid.centers_of(np.asarray(idx) + self.lo, self.resolution)

    def unknown_direction(self, point):
        """Unit horizontal direction (2,) from the cell at point to the mean of its unknown
        26-neighbours inside the bounds, or zeros if they lie straight above or below (or none)."""
        idx, _ = self.index(np.asarray(point, dtype=float))
        nb = idx[0] + frontier.OFFSETS
        centers = self.center(nb)
        ok = np.all((nb >= 0) & (nb < np.array(self.shape)), axis=1) & np.all(
            (centers >= self.bounds[:3]) & (centers <= self.bounds[3:]), axis=1
        )
        unknown = np.zeros(len(nb), dtype=bool)
        unknown[ok] = self.states[nb[ok, 0], nb[ok, 1], nb[ok, 2]] == frontier.UNKNOWN
        direction = frontier.OFFSETS[unknown, :2].sum(axis=0).astype(float)
        norm = np.linalg.norm(direction)
        return direction / norm if norm > 0 else np.zeros(2)


class Planner:
    """Shortest paths over the cells of a planning grid (the map's cells pooled by `stride`) that
    are passable (LocalMap.passable), and at least `radius` away from any other
    cell, and radius + vertical_margin_m above and below an obstacle, and outside the spheres
    around other vehicles (set_others)."""

    def __init__(self, local_map, radius, stride=1, keep_out_m=0.0, vertical_margin_m=0.0):
        self.map = local_map
        self.radius = radius
        self.stride = int(stride)
        self.resolution = local_map.resolution * self.stride
        # From obstacles, vertical distances count less, by this factor: clear of them by radius
        # (measured between cell centres, less half a cell), the MAV keeps radius +
        # vertical_margin_m above and below. The camera sees neither straight up nor straight
        # down, so the map of the ceiling above the MAV and of the floor under it is as old as the
        # last look from afar: with a drifting pose estimate the least sure. Unknown space needs
        # no such margin (the camera's narrow view cone just beyond its minimum range would then
        # be too low to fly into).
        half = 0.5 * self.resolution
        self.scale = np.array([1.0, 1.0, (radius + half) / (radius + vertical_margin_m + half)])
        self.keep_out_m = keep_out_m
        self.set_others(())

    def set_others(self, positions, start=None):
        """The other vehicles to keep keep_out_m from (N x 3 positions); a vehicle already closer
        to start than that is kept from coming closer still (but for a centimetre), so that it can
        always move away, and only away."""
        self.others = np.asarray(positions, dtype=float).reshape(-1, 3)
        self.others_keep_out = np.full(len(self.others), self.keep_out_m)
        if start is not None and len(self.others):
            near = np.linalg.norm(self.others - np.asarray(start, dtype=float), axis=1) - 0.01
            self.others_keep_out = np.minimum(self.others_keep_out, near)

    def grid_shape(self):
        return tuple(int(np.ceil(n / self.stride)) for n in self.map.shape)

    def safe_cells(self, lo, hi):
        """Which planning cells of the window [lo, hi) (planning-grid indices) are safe: at least
        the MAV's radius from a blocked cell, and outside another vehicle's keep-out."""
        return self.clearance(lo, hi) >= self.radius

    def passable_cells(self, lo, hi):
        """Which planning cells of the window [lo, hi) (planning-grid indices) are passable: all
        the map cells in them are (LocalMap.passable); outside the map is blocked."""
        return self._pooled(lo, hi, self.map.passable).all(axis=(1, 3, 5))

    def obstacle_cells(self, lo, hi):
        """Which planning cells of the window [lo, hi) hold an obstacle (LocalMap.obstacles)."""
        return self._pooled(lo, hi, self.map.obstacles).any(axis=(1, 3, 5))

    def _pooled(self, lo, hi, of_window):
        """of_window(window) over the map cells of the planning cells [lo, hi), False beyond the
        map, shaped (nx, stride, ny, stride, nz, stride)."""
        m, s = self.map, self.stride
        lo, hi = np.asarray(lo), np.asarray(hi)
        fine = np.zeros(tuple((hi - lo) * s), dtype=bool)
        a, b = np.maximum(lo * s, 0), np.minimum(hi * s, m.shape)
        window = tuple(slice(i, j) for i, j in zip(a, b))
        fine[tuple(slice(i, j) for i, j in zip(a - lo * s, b - lo * s))] = of_window(window)
        shape = tuple(int(n) for n in hi - lo)
        return fine.reshape(shape[0], s, shape[1], s, shape[2], s)

    def distance_to_blocked(self, points, near):
        """Distance (m) from each of points (N x 3) to the nearest blocked planning cell's box
        (to an obstacle's, its vertical part scaled as in clearance()), counting the blocked cells
        within the radius of any of them; points lie within a few cells of the cell `near`
        (planning-grid index). Capped at the radius."""
        origin = self.map.center(np.zeros(3)) - 0.5 * self.map.resolution
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        cells = (points - origin) / self.resolution
        reach = (
            int(
                np.ceil(
                    np.abs(cells - np.asarray(near) - 0.5).max()
                    + self.radius / self.resolution / self.scale[2]
                )
            )
            + 1
        )
        lo, hi = np.asarray(near) - reach, np.asarray(near) + reach + 1
        layers = [(~self.passable_cells(lo, hi), 1.0)]
        if self.scale[2] < 1.0:
            layers.append((self.obstacle_cells(lo, hi), self.scale))
        distance = np.full(len(points), self.radius)
        for blocked, scale in layers:
            blocked = lo + np.argwhere(blocked)
            if len(blocked):
                # Per axis, how far each point lies outside each blocked cell's box (in cells).
                gap = np.maximum(np.abs(cells[:, None, :] - (blocked[None, :, :] + 0.5)) - 0.5, 0.0) * scale
                distance = np.minimum(distance, np.sqrt((gap**2).sum(axis=2)).min(axis=1) * self.resolution)
        return distance

    def map_clearance_at(self, points):
        """The clearance (m, as clearance(), but for the map alone, without the other vehicles)
        of the planning cells that hold points (N x 3, inside the map)."""
        origin = self.map.center(np.zeros(3)) - 0.5 * self.map.resolution
        idx = np.floor((np.asarray(points, dtype=float).reshape(-1, 3) - origin) / self.resolution).astype(
            int
        )
        lo = idx.min(axis=0)
        return self.clearance(lo, idx.max(axis=0) + 1, others=False)[tuple((idx - lo).T)]

    def clearance(self, lo, hi, others=True):
        """Per planning cell of the window [lo, hi) (planning-grid indices), its distance to the
        nearest blocked cell (m; 0 where it is blocked, -inf inside another vehicle's keep-out if
        others), vertical distances to an obstacle counting less by the vertical margin's factor.
        The clearance also counts the blocked cells around the window; outside the map is
        blocked."""
        pad = np.ceil(self.radius / self.resolution / self.scale).astype(int) + 1
        lo_pad, hi_pad = np.asarray(lo) - pad, np.asarray(hi) + pad
        layers = [(self.passable_cells(lo_pad, hi_pad), None)]
        if self.scale[2] < 1.0:
            layers.append((~self.obstacle_cells(lo_pad, hi_pad), self.scale))
        clearance = np.inf
        for clear, sampling in layers:
            # Blocked rim: the distance transform needs a blocked cell, and the rim is farther
            # than the radius from the window.
            clear[[0, -1], :, :] = clear[:, [0, -1], :] = clear[:, :, [0, -1]] = False
            clearance = np.minimum(clearance, ndimage.distance_transform_edt(clear, sampling=sampling))
        # The distance is to the nearest blocked cell's centre; the wall is half a cell nearer.
        clearance = np.maximum(clearance * self.resolution - 0.5 * self.resolution, 0.0)
        clearance = clearance[tuple(slice(k, -k) for k in pad)]
        origin, lo = self.map.center(np.zeros(3)) - 0.5 * self.map.resolution, np.asarray(lo)
        for q, r in zip(self.others if others else (), self.others_keep_out):
            a = np.maximum(np.floor((q - r - origin) / self.resolution).astype(int) - lo, 0)
            b = np.minimum(np.floor((q + r - origin) / self.resolution).astype(int) - lo + 1, clearance.shape)
            if r <= 0.0 or np.any(a >= b):
                continue
            axes = [
                origin[k] + (lo[k] + np.arange(a[k], b[k]) + 0.5) * self.resolution - q[k] for k in range(3)
            ]
            d2 = axes[0][:, None, None] ** 2 + axes[1][None, :, None] ** 2 + axes[2][None, None, :] ** 2
            window = clearance[tuple(slice(i, j) for i, j in zip(a, b))]
            window[d2 <= r * r] = -np.inf
        return clearance

    def blocked_by_others(self, points):
        """Whether any of points (N x 3) lies in the sphere kept around another vehicle."""
        if not len(self.others) or not len(points):
            return False
        d = np.linalg.norm(np.asarray(points)[:, None, :] - self.others[None, :, :], axis=2)
        return bool(np.any(d <= self.others_keep_out[None, :]))

    def sees(self, viewpoints, goal):
        """Which viewpoints see goal: every map cell on the segment, but the goal's own and its
        neighbours', is known free (or swept)."""
        m = self.map
        length = np.linalg.norm(goal - viewpoints, axis=1)
        steps = int(np.ceil(length.max() / (0.5 * m.resolution))) if len(length) else 0
        f = np.linspace(0.0, 1.0, max(steps, 2))
        samples = viewpoints[:, None, :] + f[None, :, None] * (goal - viewpoints)[:, None, :]
        near_goal = (1.0 - f)[None, :] * length[:, None] <= 1.5 * m.resolution
        idx, inside = m.index(samples.reshape(-1, 3))
        clear = np.zeros(len(idx), dtype=bool)
        i = idx[inside]
        clear[inside] = (m.states[i[:, 0], i[:, 1], i[:, 2]] == frontier.FREE) | m.swept[
            i[:, 0], i[:, 1], i[:, 2]
        ]
        return np.all(clear.reshape(samples.shape[:2]) | near_goal, axis=1)

    def plan(self, start, goal, view_min, view_max, half_vfov, tolerance):
        """Waypoints (N x 3, m) from start to the nearest (by path length) reachable safe cell from
        which a level camera sees goal: horizontally view_min..view_max (m) away, within half_vfov
        (rad) of the horizon, and looking into the goal's unknown neighbours if any such view is
        reachable. Without such a cell, to the reachable cell nearest the goal if it is
        within `tolerance` (m); else None (unreachable)."""
        goal = np.asarray(goal, dtype=float)

        def views(centers, reachable):
            offset = goal - centers
            horizontal = np.hypot(offset[:, 0], offset[:, 1])
            ok = (
                reachable
                & (horizontal >= view_min)
                & (horizontal <= view_max)
                & (np.abs(offset[:, 2]) <= horizontal * np.tan(half_vfov))
            )
            ok[ok] = self.sees(centers[ok], goal)
            # Rather a view that looks through the goal into the unknown beside it: seen from the
            # side, a frontier cell hides the unknown cell behind it and stays a frontier.
            facing = ok & (offset[:, :2] @ self.map.unknown_direction(goal) >= 0.5 * horizontal)
            return facing if facing.any() else ok

        return self._plan(start, goal, views, view_max + 1.0, tolerance)

    def plan_to(self, start, point, tolerance):
        """Waypoints (N x 3, m) from start to point itself (the planning cell it lies in, then the
        point), or, if that cell cannot be reached, to the reachable cell nearest it if it is
        within `tolerance` (m); else None."""
        point = np.asarray(point, dtype=float)
        reach = 0.5 * np.sqrt(3.0) * self.resolution  # the planning cell that holds the point
        path = self._plan(
            start,
            point,
            lambda centers, reachable: reachable & (np.linalg.norm(point - centers, axis=1) <= reach),
            1.0,
            tolerance,
        )
        if path is None or np.linalg.norm(path[-1] - point) > reach:
            return path
        return np.vstack([path, point])

    def _plan(self, start, goal, targets, margin_m, tolerance):
        """The shortest path from start to a cell that targets(centers, reachable) accepts. The
        search starts in a box around start and goal (margin_m around them) and doubles its margin
        while it finds no target, up to the whole map, or until the space reachable from start
        lies inside the box: most paths are short, and the cost grows with the box."""
        shape = np.array(self.grid_shape())
        origin = self.map.center(np.zeros(3)) - 0.5 * self.map.resolution  # corner of the grid
        start_idx = np.floor((np.asarray(start) - origin) / self.resolution).astype(int)
        if np.any(start_idx < 0) or np.any(start_idx >= shape):
            return None
        goal_idx = np.clip(np.floor((goal - origin) / self.resolution).astype(int), 0, shape - 1)
        margin = int(np.ceil(margin_m / self.resolution))
        while True:
            lo = np.maximum(np.minimum(start_idx, goal_idx) - margin, 0)
            hi = np.minimum(np.maximum(start_idx, goal_idx) + margin + 1, shape)
            path, complete = self.search(
                lo, hi, start, start_idx - lo, origin + lo * self.resolution, goal, targets, tolerance
            )
            if path is not None or complete:
                return path
            margin *= 2

    def search(self, lo, hi, start, start_idx, origin, goal, targets, tolerance):
        """_plan() in the window [lo, hi) whose corner is at origin (m), from start (m) in the cell
        start_idx (relative to the window): the path, and whether a larger window could reach
        no more (the space reachable from start touches none of the window's faces inside the
        map). Without a target, the fallback to the cell nearest the goal (within tolerance) only
        then: before, a larger window may hold a target."""
        clearance = self.clearance(lo, hi)
        safe = clearance >= self.radius
        # Wherever the MAV is, it can leave. Where the map shows it nearer a blocked cell than its
        # radius (a speck of depth noise, a wall seen only now), it leaves through the passable
        # cells around it that are no nearer to one than itself: held to its full radius there,
        # it could never plan again.
        own = min(self.radius, max(float(clearance[tuple(start_idx)]), 1e-9))
        around = np.ogrid[tuple(slice(0, n) for n in safe.shape)]
        d2 = sum((a - i) ** 2 for a, i in zip(around, start_idx)) * self.resolution**2
        escape = (d2 <= (self.radius + self.resolution) ** 2) & (clearance >= own) & ~safe
        if escape.any():
            # The clearance is between cell centres, and the MAV's own cell's centre may lie much
            # nearer an edge than the MAV: measured from there, a way along the edge would be "no
            # nearer", and the MAV would fly into it.
            cells = np.argwhere(escape)
            near = self.distance_to_blocked(origin + (cells + 0.5) * self.resolution, lo + start_idx)
            itself = self.distance_to_blocked(start, lo + start_idx)[0]
            escape[tuple(cells[near < itself - 1e-9].T)] = False
        safe |= escape
        safe[tuple(start_idx)] = True
        # Only the start's connected part: shut in a room, the MAV searches the room, not the floor.
        labels = ndimage.label(safe, structure=np.ones((3, 3, 3), dtype=bool))[0]
        safe = labels == labels[tuple(start_idx)]
        inner = [
            (a, k)
            for a in range(3)
            for k, face in ((0, lo[a] > 0), (-1, hi[a] < self.grid_shape()[a]))
            if face
        ]
        complete = not any(np.take(safe, k, axis=a).any() for a, k in inner)
        graph, index_of, coords = neighbor_graph(safe, self.resolution)
        source = int(index_of[np.ravel_multi_index(start_idx, safe.shape)])
        dist, pred = dijkstra(graph, directed=False, indices=source, return_predecessors=True)
        centers = origin + (coords + 0.5) * self.resolution
        views = targets(centers, np.isfinite(dist))
        if views.any():
            best = int(np.argmin(np.where(views, dist, np.inf)))
        elif not complete:
            return None, False
        else:
            to_goal = np.where(np.isfinite(dist), np.linalg.norm(goal - centers, axis=1), np.inf)
            best = int(np.argmin(to_goal))
            if to_goal[best] > tolerance:
                return None, True
        path = [best]
        while path[-1] != source:
            path.append(int(pred[path[-1]]))
        return centers[path[::-1]], complete
