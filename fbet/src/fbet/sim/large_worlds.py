"""Large generated worlds (worldgen's kinds "building" and "yard"), for scale: whole buildings and
yards rather than rooms. Boxes in the world-file format; every free region is reachable.

- building: storeys of 3.5 m joined by two open shafts (3 x 3 m) a MAV flies through; each storey
  a grid of rooms of 8-12 m whose walls have doors (1.2 m x 2.1 m) between every pair of rooms.
- yard: a walled yard (3 m walls) with stacks of shipping containers, sheds and trees (a trunk
  and a canopy), 15 m of air above the ground.
"""
import numpy as np

STOREY_M = 3.5
SLAB_M = 0.3
WALL_M = 0.2
SHAFT_M = 3.0
DOOR_M = (1.2, 2.1)  # width, height
CONTAINER_M = (6.1, 2.4, 2.6)


def building(rng, sx, sy, storeys):
    sx, sy = float(sx), float(sy)
    height = storeys * STOREY_M
    boxes = [
        [-0.2, -0.2, -0.2, sx + 0.2, sy + 0.2, 0.0],
        [-0.2, -0.2, height, sx + 0.2, sy + 0.2, height + 0.2],
    ]
    boxes += _shell(sx, sy, height)
    shafts = [
        [2.0, 2.0, 2.0 + SHAFT_M, 2.0 + SHAFT_M],
        [sx - 2.0 - SHAFT_M, sy - 2.0 - SHAFT_M, sx - 2.0, sy - 2.0],
    ]
    for k in range(1, storeys):
        boxes += _slab(sx, sy, k * STOREY_M - SLAB_M, k * STOREY_M, shafts)
    xs = _splits(rng, sx, 8.0, 12.0)
    ys = _splits(rng, sy, 8.0, 12.0)
    for k in range(storeys):
        z0, z1 = k * STOREY_M, (k + 1) * STOREY_M - SLAB_M * (k + 1 < storeys)
        for x in xs[1:-1]:
            boxes += _wall(rng, "x", x, ys, z0, z1, shafts)
        for y in ys[1:-1]:
            boxes += _wall(rng, "y", y, xs, z0, z1, shafts)
    start = [1.0 + SHAFT_M / 2 + 2.5, 1.5, 1.2, 0.0]
    return {
        "description": "generated building, %d storeys of %.1f m, %.0f x %.0f m, %d x %d rooms a storey"
        % (storeys, STOREY_M, sx, sy, len(xs) - 1, len(ys) - 1),
        "bounds": [0.0, 0.0, 0.0, sx, sy, height],
        "start": start,
        "starts": [start],
        "boxes": _rounded(boxes),
    }


def yard(rng, sx, sy, height=15.0):
    sx, sy = float(sx), float(sy)
    boxes = [[-0.2, -0.2, -0.3, sx + 0.2, sy + 0.2, 0.0]] + _shell(sx, sy, 3.0)
    taken = [[0.0, 0.0, 6.0, 6.0]]  # the start area
    for _ in range(int(sx * sy / 150.0)):
        kind = rng.choice(["containers", "containers", "shed", "tree"])
        if kind == "containers":
            along_x = rng.random() < 0.5
            lx, ly = (CONTAINER_M[0], CONTAINER_M[1]) if along_x else (CONTAINER_M[1], CONTAINER_M[0])
            n = int(rng.integers(1, 4))  # side by side
            w, d = (lx, ly * n) if along_x else (lx * n, ly)
        elif kind == "shed":
            w, d = rng.uniform(6.0, 12.0), rng.uniform(5.0, 10.0)
        else:
            w = d = 3.0
        x, y = rng.uniform(1.0, sx - w - 1.0), rng.uniform(1.0, sy - d - 1.0)
        footprint = [x - 2.0, y - 2.0, x + w + 2.0, y + d + 2.0]  # 2 m lanes between things
        if any(_overlap(footprint, t) for t in taken):
            continue
        taken.append(footprint)
        if kind == "containers":
            levels = int(rng.integers(1, 4))
            boxes.append([x, y, 0.0, x + w, y + d, levels * CONTAINER_M[2]])
        elif kind == "shed":
            boxes.append([x, y, 0.0, x + w, y + d, rng.uniform(3.0, 6.0)])
        else:
            boxes.append([x + 1.3, y + 1.3, 0.0, x + 1.7, y + 1.7, 3.0])
            boxes.append([x, y, 3.0, x + 3.0, y + 3.0, rng.uniform(4.5, 6.0)])
    start = [3.0, 3.0, 1.5, 0.0]
    return {
        "description": "generated yard, %.0f x %.0f m, %d boxes" % (sx, sy, len(boxes)),
        "bounds": [0.0, 0.0, 0.0, sx, sy, height],
        "start": start,
        "starts": [start],
        "boxes": _rounded(boxes),
    }


def _shell(sx, sy, height):
    return [
        [-0.2, -0.2, 0.0, 0.0, sy + 0.2, height],
        [sx, -0.2, 0.0, sx + 0.2, sy + 0.2, height],
        [0.0, -0.2, 0.0, sx, 0.0, height],
        [0.0, sy, 0.0, sx, sy + 0.2, height],
    ]


def _slab(sx, sy, z0, z1, holes):
    """A floor plate without the holes ([x0, y0, x1, y1] each): rectangles between their edges."""
    xs = sorted({0.0, sx} | {h[0] for h in holes} | {h[2] for h in holes})
    ys = sorted({0.0, sy} | {h[1] for h in holes} | {h[3] for h in holes})
    out = []
    for x0, x1 in zip(xs[:-1], xs[1:]):
        for y0, y1 in zip(ys[:-1], ys[1:]):
            if not any(_overlap([x0, y0, x1, y1], h) for h in holes):
                out.append([x0, y0, z0, x1, y1, z1])
    return out


def _wall(rng, axis, at, splits, z0, z1, keep_clear):
    """A wall at x (axis "x") or y = at across the rooms between splits, with a door into every
    room; none where it would cross a shaft."""
    out = []
    for a, b in zip(splits[:-1], splits[1:]):
        door = rng.uniform(a + 0.5, b - 0.5 - DOOR_M[0])
        for lo, hi, top in ((a, door, z1), (door, door + DOOR_M[0], z1), (door + DOOR_M[0], b, z1)):
            bottom = z0 + DOOR_M[1] if lo == door else z0
            rect = (
                [at - WALL_M / 2, lo, at + WALL_M / 2, hi]
                if axis == "x"
                else [lo, at - WALL_M / 2, hi, at + WALL_M / 2]
            )
            clear = [[c[0] - 1.0, c[1] - 1.0, c[2] + 1.0, c[3] + 1.0] for c in keep_clear]
            if hi > lo and bottom < top and not any(_overlap(rect, c) for c in clear):
                out.append([rect[0], rect[1], bottom, rect[2], rect[3], top])
    return out


def _splits(rng, length, lo, hi):
    """Room edges from 0 to length, rooms lo to hi long."""
    n = max(1, int(round(length / rng.uniform(lo, hi))))
    return list(np.linspace(0.0, length, n + 1))


def _overlap(a, b):
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _rounded(boxes):
    return [[float(np.round(v, 2)) for v in b] for b in boxes]
