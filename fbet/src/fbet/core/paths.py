"""Path lengths through the map's known free space, for the distance term of Eq. (1) (option
path_distance): a straight line ranks a frontier behind a wall as near as one in the same room.
numpy in, numpy out.

The map's cells (inside the exploration bounds, if any) are kept in the coarse cells of
path_resolution_m that hold a known cell; a coarse cell may be passed if it holds a free cell and no
occupied one. Path lengths are shortest paths over the passable coarse cells and their 26
neighbours."""
import numpy as np
from scipy.sparse.csgraph import dijkstra

from fbet.core import frontier, grid
from fbet.core.neighbor_graph import code_graph


# The map cells kept, one byte each (1 GiB): a memory guard no real map reaches at the default
# path_resolution_m (a 100 x 100 x 10 m building fully known at 0.05 m is 0.8e9).
MAX_CELLS = 1 << 30


class FreeSpace:
    """The map's states in coarse cells of step_m (inside bounds, or everywhere with bounds None),
    and path lengths from a position to points. Only coarse cells that hold a known cell are
    kept (their cells one byte each), so memory follows the known space, not a box around it."""

    def __init__(self, resolution, bounds, step_m):
        self.resolution = resolution
        self.factor = f = max(1, int(round(step_m / resolution)))
        self.step = f * resolution
        if bounds is None:
            self.lo, self.shape = np.zeros(3, np.int64), None
        else:
            # Coarse cells from the bounds' lowest cell, whole ones: the last may reach past them.
            self.lo, hi = frontier.box_keys(bounds, resolution)
            self.shape = -(-(hi - self.lo + 1) // f)
            self.inside = hi - self.lo + 1  # the cells within bounds, from lo (for visibility)
        self.codes = np.zeros(0, np.int64)  # the coarse cells kept, ascending (C order)
        self.rows = np.zeros(0, np.int64)  # each one's row in cells
        self.cells = np.zeros((0, f**3), np.uint8)  # per row, its cells' states (C order); spare rows
        self.free = np.zeros(0, np.int32)  # per row, its free and occupied cells
        self.occupied = np.zeros(0, np.int32)
        # Counts the changes of passability: path lengths depend on nothing else, and most of a
        # map's changes late in a run (cells seen again, a free cell more in a free coarse cell)
        # leave it as it was; with several vehicles the map changes at every update.
        self.revision = 0
        self.field = None  # (revision, start cell, passable codes, path lengths)

    def paint(self, keys, sizes, states, full):
        """Takes the map's cells (or leaves, sizes in cells): the whole known map if full, else
        the cells whose state changed."""
        f = self.factor
        if full:
            self._paint_all(keys, sizes, states)
            self.revision += 1
            return
        keys = np.asarray(keys, dtype=np.int64).reshape(-1, 3) - self.lo
        states = np.asarray(states, dtype=np.uint8)
        limit = self._limit()
        inside = np.all((keys >= 0) & (keys < limit), axis=1)
        # The last state of a cell changed twice in the batch counts.
        _, last = np.unique(grid.codes_of(keys[inside][::-1]), return_index=True)
        keys, states = keys[inside][::-1][last], states[inside][::-1][last]
        coarse = grid.codes_of(keys // f)
        was = self._passable(self._find(coarse))
        self._write(keys, states)
        if not np.array_equal(was, self._passable(self._find(coarse))):
            self.revision += 1

    def _paint_all(self, keys, sizes, states):
        """A whole known map: a leaf that covers whole coarse cells fills them at once (most of
        a large map's volume), the others are written cell by cell. ValueError beyond
        MAX_CELLS (a hostile map)."""
        f = self.factor
        keys = np.asarray(keys, dtype=np.int64).reshape(-1, 3) - self.lo
        sizes, states = np.asarray(sizes, dtype=np.int64), np.asarray(states, dtype=np.uint8)
        a, b = np.maximum(keys, 0), np.minimum(keys + sizes[:, None], self._limit())
        keep = np.all(b > a, axis=1)
        a, b, states = a[keep], b[keep], states[keep]
        whole = np.all((a % f == 0) & (b % f == 0), axis=1)
        filled = _coarse_cells_of(a[whole] // f, b[whole] // f, states[whole])
        parts = list(_cells_of(a[~whole], b[~whole], states[~whole]))
        cell_keys = np.concatenate([k for k, _ in parts]) if parts else np.zeros((0, 3), np.int64)
        cell_states = np.concatenate([v for _, v in parts]) if parts else np.zeros(0, np.uint8)
        cell_coarse = grid.codes_of(cell_keys // f)
        self.codes = np.unique(np.concatenate([filled[0], cell_coarse]))
        if len(self.codes) * f**3 > MAX_CELLS:
            raise ValueError(
                "path lengths: the known space spans %d coarse cells of %d^3 map cells, more than %d "
                "cells: set the exploration bounds" % (len(self.codes), f, MAX_CELLS)
            )
        self.rows = np.arange(len(self.codes))
        self.cells = np.zeros((len(self.codes), f**3), np.uint8)
        self.cells[np.searchsorted(self.codes, filled[0])] = filled[1][:, None]
        self.cells[np.searchsorted(self.codes, cell_coarse), _local(cell_keys, f)] = cell_states
        self.free = np.count_nonzero(self.cells == frontier.FREE, axis=1).astype(np.int32)
        self.occupied = np.count_nonzero(self.cells == frontier.OCCUPIED, axis=1).astype(np.int32)

    def states_at(self, keys):
        """The states of cells (keys from lo), unknown where nothing is kept."""
        keys = np.asarray(keys, dtype=np.int64).reshape(-1, 3)
        at = self._find(grid.codes_of(keys // self.factor))
        out = np.full(len(keys), frontier.UNKNOWN, np.uint8)
        ok = at >= 0
        out[ok] = self.cells[at[ok], _local(keys[ok], self.factor)]
        return out

    def _limit(self):
        return np.full(3, 1 << 16) if self.shape is None else self.shape * self.factor

    def _find(self, coarse_codes):
        """Rows of coarse cells (-1: not kept)."""
        i = np.minimum(np.searchsorted(self.codes, coarse_codes), max(len(self.codes) - 1, 0))
        found = (len(self.codes) > 0) & (self.codes[i] == coarse_codes) if len(self.codes) else False
        return np.where(found, self.rows[i] if len(self.rows) else -1, -1)

    def _write(self, keys, values):
        """Cells (keys from lo, each once) take values; their free and occupied counts follow."""
        f = self.factor
        coarse = grid.codes_of(keys // f)
        at = self._find(coarse)
        new = np.unique(coarse[at < 0])
        if len(new):
            first = len(self.codes)  # rows in use
            if first + len(new) > len(self.cells):  # room for twice as many: growth costs O(1) a row
                grow = max(first + len(new), 2 * len(self.cells)) - len(self.cells)
                self.cells = np.concatenate([self.cells, np.zeros((grow, f**3), np.uint8)])
                self.free = np.concatenate([self.free, np.zeros(grow, np.int32)])
                self.occupied = np.concatenate([self.occupied, np.zeros(grow, np.int32)])
            where = np.searchsorted(self.codes, new)
            self.codes = np.insert(self.codes, where, new)
            self.rows = np.insert(self.rows, where, np.arange(first, first + len(new)))
            at = self._find(coarse)
        local = _local(keys, f)
        old = self.cells[at, local]
        for counts, state in ((self.free, frontier.FREE), (self.occupied, frontier.OCCUPIED)):
            np.add.at(counts, at, (values == state).astype(np.int32) - (old == state))
        self.cells[at, local] = values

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
            self.field = (self.revision, tuple(start)) + self._field(start)
        nodes, lengths = self.field[2:]
        if lengths is None:
            return line
        c = self._coarse(points)
        if self.shape is not None:
            c = np.clip(c, 0, self.shape - 1)
        codes = grid.codes_of(c)
        d = self._length_at(nodes, lengths, codes)
        # Cells next to walls are not passable; a point in one is reached from a neighbour.
        around = np.full(len(codes), np.inf)
        for off in frontier.OFFSETS:
            near = self._length_at(nodes, lengths, grid.codes_of(c + off))
            np.minimum(around, near + self.step * np.linalg.norm(off), out=around)
        i = np.minimum(np.searchsorted(nodes, codes), max(len(nodes) - 1, 0))
        passable = nodes[i] == codes if len(nodes) else np.zeros(len(codes), dtype=bool)
        d = np.where(passable, d, around)
        reached = np.isfinite(d)
        far = d[reached].max() if reached.any() else 0.0
        return np.where(reached, d, line + far)

    def _passable(self, rows):
        """Whether coarse cells (rows, -1: not kept) may be passed: a free cell, no occupied one."""
        rows = np.asarray(rows)
        ok = rows >= 0
        out = np.zeros(rows.shape, dtype=bool)
        out[ok] = (self.free[rows[ok]] > 0) & (self.occupied[rows[ok]] == 0)
        return out

    def _coarse(self, points):
        return (grid.keys_of(points, self.resolution) - self.lo) // self.factor

    @staticmethod
    def _length_at(nodes, lengths, codes):
        i = np.minimum(np.searchsorted(nodes, codes), max(len(nodes) - 1, 0))
        found = (nodes[i] == codes) if len(nodes) else np.zeros(len(codes), dtype=bool)
        return np.where(found, lengths[i] if len(nodes) else np.inf, np.inf)

    def _field(self, start):
        """(codes of the passable coarse cells, ascending; their path lengths from the coarse cell
        start, inf where not reached), or (codes, None) if start has no passable cell near."""
        nodes = self.codes[self._passable(self.rows)]
        n = len(nodes)
        start_code = grid.codes_of(np.asarray(start)[None])[0]
        at = np.searchsorted(nodes, start_code)
        if at < n and nodes[at] == start_code:
            seeds, offsets = [at], [0.0]
        else:
            near = grid.codes_of(np.asarray(start)[None] + frontier.OFFSETS)
            i = np.minimum(np.searchsorted(nodes, near), max(n - 1, 0))
            ok = (nodes[i] == near) if n else np.zeros(26, dtype=bool)
            if not ok.any():
                return nodes, None
            seeds, offsets = i[ok], self.step * np.linalg.norm(frontier.OFFSETS[ok], axis=1)
        per_seed = dijkstra(code_graph(nodes, self.step), directed=False, indices=np.asarray(seeds))
        return nodes, np.min(np.atleast_2d(per_seed) + np.asarray(offsets)[:, None], axis=0)


def _local(keys, f):
    """Index of each cell within its coarse cell (C order)."""
    r = keys % f
    return (r[:, 0] * f + r[:, 1]) * f + r[:, 2]


def _coarse_cells_of(lo, hi, states):
    """The coarse cells [lo, hi) of leaves that cover whole ones, as (codes, states)."""
    codes, values = [np.zeros(0, np.int64)], [np.zeros(0, np.uint8)]
    one = np.all(hi - lo == 1, axis=1)
    codes.append(grid.codes_of(lo[one]))
    values.append(states[one])
    for i in np.flatnonzero(~one):
        axes = [np.arange(lo[i, d], hi[i, d]) for d in range(3)]
        cells = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        codes.append(grid.codes_of(cells))
        values.append(np.full(len(cells), states[i], np.uint8))
    return np.concatenate(codes), np.concatenate(values)


def _cells_of(a, b, states):
    """The cells of boxes [a, b) (leaves clipped), as (keys, states), the single cells at once."""
    one = np.all(b - a == 1, axis=1)
    if one.any():
        yield a[one], states[one]
    for size in np.unique((b - a)[~one], axis=0):  # leaves of one shape at once
        group = np.flatnonzero(~one & np.all(b - a == size, axis=1))
        axes = [np.arange(n) for n in size]
        offsets = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        yield (a[group][:, None, :] + offsets[None, :, :]).reshape(-1, 3), np.repeat(
            states[group], len(offsets)
        )
