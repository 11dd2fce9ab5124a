"""Cell keys as octomap numbers them: key = floor(coordinate / resolution) + 2^15 per axis."""
import numpy as np

KEY_OFFSET = 1 << 15


def keys_of(points, resolution):
    """N x 3 int64 keys of the cells containing the points (N x 3, metres)."""
    return np.floor(np.asarray(points, dtype=np.float64).reshape(-1, 3) / resolution).astype(np.int64) + KEY_OFFSET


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
