"""Frontier clustering (the paper's Algorithm 2): connected components over 26-neighbours, each
represented by its geometric central cell. numpy in, numpy out."""
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from fbet.core import frontier, grid

# Half of the 26 offsets: each undirected adjacency is found once.
_FORWARD = frontier.CODE_OFFSETS[13:]


def clusters(codes):
    """Labels (0..k-1) of the 26-connected components of the cells; the same partition a
    depth-first search finds, computed as graph components so that it costs O(n log n) in numpy."""
    codes = np.asarray(codes, dtype=np.int64)
    n = len(codes)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    order = np.argsort(codes)
    sorted_codes = codes[order]
    rows, cols = [], []
    for off in _FORWARD:
        target = sorted_codes + off
        idx = np.searchsorted(sorted_codes, target)
        hit = idx < n
        hit[hit] = sorted_codes[idx[hit]] == target[hit]
        rows.append(np.nonzero(hit)[0])
        cols.append(idx[hit])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(n, n))
    _, sorted_labels = connected_components(graph, directed=False)
    labels = np.empty(n, dtype=np.int64)
    labels[order] = sorted_labels
    return labels


def candidates(codes, resolution, min_size=1, allowed=None):
    """One candidate per cluster of at least min_size cells: the member nearest the cluster's
    centroid (a cell of the cluster, unlike the centroid itself, which may lie off a curved
    frontier). allowed (a bool per cell, None: all) says which cells may be candidates: the
    clusters and their centroids are those of all the cells, the candidate is the allowed member
    nearest the centroid, and a cluster without one has none. Returns (candidate codes, cluster
    sizes), largest clusters first."""
    codes = np.asarray(codes, dtype=np.int64)
    labels = clusters(codes)
    if len(labels) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    centers = grid.centers_of(frontier.keys_from_codes(codes), resolution)
    sizes = np.bincount(labels)
    centroids = (
        np.stack([np.bincount(labels, weights=centers[:, a]) for a in range(3)], axis=1) / sizes[:, None]
    )
    d2 = np.sum((centers - centroids[labels]) ** 2, axis=1)
    allowed = np.ones(len(codes), dtype=bool) if allowed is None else np.asarray(allowed, dtype=bool)
    # Per cluster the allowed member with the smallest distance; ties go to the smallest code.
    order = np.lexsort((codes, np.where(allowed, d2, np.inf), labels))
    first = order[np.r_[True, labels[order][1:] != labels[order][:-1]]]
    chosen = first[(sizes[labels[first]] >= min_size) & allowed[first]]
    by_size = np.argsort(-sizes[labels[chosen]], kind="stable")
    return codes[chosen][by_size], sizes[labels[chosen]][by_size]


_OFFSETS = frontier.CODE_OFFSETS.tolist()


def connected_within(members, code, resolution, reach_m):
    """The cells of code's cluster (26-connected among members, anything with `in`) that a search
    from code reaches without leaving the ball of reach_m around code's centre, code included."""
    origin = grid.centers_of(frontier.keys_from_codes(np.array([code])), resolution)[0]
    seen, layer = {int(code)}, [int(code)]
    while layer:
        layer = [
            n for n in {n for c in layer for n in (c + o for o in _OFFSETS)} if n not in seen and n in members
        ]
        if layer:
            near = (
                np.sum(
                    (grid.centers_of(frontier.keys_from_codes(np.array(layer)), resolution) - origin) ** 2,
                    axis=1,
                )
                <= reach_m**2
            )
            layer = [n for n, ok in zip(layer, near.tolist()) if ok]
        seen.update(layer)
    return np.array(sorted(seen), dtype=np.int64)


class BigClusters:
    """Which cells are allowed and belong to clusters of at least min_size cells, answered cell
    by cell: a breadth-first search from a cell stops once it has met min_size cells, so asking
    about the goal, or for the nearest such cell, costs a few small searches instead of
    clustering every cell (at tens of thousands of frontier cells, that cost more than the rest
    of an update).

    The clusters are the 26-connected components of the codes in `members` (anything with `in`:
    the frontier set), all of them: `allowed` (codes array -> bool array, None: all) only says
    which cells may be answered yes, so that a blacklisted region or the robot's blind range
    neither splits nor shrinks a cluster."""

    def __init__(self, members, min_size, allowed=None):
        self.members, self.min_size = members, min_size
        self.allowed = allowed if allowed is not None else (lambda codes: np.ones(len(codes), dtype=bool))
        self.small = set()  # cells of clusters found to be smaller

    def holds(self, code):
        """Whether the cell is one of the cells, in a cluster of at least min_size of them."""
        code = int(code)
        if code in self.small or code not in self.members or not self.allowed(np.array([code]))[0]:
            return False
        seen, layer = {code}, [code]
        while layer and len(seen) < self.min_size:
            layer = list(
                {n for c in layer for n in (c + o for o in _OFFSETS) if n not in seen and n in self.members}
            )
            seen.update(layer)
        if len(seen) >= self.min_size:
            return True
        self.small |= seen  # the whole cluster: the search ran out of cells
        return False

    def nearest(self, codes, distances):
        """The cell of codes with the smallest distance that belongs to a big cluster (the first in
        codes' order among equals), or None."""
        for i in np.argsort(np.asarray(distances), kind="stable").tolist():
            if self.holds(codes[i]):
                return int(codes[i])
        return None
