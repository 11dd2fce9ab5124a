"""Eq. (1)'s counts with only the unknown cells that can be seen from the candidate (option
visible_gain): the inside of a cabinet or of a wall stays unknown for ever, and counted as unknown
it draws the MAV to every frontier next to it. numpy in, numpy out.

A cell of the sphere is seen from its centre if the cell one step back towards the centre along
the line is seen and not occupied: one lookup per cell, in rings of equal depth, instead of a ray
per cell. Unknown cells do not hide what lies behind them (they may be free)."""
import numpy as np

from fbet.core import frontier

MAX_RADIUS_CELLS = 64  # the paper's 4 m at 0.0625 m; 1.1 million cells
_BATCH_CELLS = 1 << 19  # sphere cells looked up at a time: bounded memory for many candidates


class Sphere:
    """The cells within radius_cells of a centre cell (centre to centre), each with the cell one
    step back towards the centre, in rings: a cell's parent is in an earlier ring."""

    def __init__(self, radius_cells):
        if not 0.0 <= radius_cells <= MAX_RADIUS_CELLS:
            raise ValueError("a sphere of %g cells' radius; at most %d" % (radius_cells, MAX_RADIUS_CELLS))
        r = int(np.floor(radius_cells))
        g = np.mgrid[-r : r + 1, -r : r + 1, -r : r + 1].reshape(3, -1).T
        d = np.linalg.norm(g, axis=1)
        order = np.argsort(d, kind="stable")
        order = order[d[order] <= radius_cells]
        self.offsets, d = g[order], d[order]
        # One cell length back along the line; rounding leaves it strictly nearer the centre.
        back = np.rint(self.offsets * (np.maximum(d - 1.0, 0.0) / np.maximum(d, 1.0))[:, None]).astype(
            np.int64
        )
        index = np.zeros((2 * r + 1,) * 3, dtype=np.int64)
        index[tuple((self.offsets + r).T)] = np.arange(len(d))
        self.parent = index[tuple((back + r).T)]
        depth, at = np.zeros(len(d), dtype=np.int64), self.parent.copy()
        depth[1:] = 1
        while np.any(at):
            depth += at != 0
            at = self.parent[at]
        self.rings = [np.flatnonzero(depth == k) for k in range(1, int(depth.max(initial=0)) + 1)]
        self.batch = max(1, _BATCH_CELLS // len(d))


def visible_counts(cells, inside, keys, sphere):
    """(unknown cells seen from each centre, cells of its sphere inside the box): cells a dense
    grid of states or a function from cell indices (n x 3) to their states, inside the shape of
    its part within the exploration bounds (its cells from index 0), keys (k, 3) the centres'
    indices in it. Cells outside the box are neither counted nor seen through."""
    keys = np.asarray(keys, dtype=np.int64).reshape(-1, 3)
    if len(keys) > sphere.batch:  # a rebuilt map may have hundreds of candidates
        parts = [
            visible_counts(cells, inside, keys[i : i + sphere.batch], sphere)
            for i in range(0, len(keys), sphere.batch)
        ]
        return np.concatenate([u for u, _ in parts]), np.concatenate([t for _, t in parts])
    at = keys[:, None, :] + sphere.offsets[None, :, :]
    ok = np.all((at >= 0) & (at < np.asarray(inside)), axis=2)
    states = np.full(ok.shape, frontier.OCCUPIED, dtype=np.uint8)
    states[ok] = cells(at[ok]) if callable(cells) else cells[tuple(at[ok].T)]
    clear = states != frontier.OCCUPIED
    seen = np.zeros(ok.shape, dtype=bool)
    seen[:, 0] = True
    for ring in sphere.rings:
        parent = sphere.parent[ring]
        seen[:, ring] = seen[:, parent] & clear[:, parent]
    unknown = np.sum(seen & ok & (states == frontier.UNKNOWN), axis=1)
    return unknown, np.sum(ok, axis=1)
