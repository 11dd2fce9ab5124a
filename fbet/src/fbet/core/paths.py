"""Path lengths through the map's known free space, for the distance term of Eq. (1) (option
path_distance): a straight line ranks a frontier behind a wall as near as one in the same room.
numpy in, numpy out.

The map's cells inside the exploration bounds are kept on a dense grid; a coarse cell (step of
path_resolution_m) may be passed if it holds a free cell and no occupied one. Path lengths are
shortest paths over the passable coarse cells and their 26 neighbours."""
import numpy as np
from scipy.sparse.csgraph import dijkstra

from fbet.core import frontier, grid
from fbet.core.neighbor_graph import neighbor_graph

# The map inside the bounds at one byte a cell: a memory guard (a 100 x 100 x 15 m building at 0.05 m
# is 1.2e9 cells; ~max_map_cells).
MAX_MAP_CELLS = 50000000


class FreeSpace:
    """The map's states inside bounds, and path lengths from a position to points."""

    def __init__(self, resolution, bounds, step_m, max_cells=MAX_MAP_CELLS):
        self.resolution = resolution
        self.lo, hi = frontier.box_keys(bounds, resolution)
        self.inside = (
            hi - self.lo + 1
        )  # the grid's part within bounds; the rest pads it to whole coarse cells
        self.factor = max(1, int(round(step_m / resolution)))
        shape = -(-(hi - self.lo + 1) // self.factor) * self.factor
        if np.prod(shape.astype(float)) > max_cells:
            raise ValueError(
                "the bounds span %d x %d x %d cells, more than %d" % (tuple(shape) + (max_cells,))
            )
        self.cells = np.zeros(tuple(shape), dtype=np.uint8)
        # Per coarse cell, how many of its cells are free and occupied: kept with each change, so
        # that the passable cells cost no pass over the whole grid.
        self.free = np.zeros(tuple(shape // self.factor), dtype=np.int32)
        self.occupied = np.zeros_like(self.free)
        self.step = self.factor * resolution
        # Counts the changes of passability: path lengths depend on nothing else, and most of a
        # map's changes late in a run (cells seen again, a free cell more in a free coarse cell)
        # leave it as it was; with several vehicles the map changes at every update.
        self.revision = 0
        self.field = None  # (revision, start cell, path lengths per coarse cell)

    def paint(self, keys, sizes, states, full):
        """Takes the map's cells (or leaves, sizes in cells): the whole known map if full, else
        the cells whose state changed."""
        if full:
            self.cells[:] = frontier.UNKNOWN
            grid.paint_leaves(self.cells, self.lo, keys, sizes, states)
            blocks = self._blocks(self.cells)
            self.free[:] = (blocks == frontier.FREE).sum(axis=(1, 3, 5))
            self.occupied[:] = (blocks == frontier.OCCUPIED).sum(axis=(1, 3, 5))
        else:
            keys = np.asarray(keys, dtype=np.int64).reshape(-1, 3) - self.lo
            states = np.asarray(states, dtype=np.uint8)
            inside = np.all((keys >= 0) & (keys < self.cells.shape), axis=1)
            # The last state of a cell changed twice in the batch counts.
            _, last = np.unique(grid.codes_of(keys[inside][::-1]), return_index=True)
            keys, states = keys[inside][::-1][last], states[inside][::-1][last]
            cell, coarse = tuple(keys.T), tuple((keys // self.factor).T)
            was = self._passable(coarse)
            old = self.cells[cell]
            for counts, state in ((self.free, frontier.FREE), (self.occupied, frontier.OCCUPIED)):
                np.add.at(counts, coarse, (states == state).astype(np.int32) - (old == state))
            self.cells[cell] = states
            if np.array_equal(was, self._passable(coarse)):
                return
        self.revision += 1

    def distances(self, origin, points):
        """Path lengths (m) from origin to the points, for points in coarse cells that may not
        be passed (next to a wall) through their passable neighbours. A point the path cannot
        reach gets its straight-line distance plus the longest path length reached, so that it
        ranks behind the reachable ones; all straight lines if the origin is nowhere near a
        passable cell."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        line = np.linalg.norm(points - np.asarray(origin, dtype=float), axis=1)
        start = self._coarse(np.asarray(origin, dtype=float).reshape(1, 3))[0]
        if self.field is None or self.field[:2] != (self.revision, tuple(start)):
            self.field = (self.revision, tuple(start), self._field(start))
        field = self.field[2]
        if field is None:
            return line
        c = np.clip(self._coarse(points), 0, np.array(field.shape) - 1)
        d = field[c[:, 0], c[:, 1], c[:, 2]]
        reached = np.isfinite(d)
        far = d[reached].max() if reached.any() else 0.0
        return np.where(reached, d, line + far)

    def _passable(self, coarse):
        """Whether coarse cells (index arrays) may be passed: a free cell in them, no occupied one."""
        return (self.free[coarse] > 0) & (self.occupied[coarse] == 0)

    def _blocks(self, cells):
        s = np.array(cells.shape) // self.factor
        f = self.factor
        return cells.reshape(s[0], f, s[1], f, s[2], f)

    def _coarse(self, points):
        return (grid.keys_of(points, self.resolution) - self.lo) // self.factor

    def _field(self, start):
        """Path lengths from the coarse cell start to every coarse cell (inf: not reached), the
        impassable ones by their best passable neighbour; None if start has none."""
        s = np.array(self.free.shape)
        passable = self._passable(np.s_[:])
        graph, index, _ = neighbor_graph(passable, self.step)
        index, n = index.reshape(passable.shape), graph.shape[0]
        start = np.asarray(start)
        if np.all((start >= 0) & (start < s)) and passable[tuple(start)]:
            seeds, offsets = [index[tuple(start)]], [0.0]
        else:
            near = start + frontier.OFFSETS
            ok = np.all((near >= 0) & (near < s), axis=1)
            near, lengths = near[ok], self.step * np.linalg.norm(frontier.OFFSETS[ok], axis=1)
            free = passable[near[:, 0], near[:, 1], near[:, 2]]
            if not free.any():
                return None
            seeds, offsets = index[near[free, 0], near[free, 1], near[free, 2]], lengths[free]
        lengths = np.full(n, np.inf)
        if n:
            per_seed = dijkstra(graph, directed=False, indices=np.asarray(seeds))
            lengths = np.min(np.atleast_2d(per_seed) + np.asarray(offsets)[:, None], axis=0)
        field = np.full(tuple(s), np.inf)
        field[passable] = lengths
        # Cells next to walls are not passable; a point in one is reached from a neighbour.
        padded = np.pad(field, 1, constant_values=np.inf)
        around = np.full(tuple(s), np.inf)
        for off in frontier.OFFSETS:
            view = padded[
                1 + off[0] : 1 + off[0] + s[0], 1 + off[1] : 1 + off[1] + s[1], 1 + off[2] : 1 + off[2] + s[2]
            ]
            np.minimum(around, view + self.step * np.linalg.norm(off), out=around)
        return np.where(passable, field, around)
