"""Frontier evaluation, the paper's Eq. (1), and goal selection. numpy in, numpy out.

    c_f = w1 * N_unknown / N_all - w2 * ||P_f - P_O||

N counted over the sphere of radius R around the candidate, P_O the robot's position.
"""
import numpy as np

STRATEGIES = ("fbet", "nearest", "gain")


def scores(unknown, total, distances, w1, w2):
    """Eq. (1) per candidate; larger is better."""
    unknown = np.asarray(unknown, dtype=float)
    total = np.maximum(np.asarray(total, dtype=float), 1.0)
    return w1 * unknown / total - w2 * np.asarray(distances, dtype=float)


def strategy_scores(strategy, unknown, total, distances, w1, w2):
    """Scores under a goal-selection strategy: 'fbet' (Eq. 1), 'nearest' (the closest frontier,
    as Yamauchi's), 'gain' (the largest share of unknown space only)."""
    if strategy == "fbet":
        return scores(unknown, total, distances, w1, w2)
    if strategy == "nearest":
        return -np.asarray(distances, dtype=float)
    if strategy == "gain":
        return np.asarray(unknown, dtype=float) / np.maximum(np.asarray(total, dtype=float), 1.0)
    raise ValueError("strategy must be one of %s, not %r" % (", ".join(STRATEGIES), strategy))


class Blacklist:
    """Regions (centre, radius in m) where no goal may be chosen, e.g. unreachable frontiers."""

    def __init__(self):
        self.centers = np.zeros((0, 3))
        self.radii = np.zeros(0)

    def add(self, center, radius):
        if not radius > 0.0:
            raise ValueError("radius must be > 0")
        self.centers = np.vstack([self.centers, np.asarray(center, dtype=float).reshape(1, 3)])
        self.radii = np.append(self.radii, float(radius))

    def allowed(self, points):
        """Which points lie in no blacklisted region."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        if len(self.radii) == 0:
            return np.ones(len(points), dtype=bool)
        d2 = np.sum((points[:, None, :] - self.centers[None, :, :]) ** 2, axis=2)
        return np.all(d2 > self.radii[None, :] ** 2, axis=1)

    def __len__(self):
        return len(self.radii)


def facing_yaw(mask, offsets):
    """Yaw (rad) that faces the unknown neighbours in a 26-bit mask (bit n: offsets[n]); the
    horizontal mean of their directions, so that a MAV looks at the unknown space it borders."""
    bits = (int(mask) >> np.arange(len(offsets))) & 1
    direction = offsets[bits.astype(bool)].sum(axis=0)
    if direction[0] == 0 and direction[1] == 0:
        return 0.0
    return float(np.arctan2(direction[1], direction[0]))
