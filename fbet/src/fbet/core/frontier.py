"""Frontier cells (free cells with at least one unknown 26-neighbour), kept up to date from the
map's state changes (the paper's Algorithm 1 and its history queue). numpy in, numpy out.

With an exploration box (bounds), only the cells inside can be frontiers, and only unknown
neighbours inside count: the unknown beyond the box is not to be explored, and the cells in a
wall's or floor's edge outside it cannot be seen from anywhere.

Cells are int64 codes of octomap keys (see grid.codes_of). States: 0 unknown, 1 free, 2 occupied.
"""
import numpy as np
from scipy import ndimage

from fbet.core import grid

UNKNOWN, FREE, OCCUPIED = 0, 1, 2

# Neighbour n of a cell: the offset (dx, dy, dz), x slowest, z fastest, the centre skipped (the
# order of fbet_server's get_neighbors answer).
OFFSETS = np.array(
    [
        (dx, dy, dz)
        for dx in (-1, 0, 1)
        for dy in (-1, 0, 1)
        for dz in (-1, 0, 1)
        if (dx, dy, dz) != (0, 0, 0)
    ],
    dtype=np.int64,
)
CODE_OFFSETS = (OFFSETS[:, 0] << 32) + (OFFSETS[:, 1] << 16) + OFFSETS[:, 2]


def neighbor_codes(codes):
    """M x 26 codes of the neighbours of M cells, in OFFSETS order."""
    return np.asarray(codes, dtype=np.int64)[:, None] + CODE_OFFSETS[None, :]


def neighbor_masks(neighbor_states, inside=None):
    """Per cell, the 26-bit mask of its unknown neighbours (0: not a frontier by its neighbours),
    counting only the neighbours where `inside` (M x 26 bool, None: all) is true; and whether it
    has a free neighbour (the original tool's extra rule, require_free_neighbor)."""
    states = np.asarray(neighbor_states, dtype=np.uint8).reshape(-1, 26)
    unknown = states == UNKNOWN
    if inside is not None:
        unknown &= inside
    masks = (unknown.astype(np.int64) << np.arange(26, dtype=np.int64)).sum(axis=1)
    return masks, np.any(states == FREE, axis=1)


def in_box(codes, resolution, bounds):
    """Which cells have their centre inside bounds [xmin, ymin, zmin, xmax, ymax, zmax] (None: all),
    by key, as fbet_server clips its sphere counts."""
    codes = np.asarray(codes, dtype=np.int64)
    if bounds is None:
        return np.ones(len(codes), dtype=bool)
    lo, hi = box_keys(bounds, resolution)
    keys = keys_from_codes(codes)
    return np.all((keys >= lo) & (keys <= hi), axis=1)


def neighbors_in_box(codes, resolution, bounds):
    """M x 26: which neighbours of M cells have their centre inside bounds (None if no bounds)."""
    if bounds is None:
        return None
    codes = np.asarray(codes, dtype=np.int64)
    inside = np.ones((len(codes), 26), dtype=bool)
    # Only cells within two cells of a face can have a neighbour outside; the others cost nothing.
    b = np.asarray(bounds, dtype=float)
    keys = keys_from_codes(codes)
    near_face = np.any(
        (keys <= grid.keys_of(b[:3], resolution)[0] + 1) | (keys >= grid.keys_of(b[3:], resolution)[0] - 1),
        axis=1,
    )
    if near_face.any():
        inside[near_face] = in_box(neighbor_codes(codes[near_face]).ravel(), resolution, b).reshape(-1, 26)
    return inside


def keys_from_codes(codes):
    codes = np.asarray(codes, dtype=np.int64)
    return np.stack([(codes >> 32) & 0xFFFF, (codes >> 16) & 0xFFFF, codes & 0xFFFF], axis=1)


OUTSIDE = 3  # an unknown cell beyond the bounds: not to be explored, so it makes no frontier
MAX_MAP_CELLS = 50000000


