"""Seeded world generator: indoor worlds of axis-aligned boxes in the world-file format (see
fbet.world), for exploring a family of worlds rather than a handful. Kinds: "rooms" (a grid of
rooms joined by doors), "corridor" (a corridor with rooms off it), "hall" (an open hall with
pillars and clutter), "racks" (rows of tall racks). Ceilings 2.5-5 m, sizes 6 x 6 m to 40 x 20 m.

Every room is reachable through doors at least DOOR_WIDTH_M[0] wide and DOOR_HEIGHT_M high, and
furniture either stands against a wall or keeps CLEARANCE_M from walls, doors and other
furniture, so that no free space is closed off or hidden in a gap no camera looks into."""
import numpy as np
import yaml

from fbet.sim import large_worlds

KINDS = ("rooms", "corridor", "hall", "racks")
# Chosen by name only (a seed alone picks among KINDS): whole buildings and yards (large_worlds).
LARGE_KINDS = ("building", "yard")
WALL_M = 0.15  # interior wall thickness
DOOR_WIDTH_M = (1.0, 1.4)
DOOR_HEIGHT_M = 2.1
CLEARANCE_M = 0.9  # free space kept around free-standing furniture and in front of doors
MAX_STARTS = 4  # starts written for several MAVs


def generate(seed, kind=None, size_m=(100.0, 100.0), storeys=4):
    """A world as a dict (bounds, start, boxes, description) from a seed; kind None picks one
    from the seed too. size_m (x, y) and storeys are the large kinds' (LARGE_KINDS)."""
    rng = np.random.default_rng(seed)
    if kind == "building":
        return _seeded(large_worlds.building(rng, size_m[0], size_m[1], storeys), kind, seed)
    if kind == "yard":
        return _seeded(large_worlds.yard(rng, size_m[0], size_m[1]), kind, seed)
    kind = KINDS[rng.integers(len(KINDS))] if kind is None else kind
    if kind not in KINDS:
        raise ValueError("kind must be one of %s, not %r" % (", ".join(KINDS), kind))
    height = float(np.round(rng.uniform(2.5, 5.0), 1))
    builder = _Builder(rng, height)
    description = {
        "rooms": builder.rooms,
        "corridor": builder.corridor,
        "hall": builder.hall,
        "racks": builder.racks,
    }[kind]()
    sx, sy = builder.size
    start = builder.start()
    # Drawn last, so that the rest of a seed's world is as it was before several MAVs.
    starts = builder.starts(start, MAX_STARTS)
    return {
        "description": "generated %s world, seed %d: %s, %.0f x %.0f x %.1f m"
        % (kind, seed, description, sx, sy, height),
        "bounds": [0.0, 0.0, 0.0, sx, sy, height],
        "start": start,
        "starts": starts,
        "boxes": builder.boxes,
    }


def _seeded(world, kind, seed):
    world["description"] = world["description"].replace(
        "generated %s" % kind, "generated %s, seed %d" % (kind, seed)
    )
    return world


def write(path, world):
    """Writes a generated world as a world file."""
    with open(path, "w") as f:
        f.write("# %s\n" % world["description"])
        yaml.safe_dump(
            {k: world[k] for k in ("bounds", "start", "starts", "boxes")},
            f,
            default_flow_style=None,
            sort_keys=False,
        )


