"""Cell keys as octomap numbers them: key = floor(coordinate / resolution) + 2^15 per axis."""
import numpy as np

KEY_OFFSET = 1 << 15


def keys_of(points, resolution):
    """N x 3 int64 keys of the cells containing the points (N x 3, metres)."""
    return (
        np.floor(np.asarray(points, dtype=np.float64).reshape(-1, 3) / resolution).astype(np.int64)
        + KEY_OFFSET
    )


def centers_of(keys, resolution):
    return (np.asarray(keys, dtype=np.float64) - KEY_OFFSET + 0.5) * resolution


def codes_of(keys):
    """One int64 per key (x high, z low), for sets and sorting."""
    keys = np.asarray(keys, dtype=np.int64)
    return (keys[:, 0] << 32) | (keys[:, 1] << 16) | keys[:, 2]


def coverage(known_points, free_world_points, resolution):
    """Fraction of the world's free cells (centres given) that are known in the map."""
    if len(free_world_points) == 0:
        return 1.0
    known = codes_of(keys_of(known_points, resolution))
    return float(np.isin(codes_of(keys_of(free_world_points, resolution)), known).mean())


def leaves_of(points, sizes, resolution):
    """Lowest keys (N x 3) and edges in cells (N) of the entries of a get_changes answer: leaves
    in a full answer (sizes given), single cells in a difference (sizes empty)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(sizes) == 0:
        return keys_of(points, resolution), np.ones(len(points), dtype=np.int64)
    sizes = np.asarray(sizes, dtype=np.int64)
    return np.rint(points / resolution - sizes[:, None] / 2.0).astype(np.int64) + KEY_OFFSET, sizes


def paint_leaves(target, lo, keys, sizes, values):
    """Writes each leaf's value into the cells of the dense array `target` (whose cell [0, 0, 0]
    has key `lo`) that it covers; leaves reaching beyond the array are clipped to it, so a huge
    pruned leaf costs no more than the array."""
    keys = np.asarray(keys, dtype=np.int64).reshape(-1, 3) - np.asarray(lo, dtype=np.int64)
    sizes = np.asarray(sizes, dtype=np.int64)
    values = np.asarray(values)
    shape = np.array(target.shape)
    one = sizes == 1
    inside = one & np.all((keys >= 0) & (keys < shape), axis=1)
    k = keys[inside]
    target[k[:, 0], k[:, 1], k[:, 2]] = values[inside]
    big = np.flatnonzero(~one)
    for size in np.unique(sizes[big]):
        group = big[sizes[big] == size]
        if size <= 8:  # many small leaves: all their cells at once
            span = np.arange(size)
            offsets = np.stack(np.meshgrid(span, span, span, indexing="ij"), axis=-1).reshape(-1, 3)
            # In parts of about 250,000 cells: their indices are 24 bytes each.
            for chunk in np.array_split(group, max(1, len(group) * size**3 // 250000)):
                cells = (keys[chunk][:, None, :] + offsets[None, :, :]).reshape(-1, 3)
                vals = np.repeat(values[chunk], size**3)
                ok = np.all((cells >= 0) & (cells < shape), axis=1)
                target[cells[ok, 0], cells[ok, 1], cells[ok, 2]] = vals[ok]
            continue
        for i in group:  # few large leaves: a slice each
            a = np.clip(keys[i], 0, shape)
            b = np.clip(keys[i] + size, 0, shape)
            if np.all(b > a):
                target[a[0] : b[0], a[1] : b[1], a[2] : b[2]] = values[i]


def expand_leaves(keys, sizes, states):
    """Every cell of the leaves, as (keys M x 3, states M): for small maps (tests, tools)."""
    keys = np.asarray(keys, dtype=np.int64).reshape(-1, 3)
    sizes = np.asarray(sizes, dtype=np.int64)
    out_keys, out_states = [keys[sizes == 1]], [np.asarray(states)[sizes == 1]]
    for i in np.flatnonzero(sizes > 1):
        span = np.arange(sizes[i])
        cells = np.stack(np.meshgrid(span, span, span, indexing="ij"), axis=-1).reshape(-1, 3) + keys[i]
        out_keys.append(cells)
        out_states.append(np.full(len(cells), states[i], dtype=np.asarray(states).dtype))
    return np.concatenate(out_keys), np.concatenate(out_states)
