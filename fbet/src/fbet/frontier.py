"""Frontier cells (free cells with at least one unknown 26-neighbour), kept up to date from the
map's state changes (the paper's Algorithm 1 and its history queue). numpy in, numpy out.

With an exploration box (bounds), only the cells inside can be frontiers, and only unknown
neighbours inside count: the unknown beyond the box is not to be explored, and the cells in a
wall's or floor's edge outside it cannot be seen from anywhere.

Cells are int64 codes of octomap keys (see grid.codes_of). States: 0 unknown, 1 free, 2 occupied.
"""
import numpy as np

from fbet import grid

UNKNOWN, FREE, OCCUPIED = 0, 1, 2

# Neighbour n of a cell: the offset (dx, dy, dz), x slowest, z fastest, the centre skipped (the
# order of fbet_server's get_neighbors answer).
OFFSETS = np.array([(dx, dy, dz) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
                    if (dx, dy, dz) != (0, 0, 0)], dtype=np.int64)
CODE_OFFSETS = (OFFSETS[:, 0] << 32) + (OFFSETS[:, 1] << 16) + OFFSETS[:, 2]


def neighbor_codes(codes):
    """M x 26 codes of the neighbours of M cells, in OFFSETS order."""
    return np.asarray(codes, dtype=np.int64)[:, None] + CODE_OFFSETS[None, :]


def unknown_masks(neighbor_states, require_free_neighbor=False, inside=None):
    """Per cell, the 26-bit mask of its unknown neighbours (0: not a frontier by its neighbours),
    counting only the neighbours where `inside` (M x 26 bool, None: all) is true. With
    require_free_neighbor, a cell also needs a free neighbour (the original tool's rule)."""
    states = np.asarray(neighbor_states, dtype=np.uint8).reshape(-1, 26)
    unknown = states == UNKNOWN
    if inside is not None:
        unknown &= inside
    masks = (unknown.astype(np.int64) << np.arange(26, dtype=np.int64)).sum(axis=1)
    if require_free_neighbor:
        masks[~np.any(states == FREE, axis=1)] = 0
    return masks


def in_box(codes, resolution, bounds):
    """Which cells have their centre inside bounds [xmin, ymin, zmin, xmax, ymax, zmax] (None: all)."""
    codes = np.asarray(codes, dtype=np.int64)
    if bounds is None:
        return np.ones(len(codes), dtype=bool)
    c = grid.centers_of(keys_from_codes(codes), resolution)
    b = np.asarray(bounds, dtype=float)
    return np.all((c >= b[:3]) & (c <= b[3:]), axis=1)


def neighbors_in_box(codes, resolution, bounds):
    """M x 26: which neighbours of M cells have their centre inside bounds (None if no bounds)."""
    if bounds is None:
        return None
    codes = np.asarray(codes, dtype=np.int64)
    inside = np.ones((len(codes), 26), dtype=bool)
    # Only cells within two cells of a face can have a neighbour outside; the others cost nothing.
    b = np.asarray(bounds, dtype=float)
    keys = keys_from_codes(codes)
    near_face = np.any((keys <= grid.keys_of(b[:3], resolution)[0] + 1) |
                       (keys >= grid.keys_of(b[3:], resolution)[0] - 1), axis=1)
    if near_face.any():
        inside[near_face] = in_box(neighbor_codes(codes[near_face]).ravel(), resolution, b).reshape(-1, 26)
    return inside


def keys_from_codes(codes):
    codes = np.asarray(codes, dtype=np.int64)
    return np.stack([(codes >> 32) & 0xFFFF, (codes >> 16) & 0xFFFF, codes & 0xFFFF], axis=1)


def full_frontiers(codes, states, resolution, bounds=None, require_free_neighbor=False):
    """The frontier cells of a whole known map (every known cell's code and state), recomputed
    from scratch: the reference the incremental update must always equal. Returns
    {code: unknown-neighbour mask}."""
    codes = np.asarray(codes, dtype=np.int64)
    states = np.asarray(states, dtype=np.uint8)
    order = np.argsort(codes)
    codes, states = codes[order], states[order]
    free = codes[(states == FREE) & in_box(codes, resolution, bounds)]
    if len(free) == 0 or len(codes) == 0:
        return {}
    nb = neighbor_codes(free)
    idx = np.clip(np.searchsorted(codes, nb), 0, len(codes) - 1)
    nb_states = np.where(codes[idx] == nb, states[idx], UNKNOWN)
    masks = unknown_masks(nb_states, require_free_neighbor, neighbors_in_box(free, resolution, bounds))
    keep = masks != 0
    return dict(zip(free[keep].tolist(), masks[keep].tolist()))


class FrontierTracker:
    """The frontier set, updated from each batch of state changes.

    A cell's frontier status depends on its own state and its neighbours' only, so after a batch
    of changes only two kinds of cell need a look: changed cells that are now free (they may have
    become frontiers), and frontier cells next to a changed cell (the history cells whose unknown
    neighbours may have become known). Everything else keeps its status, which makes the cost
    follow the change, not the size of the map or of the frontier set.
    """

    def __init__(self, resolution, bounds=None, require_free_neighbor=False):
        self.resolution = resolution
        self.bounds = bounds
        self.require_free_neighbor = require_free_neighbor
        self.frontiers = {}  # code -> mask of unknown neighbours (bit n: OFFSETS[n])

    def rebuild(self, codes, states):
        """Replace the set from a whole known map; returns the codes that are frontiers now."""
        self.frontiers = full_frontiers(codes, states, self.resolution, self.bounds, self.require_free_neighbor)
        return np.fromiter(self.frontiers.keys(), dtype=np.int64, count=len(self.frontiers))

    def cells_to_check(self, codes, states):
        """The cells whose neighbours must be fetched for a batch of changes (codes, new states).
        A cell that became unknown (a map that forgets) can make any neighbour a frontier: such a
        batch needs rebuild() from the whole map instead (ValueError)."""
        codes = np.asarray(codes, dtype=np.int64)
        states = np.asarray(states, dtype=np.uint8)
        if np.any(states == UNKNOWN):
            raise ValueError("a cell became unknown: rebuild from the whole map")
        check = [codes[states == FREE]]
        if len(self.frontiers) and len(codes):
            changed = set(codes.tolist())
            around = np.unique(neighbor_codes(codes)).tolist()
            check.append(np.array([c for c in around if c in self.frontiers and c not in changed], dtype=np.int64))
        cells = np.unique(np.concatenate(check))
        return cells[in_box(cells, self.resolution, self.bounds)]

    def apply(self, codes, states, checked, neighbor_states):
        """Apply a batch of changes, given the neighbour states (26 per cell) of the cells
        cells_to_check() returned. Returns the codes that became frontiers in this batch."""
        codes = np.asarray(codes, dtype=np.int64)
        states = np.asarray(states, dtype=np.uint8)
        checked = np.asarray(checked, dtype=np.int64)
        for c in codes[states != FREE].tolist():
            self.frontiers.pop(c, None)
        masks = unknown_masks(neighbor_states, self.require_free_neighbor,
                              neighbors_in_box(checked, self.resolution, self.bounds))
        new = []
        for c, m in zip(checked.tolist(), masks.tolist()):
            if m:
                if c not in self.frontiers:
                    new.append(c)
                self.frontiers[c] = m
            else:
                self.frontiers.pop(c, None)
        return np.array(new, dtype=np.int64)

    def codes(self):
        return np.fromiter(self.frontiers.keys(), dtype=np.int64, count=len(self.frontiers))