def box_keys(bounds, resolution):
    """Lowest and highest key (inclusive) of the cells whose centre lies inside bounds."""
    b = np.asarray(bounds, dtype=float)
    return (
        np.ceil(b[:3] / resolution - 0.5).astype(np.int64) + grid.KEY_OFFSET,
        np.floor(b[3:] / resolution - 0.5).astype(np.int64) + grid.KEY_OFFSET,
    )


def _border_cells(codes, states, resolution, bounds, sizes, max_cells):
    """The free cells (inside bounds) with an unknown neighbour of a whole known map given as
    leaves, on a dense grid over the free space: one byte per cell, whatever the leaves' sizes.
    Returns (codes, unknown-neighbour masks, has a free neighbour)."""
    codes = np.asarray(codes, dtype=np.int64)
    states = np.asarray(states, dtype=np.uint8)
    sizes = np.ones(len(codes), dtype=np.int64) if sizes is None else np.asarray(sizes, dtype=np.int64)
    none = np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool)
    free = states == FREE
    if not free.any():
        return none
    keys = keys_from_codes(codes)
    # Frontiers lie in free leaves; their neighbours one cell around them.
    lo = keys[free].min(axis=0) - 1
    hi = (keys[free] + sizes[free, None]).max(axis=0) + 1  # exclusive
    inner_lo, inner_hi = lo + 1, hi - 1
    if bounds is not None:
        b_lo, b_hi = box_keys(bounds, resolution)
        inner_lo, inner_hi = np.maximum(inner_lo, b_lo), np.minimum(inner_hi, b_hi + 1)
        if np.any(inner_hi <= inner_lo):
            return none
        lo, hi = np.maximum(lo, inner_lo - 1), np.minimum(hi, inner_hi + 1)
    shape = hi - lo
    if np.prod(shape.astype(float)) > max_cells:
        raise ValueError(
            "the free space spans %d x %d x %d cells, more than %d: set the exploration bounds"
            % (shape[0], shape[1], shape[2], max_cells)
        )
    cells = np.zeros(tuple(shape), dtype=np.uint8)
    grid.paint_leaves(cells, lo, keys, sizes, states)
    a, b = inner_lo - lo, inner_hi - lo  # the cells that may be frontiers: cells[a:b]
    if bounds is not None:
        for axis in range(3):  # the margin layers that lie beyond the bounds
            for layer in ({0} if lo[axis] < b_lo[axis] else set()) | (
                {shape[axis] - 1} if hi[axis] - 1 > b_hi[axis] else set()
            ):
                view = cells.take(layer, axis=axis)
                view[view == UNKNOWN] = OUTSIDE
                index = [slice(None)] * 3
                index[axis] = layer
                cells[tuple(index)] = view
    # Free cells with an unknown cell in their 3 x 3 x 3 block; one whole-box temporary at a time.
    near_unknown = ndimage.maximum_filter(cells == UNKNOWN, size=3, mode="constant", cval=False)
    inner = tuple(slice(a[i], b[i]) for i in range(3))
    border = cells[inner] == FREE
    border &= near_unknown[inner]
    del near_unknown
    idx = np.argwhere(border) + a
    del border
    nb = idx[:, None, :] + OFFSETS[None, :, :]
    masks, has_free = neighbor_masks(cells[nb[..., 0], nb[..., 1], nb[..., 2]])
    return grid.codes_of(idx + lo), masks, has_free


def full_frontiers(
    codes, states, resolution, bounds=None, require_free_neighbor=False, sizes=None, max_cells=MAX_MAP_CELLS
):
    """The frontier cells of a whole known map (every known cell, or leaf with its edge in cells
    in `sizes`, as code and state), recomputed from scratch: the reference the incremental update
    must always equal. Returns {code: unknown-neighbour mask}. ValueError if the free space spans
    more than max_cells cells (a hostile or unbounded map)."""
    border, masks, has_free = _border_cells(codes, states, resolution, bounds, sizes, max_cells)
    keep = has_free if require_free_neighbor else np.ones(len(border), dtype=bool)
    return dict(zip(border[keep].tolist(), masks[keep].tolist()))


