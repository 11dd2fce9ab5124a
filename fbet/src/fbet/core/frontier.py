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
# A rebuild works on blocks of BLOCK^3 cells, and paints only the blocks at the known space's
# surface (where a frontier can be) and their neighbours: its cost follows the known space's
# blocks and surface, not the volume of its bounding box.
BLOCK = 16
_BLOCK_KEYS = (1 << 16) // BLOCK
# Memory guards that no real map reaches (a 300 x 300 x 30 m yard at 0.05 m covers 5.3 M blocks):
# the blocks the known space covers, and the cells painted (one byte each).
MAX_BLOCKS = 1 << 24
MAX_PAINTED_CELLS = 1 << 30
_CHUNK_BLOCKS = 1024  # surface blocks examined at once (their 18^3 neighbourhoods: 6 MB)


def box_keys(bounds, resolution):
    """Lowest and highest key (inclusive) of the cells whose centre lies inside bounds."""
    b = np.asarray(bounds, dtype=float)
    return (
        np.ceil(b[:3] / resolution - 0.5).astype(np.int64) + grid.KEY_OFFSET,
        np.floor(b[3:] / resolution - 0.5).astype(np.int64) + grid.KEY_OFFSET,
    )


def _block_codes(block_keys):
    return (block_keys[:, 0] << 24) | (block_keys[:, 1] << 12) | block_keys[:, 2]


def _find(sorted_codes, codes):
    """Index of each code in sorted_codes, -1 where it is not there."""
    i = np.searchsorted(sorted_codes, codes)
    i = np.minimum(i, len(sorted_codes) - 1)
    return np.where((len(sorted_codes) > 0) & (sorted_codes[i] == codes), i, -1)


