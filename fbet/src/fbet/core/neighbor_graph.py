"""The 26-neighbour graph of cells, for shortest paths: of the true cells of a boolean grid (the
simulated MAV's planner), or of cells given by their codes (fbet_frontier's path lengths, paths,
over the known space only). numpy in, scipy's sparse graph out."""
import numpy as np
from scipy.sparse import coo_matrix

from fbet.core import frontier


def neighbor_graph(mask, step):
    """(graph, index, coords) of the true cells of mask, numbered in C order: graph, a CSR matrix
    with an edge between each two that are 26-neighbours, weighing step times their distance in
    cells; index, each cell's node in mask.ravel() (-1: not a node); coords, each node's cell."""
    mask = np.asarray(mask, dtype=bool)
    flat = np.flatnonzero(mask)
    index = np.full(mask.size, -1, dtype=np.int64)
    index[flat] = np.arange(len(flat))
    grid_index = index.reshape(mask.shape)
    rows, cols, weights = [], [], []
    for off in frontier.OFFSETS[13:]:  # half of the offsets: each undirected edge once
        # The cells and their neighbour at off, as two shifted views of the grid.
        a = tuple(slice(max(0, -o), n - max(0, o)) for o, n in zip(off, mask.shape))
        b = tuple(slice(max(0, o), n - max(0, -o)) for o, n in zip(off, mask.shape))
        both = mask[a] & mask[b]
        rows.append(grid_index[a][both])
        cols.append(grid_index[b][both])
        weights.append(np.full(len(rows[-1]), np.linalg.norm(off) * step))
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(len(flat), len(flat))
    ).tocsr()
    return graph, index, np.stack(np.unravel_index(flat, mask.shape), axis=1)


def code_graph(nodes, step):
    """The 26-neighbour graph of coarse cells (codes ascending), edges weighing step times their
    distance in cells, each undirected edge once."""
    rows, cols, weights = [], [], []
    for off in frontier.OFFSETS[13:]:
        other = nodes + ((off[0] << 32) + (off[1] << 16) + off[2])
        i = np.minimum(np.searchsorted(nodes, other), max(len(nodes) - 1, 0))
        both = nodes[i] == other if len(nodes) else np.zeros(0, dtype=bool)
        rows.append(np.flatnonzero(both))
        cols.append(i[both])
        weights.append(np.full(int(both.sum()), np.linalg.norm(off) * step))
    n = len(nodes)
    return coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    ).tocsr()
