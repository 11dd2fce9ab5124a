"""Frontier clustering (the paper's Algorithm 2): connected components over 26-neighbours, each
represented by its geometric central cell. numpy in, numpy out."""
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from fbet import frontier, grid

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


def candidates(codes, resolution, min_size=1):
    """One candidate per cluster of at least min_size cells: the member nearest the cluster's
    centroid (a cell of the cluster, unlike the centroid itself, which may lie off a curved
    frontier). Returns (candidate codes, cluster sizes), largest clusters first."""
    codes = np.asarray(codes, dtype=np.int64)
    labels = clusters(codes)
    if len(labels) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    centers = grid.centers_of(frontier.keys_from_codes(codes), resolution)
    sizes = np.bincount(labels)
    centroids = np.stack([np.bincount(labels, weights=centers[:, a]) for a in range(3)], axis=1) / sizes[:, None]
    d2 = np.sum((centers - centroids[labels]) ** 2, axis=1)
    # Per cluster the member with the smallest distance; ties go to the smallest code.
    order = np.lexsort((codes, d2, labels))
    first = order[np.r_[True, labels[order][1:] != labels[order][:-1]]]
    chosen = first[sizes[labels[first]] >= min_size]
    by_size = np.argsort(-sizes[labels[chosen]], kind="stable")
    return codes[chosen][by_size], sizes[labels[chosen]][by_size]