class FrontierTracker:
    """The frontier set, updated from each batch of state changes.

    A cell's frontier status depends on its own state and its neighbours' only, so after a batch
    of changes only two kinds of cell need a look: changed cells that are now free (they may have
    become frontiers), and tracked cells next to a changed cell (whose unknown neighbours may
    have become known). Everything else keeps its status, which makes the cost follow the change,
    not the size of the map or of the frontier set.

    The tracked cells are the borders: free cells with an unknown neighbour. Without
    require_free_neighbor they are the frontiers; with it, the frontiers are the borders that
    also have a free neighbour, and a border without one becomes a frontier when a neighbour
    turns free, so borders are tracked even while they are not frontiers.
    """

    def __init__(self, resolution, bounds=None, require_free_neighbor=False, max_cells=MAX_MAP_CELLS):
        self.resolution = resolution
        self.bounds = bounds
        self.require_free_neighbor = require_free_neighbor
        self.max_cells = max_cells
        self.frontiers = {}  # code -> mask of unknown neighbours (bit n: OFFSETS[n])
        self.borders = {} if require_free_neighbor else self.frontiers

    def rebuild(self, codes, states, sizes=None):
        """Replace the set from a whole known map (cells, or leaves with their edges in cells);
        returns the codes that became frontiers, as apply() does: a whole map fetched again (a
        client the server forgot) must not make the old frontiers new ones. ValueError if the map
        is too large."""
        border, masks, has_free = _border_cells(
            codes, states, self.resolution, self.bounds, sizes, self.max_cells
        )
        before = self.frontiers
        self.borders = dict(zip(border.tolist(), masks.tolist()))
        self.frontiers = (
            dict(zip(border[has_free].tolist(), masks[has_free].tolist()))
            if self.require_free_neighbor
            else self.borders
        )
        return np.array([c for c in self.frontiers if c not in before], dtype=np.int64)

    def cells_to_check(self, codes, states):
        """The cells whose neighbours must be fetched for a batch of changes (codes, new states).
        A cell that became unknown (a map that forgets) can make any neighbour a frontier: such a
        batch needs rebuild() from the whole map instead (ValueError)."""
        codes = np.asarray(codes, dtype=np.int64)
        states = np.asarray(states, dtype=np.uint8)
        if np.any(states == UNKNOWN):
            raise ValueError("a cell became unknown: rebuild from the whole map")
        check = [codes[states == FREE]]
        if len(self.borders) and len(codes):
            changed = set(codes.tolist())
            around = np.unique(neighbor_codes(codes)).tolist()
            check.append(
                np.array([c for c in around if c in self.borders and c not in changed], dtype=np.int64)
            )
        cells = np.unique(np.concatenate(check))
        return cells[in_box(cells, self.resolution, self.bounds)]

    def apply(self, codes, states, checked, neighbor_states):
        """Apply a batch of changes, given the neighbour states (26 per cell) of the cells
        cells_to_check() returned. Returns the codes that became frontiers in this batch."""
        codes = np.asarray(codes, dtype=np.int64)
        states = np.asarray(states, dtype=np.uint8)
        checked = np.asarray(checked, dtype=np.int64)
        for c in codes[states != FREE].tolist():
            self.borders.pop(c, None)
            self.frontiers.pop(c, None)
        masks, has_free = neighbor_masks(
            neighbor_states, neighbors_in_box(checked, self.resolution, self.bounds)
        )
        new = []
        for c, m, f in zip(checked.tolist(), masks.tolist(), has_free.tolist()):
            if m and self.require_free_neighbor:
                self.borders[c] = m
            if m and (f or not self.require_free_neighbor):
                if c not in self.frontiers:
                    new.append(c)
                self.frontiers[c] = m
            else:
                self.frontiers.pop(c, None)
                if not m:
                    self.borders.pop(c, None)
        return np.array(new, dtype=np.int64)

    def codes(self):
        return np.fromiter(self.frontiers.keys(), dtype=np.int64, count=len(self.frontiers))