def _filled_blocks(keys, sizes, states, clip_lo, clip_hi):
    """The blocks filled by leaves of BLOCK cells or more, within block keys [clip_lo, clip_hi]:
    (block codes, states). ValueError beyond MAX_BLOCKS (a hostile or unbounded map)."""
    lo, hi = keys // BLOCK, (keys + sizes[:, None]) // BLOCK  # hi exclusive
    lo, hi = np.maximum(lo, clip_lo), np.minimum(hi, clip_hi + 1)
    count = np.prod(np.maximum(hi - lo, 0).astype(float), axis=1)
    if count.sum() > MAX_BLOCKS:
        raise ValueError(
            "the known space covers more than %d blocks of %d^3 cells: set the exploration bounds"
            % (MAX_BLOCKS, BLOCK)
        )
    codes, values = [np.zeros(0, np.int64)], [np.zeros(0, np.uint8)]
    whole = np.all((lo == keys // BLOCK) & (hi == (keys + sizes[:, None]) // BLOCK), axis=1)
    for size in np.unique(sizes[whole]):  # leaves within the clip: all of a size at once
        group = np.flatnonzero(whole & (sizes == size))
        span = np.arange(size // BLOCK)
        offsets = np.stack(np.meshgrid(span, span, span, indexing="ij"), axis=-1).reshape(-1, 3)
        codes.append(_block_codes((lo[group][:, None, :] + offsets[None, :, :]).reshape(-1, 3)))
        values.append(np.repeat(states[group], len(offsets)))
    for i in np.flatnonzero(~whole & (count > 0)):  # the few leaves the clip cuts
        axes = [np.arange(lo[i, a], hi[i, a]) for a in range(3)]
        block_keys = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        codes.append(_block_codes(block_keys))
        values.append(np.full(len(block_keys), states[i], np.uint8))
    return np.concatenate(codes), np.concatenate(values)


def _paint_blocks(cells, block_codes, keys, leaf_blocks, sizes, states, filled):
    """Paints the leaves smaller than a block (their blocks' codes leaf_blocks) into cells[i]
    (block block_codes[i]), and fills the blocks a larger leaf fills (filled: codes, states)."""
    index = _find(block_codes, leaf_blocks)
    flat = cells.reshape(-1)
    # Each cell's place in cells, as one number: its block's, then within the block.
    local = keys % BLOCK
    place = index * BLOCK**3 + (local[:, 0] * BLOCK + local[:, 1]) * BLOCK + local[:, 2]
    for size in np.unique(sizes):
        group = np.flatnonzero((sizes == size) & (index >= 0))
        span = np.arange(size)
        offsets = np.stack(np.meshgrid(span, span, span, indexing="ij"), axis=-1).reshape(-1, 3)
        shift = offsets @ np.array([BLOCK * BLOCK, BLOCK, 1])
        for chunk in np.array_split(group, max(1, len(group) * size**3 // 1000000)):
            flat[(place[chunk][:, None] + shift[None, :]).reshape(-1)] = np.repeat(states[chunk], size**3)
    at = _find(block_codes, filled[0])
    cells[at[at >= 0]] = filled[1][at >= 0, None, None, None]


def _neighbourhoods(cells, block_codes, core_keys):
    """The 18^3 cells around each core block (its cells and one of each neighbour's), unknown
    where no known leaf lies."""
    out = np.full((len(core_keys), BLOCK + 2, BLOCK + 2, BLOCK + 2), UNKNOWN, dtype=np.uint8)
    parts = {-1: (slice(BLOCK - 1, BLOCK), slice(0, 1)), 0: (slice(0, BLOCK), slice(1, BLOCK + 1))}
    parts[1] = (slice(0, 1), slice(BLOCK + 1, BLOCK + 2))
    for d in OFFSETS.tolist() + [[0, 0, 0]]:
        n = core_keys + d
        ok = np.all((n >= 0) & (n < _BLOCK_KEYS), axis=1)
        at = np.full(len(n), -1)
        at[ok] = _find(block_codes, _block_codes(n[ok]))
        has = np.flatnonzero(at >= 0)
        src = tuple(parts[v][0] for v in d)
        dst = tuple(parts[v][1] for v in d)
        out[(has,) + dst] = cells[(at[has],) + src]
    return out


def _border_cells(codes, states, resolution, bounds, sizes):
    """The free cells (inside bounds) with an unknown neighbour of a whole known map given as
    leaves. Returns (codes ascending, unknown-neighbour masks, has a free neighbour)."""
    codes = np.asarray(codes, dtype=np.int64)
    states = np.asarray(states, dtype=np.uint8)
    sizes = np.ones(len(codes), dtype=np.int64) if sizes is None else np.asarray(sizes, dtype=np.int64)
    none = np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool)
    box = None if bounds is None else box_keys(bounds, resolution)
    if not np.any(states == FREE) or (box is not None and np.any(box[1] < box[0])):
        return none
    keys = keys_from_codes(codes)
    small = sizes < BLOCK
    small_codes = _block_codes(keys[small] // BLOCK)
    blocks = _surface_blocks(keys, sizes, states, small, small_codes, box)
    if blocks is None:
        return none
    block_codes, block_keys, core, filled = blocks
    # The blocks painted: the core blocks and their neighbours.
    near = np.unique(_block_codes((block_keys[core][:, None, :] + OFFSETS[None, :, :]).reshape(-1, 3)))
    painted = np.union1d(block_codes[core], near[_find(block_codes, near) >= 0])
    if len(painted) * BLOCK**3 > MAX_PAINTED_CELLS:
        raise ValueError(
            "the known space's surface spans %d blocks of %d^3 cells, more than %d cells: set the "
            "exploration bounds" % (len(painted), BLOCK, MAX_PAINTED_CELLS)
        )
    cells = np.zeros((len(painted), BLOCK, BLOCK, BLOCK), dtype=np.uint8)
    _paint_blocks(cells, painted, keys[small], small_codes, sizes[small], states[small], filled)
    out = [
        _borders_in(cells, painted, block_keys[chunk], box)
        for chunk in np.array_split(core, max(1, len(core) // _CHUNK_BLOCKS))
    ]
    border_codes, masks, has_free_nb = (np.concatenate(v) for v in zip(*out))
    order = np.argsort(border_codes)
    return border_codes[order], masks[order], has_free_nb[order]


def _surface_blocks(keys, sizes, states, small, small_codes, box):
    """The blocks the known leaves touch (codes ascending, keys), the indices of the core ones
    (with a free cell, and not full or beside a block not full: the only ones that can hold a
    frontier) and the blocks larger leaves fill; None without a core block."""
    clip_lo, clip_hi = np.zeros(3, np.int64), np.full(3, _BLOCK_KEYS - 1)
    if box is not None:
        clip_lo, clip_hi = np.maximum(box[0] // BLOCK - 1, 0), np.minimum(
            box[1] // BLOCK + 1, _BLOCK_KEYS - 1
        )
    filled = _filled_blocks(keys[~small], sizes[~small], states[~small], clip_lo, clip_hi)
    # Per block: the cells the known leaves cover, and whether one of them is free.
    small_blocks = keys[small] // BLOCK
    inside = np.all((small_blocks >= clip_lo) & (small_blocks <= clip_hi), axis=1)
    block_codes, inverse = np.unique(np.concatenate([small_codes[inside], filled[0]]), return_inverse=True)
    known = np.bincount(
        inverse,
        np.concatenate([sizes[small][inside] ** 3, np.full(len(filled[0]), BLOCK**3)]),
        len(block_codes),
    )
    free = np.concatenate([states[small][inside], filled[1]]) == FREE
    has_free = np.bincount(inverse, free, len(block_codes)) > 0
    full = known >= BLOCK**3
    block_keys = np.stack([block_codes >> 24, (block_codes >> 12) & 0xFFF, block_codes & 0xFFF], axis=1)
    core = has_free & ~full
    candidates = np.flatnonzero(has_free & full)
    for d in OFFSETS:
        if not len(candidates):
            break
        at = _find(block_codes, _block_codes(block_keys[candidates] + d))
        open_side = at < 0
        open_side[~open_side] = ~full[at[~open_side]]
        core[candidates[open_side]] = True
        candidates = candidates[~open_side]
    if box is not None:
        core &= np.all((block_keys >= box[0] // BLOCK) & (block_keys <= box[1] // BLOCK), axis=1)
    core = np.flatnonzero(core)
    return (block_codes, block_keys, core, filled) if core.size else None


def _borders_in(cells, painted, core_keys, box):
    """(codes, unknown-neighbour masks, has a free neighbour) of the border cells of core blocks."""
    origin = core_keys * BLOCK
    hood = _neighbourhoods(cells, painted, core_keys)
    candidate = np.ones((len(core_keys), BLOCK, BLOCK, BLOCK), dtype=bool)
    if box is not None:
        # Unknown cells beyond the bounds are not to be explored; cells beyond them are no frontiers.
        k = origin[:, :, None] - 1 + np.arange(BLOCK + 2)[None, None, :]
        ok = (k >= box[0][None, :, None]) & (k <= box[1][None, :, None])
        within = ok[:, 0, :, None, None] & ok[:, 1, None, :, None] & ok[:, 2, None, None, :]
        hood[(hood == UNKNOWN) & ~within] = OUTSIDE
        candidate = within[:, 1:-1, 1:-1, 1:-1]
    inner = (slice(None), slice(1, -1), slice(1, -1), slice(1, -1))
    near_unknown = ndimage.maximum_filter(hood == UNKNOWN, size=(1, 3, 3, 3), mode="constant")
    idx = np.argwhere((hood[inner] == FREE) & near_unknown[inner] & candidate)
    nb = idx[:, None, 1:] + 1 + OFFSETS[None, :, :]
    masks, has_free_nb = neighbor_masks(hood[idx[:, :1], nb[..., 0], nb[..., 1], nb[..., 2]])
    return grid.codes_of(origin[idx[:, 0]] + idx[:, 1:]), masks, has_free_nb


def full_frontiers(codes, states, resolution, bounds=None, require_free_neighbor=False, sizes=None):
    """The frontier cells of a whole known map (every known cell, or leaf with its edge in cells
    in `sizes`, as code and state), recomputed from scratch: the reference the incremental update
    must always equal. Returns {code: unknown-neighbour mask}. ValueError if the map passes the
    memory guards (MAX_BLOCKS, MAX_PAINTED_CELLS: a hostile map)."""
    border, masks, has_free = _border_cells(codes, states, resolution, bounds, sizes)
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

    def __init__(self, resolution, bounds=None, require_free_neighbor=False):
        self.resolution = resolution
        self.bounds = bounds
        self.require_free_neighbor = require_free_neighbor
        self.frontiers = {}  # code -> mask of unknown neighbours (bit n: OFFSETS[n])
        self.borders = {} if require_free_neighbor else self.frontiers

    def rebuild(self, codes, states, sizes=None):
        """Replace the set from a whole known map (cells, or leaves with their edges in cells);
        returns the codes that became frontiers, as apply() does: a whole map fetched again (a
        client the server forgot) must not make the old frontiers new ones. ValueError if the map
        is too large."""
        border, masks, has_free = _border_cells(codes, states, self.resolution, self.bounds, sizes)
        before = self.frontiers
        self.borders = dict(zip(border.tolist(), masks.tolist()))
        self.frontiers = (
            dict(zip(border[has_free].tolist(), masks[has_free].tolist()))
            if self.require_free_neighbor
            else self.borders
        )
        if not before:  # a first rebuild (a restarted node): every frontier is new
            return border[has_free] if self.require_free_neighbor else border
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
