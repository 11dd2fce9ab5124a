"""Coordination of several vehicles exploring one map, without a central planner: each vehicle
shares its goal; a vehicle takes no goal within claim_radius_m of another's, and a candidate's
gain is reduced by what another vehicle's goal will already see (the utility reduction of
coordinated multi-robot exploration, Burgard et al. 2005). A claim lapses when its vehicle stops
confirming it. numpy in, numpy out."""
import numpy as np


class Claims:
    """The other vehicles' goals, as they were last heard, each for timeout_s (s) after that. At
    most max_vehicles are kept: the ids come from the network."""

    def __init__(self, own_id, timeout_s, max_vehicles=64):
        self.own_id, self.timeout_s, self.max_vehicles = own_id, float(timeout_s), int(max_vehicles)
        self.goals = {}  # vehicle id -> (goal (3,), time heard)

    def heard(self, vehicle, goal, now):
        """A vehicle's goal (None: it has none) heard at `now`. False if it was not taken: the
        vehicle's own, not finite, or one vehicle too many."""
        if vehicle == self.own_id:
            return False
        if goal is None:
            self.goals.pop(vehicle, None)
            return True
        goal = np.asarray(goal, dtype=float).reshape(3)
        if not np.all(np.isfinite(goal)):
            return False
        self.expire(now)
        if vehicle not in self.goals and len(self.goals) >= self.max_vehicles:
            return False
        self.goals[vehicle] = (goal, float(now))
        return True

    def clear(self):
        self.goals = {}

    def expire(self, now):
        self.goals = {v: g for v, g in self.goals.items() if now - g[1] <= self.timeout_s}

    def active(self, now):
        """(ids, goals (k, 3)) of the claims that have not lapsed, sorted by id."""
        self.expire(now)
        ids = sorted(self.goals)
        return ids, np.array([self.goals[v][0] for v in ids]).reshape(-1, 3)


def unclaimed(points, goals, claim_radius_m):
    """Which points lie farther than claim_radius_m from every goal of another vehicle."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(goals) == 0:
        return np.ones(len(points), dtype=bool)
    d2 = np.sum((points[:, None, :] - np.asarray(goals)[None, :, :]) ** 2, axis=2)
    return np.all(d2 > claim_radius_m**2, axis=1)


def seen_by_others(points, goals, radius_m):
    """The share of the sphere of radius_m around each point that the spheres of the same radius
    around the other vehicles' goals cover, in [0, 1]: the overlap of two equal spheres at
    distance d is pi (4r + d) (2r - d)^2 / 12; overlaps with several goals add up, capped at 1
    (they rarely overlap each other, being claim_radius_m apart)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(goals) == 0:
        return np.zeros(len(points))
    d = np.sqrt(np.sum((points[:, None, :] - np.asarray(goals)[None, :, :]) ** 2, axis=2))
    r = float(radius_m)
    lens = np.where(d < 2 * r, np.pi * (4 * r + d) * np.maximum(2 * r - d, 0.0) ** 2 / 12.0, 0.0)
    return np.minimum(lens.sum(axis=1) / (4.0 / 3.0 * np.pi * r**3), 1.0)


def yields(own_id, own_goal, ids, goals, claim_radius_m):
    """Whether this vehicle must give up its goal: another vehicle's goal lies within
    claim_radius_m of it and that vehicle's id sorts first (so that of two vehicles that chose
    close goals at once, exactly one gives way)."""
    if own_goal is None or len(goals) == 0:
        return False
    close = ~unclaimed(goals, np.asarray(own_goal, dtype=float).reshape(1, 3), claim_radius_m)
    return any(vid < own_id for vid, c in zip(ids, close) if c)
