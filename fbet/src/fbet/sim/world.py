"""Worlds made of axis-aligned boxes, read from the YAML world format:

    bounds: [xmin, ymin, zmin, xmax, ymax, zmax]   # the volume to explore, metres, map frame
    start: [x, y, z, yaw]                          # where the sensor platform starts
    starts:                                        # optional, for several MAVs: each one's start
      - [x, y, z, yaw]                             #   (the first is start, which may then be left out)
    boxes:                                         # solid axis-aligned boxes
      - [xmin, ymin, zmin, xmax, ymax, zmax]
"""
import os

import numpy as np
import yaml

MIN_START_GAP_M = 1.0  # between two MAVs' starts
WORLDS_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "worlds")


class World:
    """Boxes (N x 6 array of min/max corners), exploration bounds and start poses (start: the
    first MAV's; starts: one per MAV, start first)."""

    def __init__(self, bounds, start, boxes, starts=None):
        self.bounds = _floats(bounds, 6, "bounds")
        if np.any(self.bounds[:3] >= self.bounds[3:]):
            raise ValueError("bounds: each min must be < its max, got %s" % list(self.bounds))
        self.start = _floats(start, 4, "start")
        boxes = [_floats(b, 6, "boxes[%d]" % i) for i, b in enumerate(boxes or [])]
        self.boxes = np.array(boxes, dtype=float).reshape(-1, 6)
        bad = np.nonzero(np.any(self.boxes[:, :3] >= self.boxes[:, 3:], axis=1))[0]
        if bad.size:
            raise ValueError("boxes[%d]: each min must be < its max" % bad[0])
        if not self.inside_bounds(self.start[:3]):
            raise ValueError("start %s is outside bounds" % list(self.start[:3]))
        if self.collides(self.start[:3]):
            raise ValueError("start %s is inside a box" % list(self.start[:3]))
        self.starts = np.array([_floats(s, 4, "starts[%d]" % i) for i, s in enumerate(starts or [start])])
        if not np.array_equal(self.starts[0], self.start):
            raise ValueError("starts[0] %s must be start %s" % (list(self.starts[0]), list(self.start)))
        for i, s in enumerate(self.starts[1:], 1):
            if not self.inside_bounds(s[:3]) or self.collides(s[:3]):
                raise ValueError("starts[%d] %s is outside bounds or inside a box" % (i, list(s[:3])))
            gap = np.linalg.norm(self.starts[:i, :3] - s[:3], axis=1).min()
            if gap < MIN_START_GAP_M:
                raise ValueError(
                    "starts[%d] %s is %.2f m from another start (at least %.1f m)"
                    % (i, list(s[:3]), gap, MIN_START_GAP_M)
                )

    def inside_bounds(self, p):
        p = np.asarray(p, dtype=float)
        return bool(np.all(p >= self.bounds[:3]) and np.all(p <= self.bounds[3:]))

    def collides(self, p, radius=0.0):
        """True if the sphere of `radius` (m) around p touches a box."""
        p = np.asarray(p, dtype=float)
        nearest = np.clip(p, self.boxes[:, :3], self.boxes[:, 3:])
        return (
            bool(np.any(np.sum((nearest - p) ** 2, axis=1) <= radius * radius)) if len(self.boxes) else False
        )

    def distance(self, p):
        """Distance (m) from p to the nearest box (inf without boxes)."""
        if not len(self.boxes):
            return float("inf")
        p = np.asarray(p, dtype=float)
        nearest = np.clip(p, self.boxes[:, :3], self.boxes[:, 3:])
        return float(np.sqrt(np.min(np.sum((nearest - p) ** 2, axis=1))))

    def boxes_near(self, origin, max_t):
        """Boxes with a point within max_t of origin."""
        nearest = np.clip(origin, self.boxes[:, :3], self.boxes[:, 3:])
        return self.boxes[np.sum((nearest - origin) ** 2, axis=1) <= max_t * max_t]

    def raycast(self, origin, directions, max_t):
        """Ray parameter of the first box hit along origin + t * direction (t in (0, max_t]); inf if none."""
        inv = [1.0 / _nonzero(np.asarray(directions, dtype=np.float32)[:, a]) for a in range(3)]
        best = np.full(len(inv[0]), np.inf, dtype=np.float32)
        for box in self.boxes_near(origin, max_t):
            first_hit(box, origin, inv, best)
        best[best > max_t] = np.inf
        return best

    def free_cell_centers(self, resolution):
        """Centres of the cells inside bounds whose centre lies in no box (the explorable space)."""
        lo, hi = self.bounds[:3], self.bounds[3:]
        axes = [np.arange(np.floor(lo[a] / resolution), np.ceil(hi[a] / resolution)) for a in range(3)]
        axes = [(ax + 0.5) * resolution for ax in axes]
        axes = [ax[(ax >= lo[a]) & (ax <= hi[a])] for a, ax in enumerate(axes)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        inside = np.zeros(len(grid), dtype=bool)
        for box in self.boxes:
            inside |= np.all((grid >= box[:3]) & (grid <= box[3:]), axis=1)
        return grid[~inside]


def _nonzero(d):
    """Directions with exact zeros nudged, so that slab tests never compute 0 * inf."""
    return np.where(d == 0.0, np.float32(1e-12), d)


def first_hit(box, origin, inv, best):
    """Lowers `best` (ray parameters, updated in place) where a ray enters `box` earlier.
    inv: the three arrays of reciprocal direction components, of best's shape."""
    t_near = np.full(best.shape, -np.inf, dtype=np.float32)
    t_far = np.full(best.shape, np.inf, dtype=np.float32)
    for a in range(3):
        t1 = (np.float32(box[a] - origin[a])) * inv[a]
        t2 = (np.float32(box[a + 3] - origin[a])) * inv[a]
        np.maximum(t_near, np.minimum(t1, t2), out=t_near)
        np.minimum(t_far, np.maximum(t1, t2), out=t_far)
    hit = (t_far >= t_near) & (t_near > 0.0) & (t_near < best)
    best[hit] = t_near[hit]


def _floats(values, n, name):
    try:
        out = np.array(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError("%s: expected %d numbers, got %r" % (name, n, values))
    if out.size != n or not np.all(np.isfinite(out)):
        raise ValueError("%s: expected %d finite numbers, got %r" % (name, n, values))
    return out


def world_path(name_or_path):
    """A built-in world's file (`office`) or the given path."""
    if os.path.sep in name_or_path or name_or_path.endswith(".yaml"):
        return name_or_path
    return os.path.normpath(os.path.join(WORLDS_DIR, name_or_path + ".yaml"))


def load_world(name_or_path):
    path = world_path(name_or_path)
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except OSError as e:
        raise ValueError("cannot read world %s: %s" % (path, e))
    if not isinstance(data, dict) or "bounds" not in data or not ("start" in data or data.get("starts")):
        raise ValueError("world %s: needs 'bounds' and 'start' or 'starts' (and 'boxes')" % path)
    starts = data.get("starts")
    if starts is not None and not isinstance(starts, list):
        raise ValueError("world %s: 'starts' must be a list of [x, y, z, yaw]" % path)
    return World(data["bounds"], data["start"] if "start" in data else starts[0], data.get("boxes"), starts)