class _Builder:
    def __init__(self, rng, height):
        self.rng, self.height = rng, height
        self.size = (0.0, 0.0)
        self.boxes = []
        self.keep_clear = []  # footprints [x0, y0, x1, y1] nothing may stand on (doors, furniture)
        self.start_area = None  # footprint where the MAV starts

    # -- kinds -------------------------------------------------------------------------------

    def rooms(self):
        rng = self.rng
        nx, ny = int(rng.integers(1, 5)), int(rng.integers(1, 4))
        xs = self._splits(nx, 3.0, 6.0, 40.0)
        ys = self._splits(ny, 3.0, 6.0, 20.0)
        self._shell(xs[-1], ys[-1])
        cells = [(i, j) for i in range(nx) for j in range(ny)]
        doors = self._spanning_doors(cells)
        for i in range(nx):
            for j in range(ny):
                if i + 1 < nx:  # wall at x = xs[i + 1] between (i, j) and (i + 1, j)
                    self._wall("x", xs[i + 1], ys[j], ys[j + 1], ((i, j), (i + 1, j)) in doors)
                if j + 1 < ny:
                    self._wall("y", ys[j + 1], xs[i], xs[i + 1], ((i, j), (i, j + 1)) in doors)
        for i in range(nx):
            for j in range(ny):
                self._furnish([xs[i], ys[j], xs[i + 1], ys[j + 1]])
        self.start_area = [xs[0], ys[0], xs[1], ys[1]]
        return "%d x %d rooms" % (nx, ny)

    def corridor(self):
        rng = self.rng
        length = float(np.round(rng.uniform(10.0, 40.0), 1))
        width = float(np.round(rng.uniform(1.8, 3.0), 1))
        depth = [float(np.round(rng.uniform(3.0, 8.0), 1)) for _ in range(2)]
        two_sides = bool(rng.random() < 0.6) and depth[0] + depth[1] + width <= 20.0
        if not two_sides:
            depth[1] = 0.0
        y0, y1 = depth[0], depth[0] + width  # the corridor's sides
        self._shell(length, y1 + depth[1])
        for side, (y_wall, lo, hi) in enumerate(((y0, 0.0, y0), (y1, y1, y1 + depth[1]))):
            if hi - lo <= 0.0:
                continue
            xs = self._splits(
                max(1, int(round(length / rng.uniform(3.5, 6.0)))), 3.0, 7.0, length, total=length
            )
            for k in range(len(xs) - 1):
                self._wall("y", y_wall, xs[k], xs[k + 1], True)
                if k + 1 < len(xs) - 1:
                    self._wall("x", xs[k + 1], lo, hi, bool(rng.random() < 0.2))
                self._furnish([xs[k], lo, xs[k + 1], hi])
        self.start_area = [0.0, y0, min(length, 4.0), y1]
        return "%s of rooms along a %.1f m corridor" % ("two rows" if two_sides else "a row", width)

    def hall(self):
        rng = self.rng
        sx, sy = float(np.round(rng.uniform(6.0, 24.0), 1)), float(np.round(rng.uniform(6.0, 16.0), 1))
        self._shell(sx, sy)
        self.start_area = [0.0, 0.0, min(sx, 3.0), min(sy, 3.0)]
        self.keep_clear.append(self.start_area)
        pillars = 0
        if sx > 10.0 and rng.random() < 0.7:
            step = rng.uniform(4.0, 6.0)
            for x in np.arange(step, sx - 2.0, step):
                for y in np.arange(step, sy - 2.0, step):
                    self._place([x - 0.25, y - 0.25, x + 0.25, y + 0.25], 0.0, self.height)
                    pillars += 1
        self._furnish([0.0, 0.0, sx, sy], count=int(sx * sy / 12.0))
        return "open hall, %d pillars" % pillars

    def racks(self):
        rng = self.rng
        sx, sy = float(np.round(rng.uniform(10.0, 30.0), 1)), float(np.round(rng.uniform(8.0, 18.0), 1))
        self._shell(sx, sy)
        top = min(self.height - 0.6, float(rng.uniform(2.0, 4.0)))
        depth, aisle = float(rng.uniform(0.8, 1.2)), float(rng.uniform(1.6, 2.6))
        self.start_area = [0.0, 0.0, 2.5, sy]
        rows, y = 0, aisle
        while y + depth + aisle <= sy:
            x = 2.5 + aisle
            while x < sx - aisle:  # rack segments, with cross aisles between them
                seg = min(float(rng.uniform(3.0, 8.0)), sx - aisle - x)
                if seg >= 1.5:
                    # Shelves: levels with space between them that the camera sees into.
                    for z in np.arange(0.0, top, float(rng.uniform(0.8, 1.3))):
                        self._place([x, y, x + seg, y + depth], z, min(z + 0.08, top), clear=0.0)
                    for px in (x, x + seg - 0.1):
                        self._place([px, y, px + 0.1, y + depth], 0.0, top, clear=0.0)
                x += seg + aisle
            y += depth + aisle
            rows += 1
        return "%d rows of %.1f m racks" % (rows, top)

    # -- pieces ------------------------------------------------------------------------------

    def _splits(self, n, lo, hi, limit, total=None):
        """n + 1 coordinates from 0 splitting a length into n parts of lo..hi m (6 m to limit in
        all, or exactly total)."""
        parts = self.rng.uniform(lo, hi, n)
        length = float(np.clip(parts.sum(), 6.0, limit)) if total is None else total
        return [0.0] + list(np.round(np.cumsum(parts / parts.sum()) * length, 1))

    def _spanning_doors(self, cells):
        """Pairs of neighbouring rooms joined by a door: a random spanning tree, so every room is
        reachable, plus a few loops."""
        rng = self.rng
        seen, doors = {cells[0]}, set()
        edges = []

        def add_edges(c):
            for d in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                n = (c[0] + d[0], c[1] + d[1])
                if n in cells:
                    edges.append((c, n))

        add_edges(cells[0])
        while edges:
            a, b = edges.pop(int(rng.integers(len(edges))))
            key = (min(a, b), max(a, b))
            if b not in seen:
                seen.add(b)
                doors.add(key)
                add_edges(b)
            elif rng.random() < 0.15:
                doors.add(key)
        return doors

    def _shell(self, sx, sy):
        """Floor, ceiling and outer walls, just outside the bounds."""
        self.size, h, t = (float(sx), float(sy)), self.height, 0.2
        for box in (
            [-t, -t, -t, sx + t, sy + t, 0.0],
            [-t, -t, h, sx + t, sy + t, h + t],
            [-t, -t, 0.0, 0.0, sy + t, h],
            [sx, -t, 0.0, sx + t, sy + t, h],
            [0.0, -t, 0.0, sx, 0.0, h],
            [0.0, sy, 0.0, sx, sy + t, h],
        ):
            self.boxes.append([float(v) for v in box])

    def _wall(self, axis, at, lo, hi, door):
        """An interior wall across x = at (axis "x") or y = at from lo to hi, with a door if asked."""
        h, w = self.height, WALL_M / 2.0
        spans = [(lo, hi)]
        if door and hi - lo > DOOR_WIDTH_M[1] + 0.4:
            width = float(self.rng.uniform(*DOOR_WIDTH_M))
            start = float(self.rng.uniform(lo + 0.2, hi - 0.2 - width))
            spans = [(lo, start), (start + width, hi)]
            self._wall_box(axis, at - w, at + w, start, start + width, DOOR_HEIGHT_M, h)  # the lintel
            c = CLEARANCE_M
            self.keep_clear.append(
                [at - c, start, at + c, start + width]
                if axis == "x"
                else [start, at - c, start + width, at + c]
            )
        for a, b in spans:
            self._wall_box(axis, at - w, at + w, a, b, 0.0, h)

    def _wall_box(self, axis, c0, c1, a, b, z0, z1):
        if b - a > 1e-6 and z1 - z0 > 1e-6:
            box = [c0, a, z0, c1, b, z1] if axis == "x" else [a, c0, z0, b, c1, z1]
            self.boxes.append([float(np.round(v, 3)) for v in box])

    def _furnish(self, room, count=None):
        """Desks, shelves against walls, cabinets and crates in a room [x0, y0, x1, y1]."""
        rng = self.rng
        area = (room[2] - room[0]) * (room[3] - room[1])
        for _ in range(int(rng.integers(1, max(2, int(area / 8.0)) + 1)) if count is None else count):
            kind = rng.choice(["desk", "shelf", "cabinet", "crate"])
            for _attempt in range(20):
                if kind == "shelf":  # against a wall, tall
                    depth, length = rng.uniform(0.3, 0.5), rng.uniform(0.8, 2.0)
                    side = int(rng.integers(4))
                    inner = [
                        room[0] + WALL_M / 2,
                        room[1] + WALL_M / 2,
                        room[2] - WALL_M / 2,
                        room[3] - WALL_M / 2,
                    ]
                    if side < 2:  # along x, at the south or north wall
                        x = rng.uniform(inner[0], inner[2] - length)
                        fp = (
                            [x, inner[1], x + length, inner[1] + depth]
                            if side == 0
                            else [x, inner[3] - depth, x + length, inner[3]]
                        )
                    else:
                        y = rng.uniform(inner[1], inner[3] - length)
                        fp = (
                            [inner[0], y, inner[0] + depth, y + length]
                            if side == 2
                            else [inner[2] - depth, y, inner[2], y + length]
                        )
                    if self._place(fp, 0.0, min(self.height - 0.4, rng.uniform(1.5, 2.4)), against_wall=True):
                        break
                    continue
                sx, sy = (
                    (rng.uniform(1.2, 1.8), rng.uniform(0.6, 0.9))
                    if kind == "desk"
                    else (rng.uniform(0.4, 0.8), rng.uniform(0.4, 0.8))
                )
                c = CLEARANCE_M + WALL_M / 2
                if room[2] - room[0] < sx + 2 * c or room[3] - room[1] < sy + 2 * c:
                    break
                x, y = rng.uniform(room[0] + c, room[2] - c - sx), rng.uniform(room[1] + c, room[3] - c - sy)
                fp = [x, y, x + sx, y + sy]
                if kind == "desk":  # a top on two leg panels: free space under it
                    if self._place(fp, 0.72, 0.76):
                        self._place([x, y, x + 0.05, y + sy], 0.0, 0.72, clear=0.0)
                        self._place([x + sx - 0.05, y, x + sx, y + sy], 0.0, 0.72, clear=0.0)
                        break
                elif self._place(
                    fp, 0.0, rng.uniform(0.9, 1.5) if kind == "cabinet" else rng.uniform(0.3, 0.8)
                ):
                    break

    def _place(self, fp, z0, z1, clear=CLEARANCE_M, against_wall=False):
        """Adds a box on footprint fp if it keeps `clear` from everything kept clear (and, but for
        a piece against a wall, from the walls: checked by the room's margins); returns whether."""
        if clear > 0.0:
            grown = [fp[0] - clear, fp[1] - clear, fp[2] + clear, fp[3] + clear]
            if any(_overlap(grown, k) for k in self.keep_clear):
                return False
            # A piece against a wall needs room in front of it only.
            self.keep_clear.append(
                fp if against_wall else [fp[0] - 0.05, fp[1] - 0.05, fp[2] + 0.05, fp[3] + 0.05]
            )
        self.boxes.append([float(np.round(v, 3)) for v in (fp[0], fp[1], z0, fp[2], fp[3], z1)])
        return True

    def start(self):
        """A start pose in the start area, 0.8 m or more from every box, at 1.2 m."""
        area, boxes = self.start_area, np.array(self.boxes).reshape(-1, 6)
        for _ in range(1000):
            p = np.round(
                [
                    self.rng.uniform(area[0] + 0.5, area[2] - 0.5),
                    self.rng.uniform(area[1] + 0.5, area[3] - 0.5),
                    1.2,
                ],
                2,
            )
            if np.min(np.linalg.norm(np.clip(p, boxes[:, :3], boxes[:, 3:]) - p, axis=1)) >= 0.8:
                return [float(v) for v in p] + [float(np.round(self.rng.uniform(-np.pi, np.pi), 2))]
        raise RuntimeError("no free start in %s" % area)

    def starts(self, start, n):
        """start and up to n - 1 more starts in the start area, nearest to it first, each 0.7 m or
        more from every box and 1.2 m or more from the others (a team taking off together)."""
        area, boxes = self.start_area, np.array(self.boxes).reshape(-1, 6)
        xs, ys = np.meshgrid(
            np.arange(area[0] + 0.4, area[2] - 0.35, 0.1), np.arange(area[1] + 0.4, area[3] - 0.35, 0.1)
        )
        cells = np.round(np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, start[2])]), 2)
        clear = np.array(
            [np.min(np.linalg.norm(np.clip(c, boxes[:, :3], boxes[:, 3:]) - c, axis=1)) >= 0.7 for c in cells]
        )
        cells = cells[clear]
        chosen = [np.array(start[:3])]
        for c in cells[np.argsort(np.linalg.norm(cells[:, :2] - chosen[0][:2], axis=1), kind="stable")]:
            if len(chosen) == n:
                break
            if min(np.linalg.norm(c - q) for q in chosen) >= 1.2:
                chosen.append(c)
        return [list(start)] + [[float(v) for v in c] + [start[3]] for c in chosen[1:]]


def _overlap(a, b):
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def main():
    import argparse

    parser = argparse.ArgumentParser(description="Writes a generated world file (fbet's world format).")
    parser.add_argument("seed", type=int)
    parser.add_argument("output", help="world file to write (.yaml)")
    parser.add_argument(
        "--kind", choices=KINDS + LARGE_KINDS, help="default: chosen by the seed among %s" % (KINDS,)
    )
    parser.add_argument(
        "--size-m", type=float, nargs=2, default=[100.0, 100.0], help="x and y of a large kind, m"
    )
    parser.add_argument("--storeys", type=int, default=4, help="of a building")
    args = parser.parse_args()
    world = generate(args.seed, args.kind, args.size_m, args.storeys)
    write(args.output, world)
    print("%s: %s" % (args.output, world["description"]))
