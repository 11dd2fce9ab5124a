"""Frontier evaluation, the paper's Eq. (1), and goal selection. numpy in, numpy out.

    c_f = w1 * N_unknown / N_all - w2 * ||P_f - P_O||

N counted over the sphere of radius R around the candidate, P_O the robot's position.
"""
import numpy as np
from scipy.spatial import cKDTree


def scores(unknown, total, distances, w1, w2):
    """Eq. (1) per candidate; larger is better."""
    unknown = np.asarray(unknown, dtype=float)
    total = np.maximum(np.asarray(total, dtype=float), 1.0)
    return w1 * unknown / total - w2 * np.asarray(distances, dtype=float)


class Blacklist:
    """Regions (centre, radius in m) where no goal may be chosen, e.g. unreachable frontiers. A
    region must be finite with a radius in (0, max_radius]: one that covers the whole map would end
    the exploration for good. At most max_regions regions. A region may be given retries: when
    nothing else is left to explore, retry() lifts it for another try (a path or a view that the
    map did not offer then may be there now), and where it is blacklisted again, it has one retry
    fewer."""

    def __init__(self, max_radius=5.0, max_regions=100000):
        self.max_radius, self.max_regions = float(max_radius), int(max_regions)
        self.clear()

    def clear(self):
        self.centers = np.zeros((0, 3))
        self.radii = np.zeros(0)
        self.retries = np.zeros(0, dtype=int)
        self.lifted = (np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=int))  # by the last retry()
        self.trees = None  # per radius, a k-d tree of the centres: regions accumulate over a run

    def add(self, center, radius, retries=0, failed=True):
        """Blacklists a region; returns its retries (fewer than asked for a region that failed
        again after a retry; not so with failed False, a region blacklisted for a goal that failed
        beside it)."""
        center = np.asarray(center, dtype=float).reshape(1, 3)
        if not np.all(np.isfinite(center)):
            raise ValueError("the centre must be finite")
        if not 0.0 < radius <= self.max_radius:
            raise ValueError("the radius must be in (0, %g] m, not %r" % (self.max_radius, radius))
        lifted_centers, lifted_radii, lifted_retries = self.lifted
        again = np.sum((lifted_centers - center) ** 2, axis=1) <= lifted_radii**2
        if failed and np.any(again):  # a lifted region that failed again
            retries = min(int(retries), int(lifted_retries[again].min()))
        retries = max(0, int(retries))
        # The same region again (another vehicle's, heard twice): one entry, the fewer retries.
        same = np.flatnonzero(np.all(self.centers == center, axis=1) & (self.radii == float(radius)))
        if len(same):
            self.retries[same[0]] = min(retries, int(self.retries[same[0]]))
            return int(self.retries[same[0]])
        if len(self.radii) >= self.max_regions:
            raise ValueError("%d regions are blacklisted already, the most there may be" % self.max_regions)
        self.centers = np.vstack([self.centers, center])
        self.radii = np.append(self.radii, float(radius))
        self.retries = np.append(self.retries, retries)
        self.trees = None
        return retries

    def retry(self):
        """Lifts every region that has retries left, each with one fewer; returns how many."""
        again = self.retries > 0
        if not np.any(again):
            return 0
        self.lifted = (self.centers[again], self.radii[again], self.retries[again] - 1)
        keep = ~again
        self.centers, self.radii, self.retries = self.centers[keep], self.radii[keep], self.retries[keep]
        self.trees = None
        return int(np.sum(again))

    def allowed(self, points):
        """Which points lie in no blacklisted region."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        if self.trees is None:
            self.trees = [(r, cKDTree(self.centers[self.radii == r])) for r in np.unique(self.radii)]
        keep = np.ones(len(points), dtype=bool)
        for r, tree in self.trees:
            d, _ = tree.query(points, distance_upper_bound=2.0 * r)
            keep &= d > r
        return keep

    def __len__(self):
        return len(self.radii)


class GoalProgress:
    """Whether the robot still gets somewhere with its goals. A record per goal region (goals
    within `radius` of its first share it): progress is coming 0.1 m closer or a goal cell new
    to the region (its frontier retreats as it is seen); a region without progress for `timeout`
    has failed. Records outlive goal changes, so goals that alternate fail as well; a region not
    chosen for `timeout` starts anew."""

    def __init__(self, radius, timeout):
        self.radius, self.timeout = radius, timeout
        self.records = []  # [centre, goal codes, best distance, time of the last progress, time last chosen]

    def failed(self, code, center, distance, now):
        """Records that the cell `code` at `center` was the goal at time `now`, `distance` away;
        True if its region has failed (its record is then dropped)."""
        self.records = [r for r in self.records if now - r[4] <= self.timeout]
        center = np.asarray(center, dtype=float)
        record = next((r for r in self.records if np.linalg.norm(r[0] - center) <= self.radius), None)
        if record is None:
            self.records.append([center, {code}, distance, now, now])
            return False
        record[4] = now
        if distance < record[2] - 0.1 or code not in record[1]:
            record[1].add(code)
            record[2], record[3] = min(distance, record[2]), now
            return False
        if now - record[3] > self.timeout:
            self.records = [r for r in self.records if r is not record]
            return True
        return False


def facing_yaw(mask, offsets):
    """Yaw (rad) that faces the unknown neighbours in a 26-bit mask (bit n: offsets[n]); the
    horizontal mean of their directions, so that a MAV looks at the unknown space it borders."""
    bits = (int(mask) >> np.arange(len(offsets))) & 1
    direction = offsets[bits.astype(bool)].sum(axis=0)
    if direction[0] == 0 and direction[1] == 0:
        return 0.0
    return float(np.arctan2(direction[1], direction[0]))
