"""Goal-selection strategies. Each says how fbet_frontier's goal is chosen from the frontier
cells; what they share (which cells may be goals, goal timeouts, the blacklist, claims and
completion) is GoalSelector's, in decision. No ROS in here.

A strategy is asked, in this order, at each update (`sel` is the GoalSelector, `u` the Update):
- hold(sel, u): a reason to keep the goal without looking at candidates, or None;
- new_candidates(sel, u): (codes, reason) of candidates from this update's new frontiers;
- keeps_goal: whether, with no new candidate, the goal stays while it is a frontier;
- history_candidates(sel, u, codes, mask): (codes, reason) of candidates from all frontiers;
- nearest(sel, u, history, codes, lengths): the history cell to take when there is no candidate;
- compete(sel, u, candidates): the candidates that Eq. (1) (or the strategy's score) compares;
- scores(unknown, total, distances, w1, w2): larger is better.
Adding a strategy is a class here and a line in REGISTRY."""
import numpy as np

from fbet.core import clustering, evaluation, frontier

NO_CODES = np.zeros(0, dtype=np.int64)


class Strategy:
    """The defaults: no hold, no new-frontier candidates, the goal kept while it is a frontier,
    no candidates from the history, its nearest big-cluster cell otherwise, Eq. (1)."""

    keeps_goal = True

    def reset(self):
        """Forgets what the strategy learnt of the map (the server has a new one)."""

    def hold(self, sel, u):
        return None

    def new_candidates(self, sel, u):
        return NO_CODES, None

    def history_candidates(self, sel, u, codes, mask):
        return NO_CODES, None

    def nearest(self, sel, u, history, codes, lengths):
        return history.nearest(codes, lengths)

    def compete(self, sel, u, candidates):
        return candidates

    def scores(self, unknown, total, distances, w1, w2):
        return evaluation.scores(unknown, total, distances, w1, w2)


class DepthFirst(Strategy):
    """The paper's: Eq. (1) over the clusters of the frontier cells new in this update (or since
    the goal was held), else the nearest history cell, chosen anew at every update. With
    min_gain_fraction > 0, a candidate or history cell with less of its sphere unknown is a goal
    only when no richer one is found."""

    keeps_goal = False

    def __init__(self):
        self.unevaluated = NO_CODES  # frontiers new while the goal was held
        # Regions of the history found with too little unknown around them (min_gain_fraction),
        # of half the sphere's radius, which reconfiguration may change.
        self.deferred = evaluation.Blacklist(float("inf"))

    def reset(self):
        self.deferred.clear()

    def new_candidates(self, sel, u):
        pending, self.unevaluated = self.unevaluated, NO_CODES
        pending = pending[
            np.fromiter((c in u.frontiers for c in pending.tolist()), dtype=bool, count=len(pending))
        ]
        new = np.union1d(pending, u.new) if len(pending) else u.new
        cands, _ = clustering.candidates(new, u.resolution, sel.p.min_cluster_size, sel.selectable(new, u))
        if sel.p.min_gain_fraction > 0.0:
            cands = cands[self._gainful(sel, cands, u.gain)]
        return cands, "best new frontier (Eq. 1)"

    def nearest(self, sel, u, history, codes, lengths):
        if sel.p.min_gain_fraction > 0.0:
            return self._nearest_gainful(sel, u, history, codes, lengths)
        return history.nearest(codes, lengths)

    def _gainful(self, sel, codes, gain):
        """Which candidates have at least min_gain_fraction of their Eq. (1) sphere unknown (all
        of them if the gain cannot be had)."""
        counts = gain(codes) if len(codes) else None
        if counts is None:
            return np.ones(len(codes), dtype=bool)
        return np.asarray(counts[0], float) >= sel.p.min_gain_fraction * np.maximum(
            np.asarray(counts[1], float), 1.0
        )

    def _nearest_gainful(self, sel, u, history, codes, lengths, batch=16):
        """The nearest cell of a big cluster with min_gain_fraction of its sphere unknown, or the
        nearest cell of a big cluster if none has one: a frontier with little unknown around it (a
        gap under a desk, a strip at the ceiling) waits until nothing richer is left. Cells are
        looked at in batches, nearest first, at least sphere_radius_m apart. A cell found poorer
        than that defers the cells within half the radius for the rest of the run (the unknown
        around a cell only shrinks), so that each part of the history is looked at about once."""
        radius = sel.p.sphere_radius_m
        centers = sel.centers(codes, u)
        order = np.argsort(np.asarray(lengths), kind="stable")
        order = order[self.deferred.allowed(centers[order])]
        picked, poor = [], np.zeros((0, 3))

        def look():
            ok = self._gainful(sel, codes[picked], u.gain)
            for j in np.asarray(picked)[~ok].tolist():
                if len(self.deferred) < self.deferred.max_regions:
                    self.deferred.add(centers[j], radius / 2)
            return int(codes[picked[int(np.argmax(ok))]]) if ok.any() else None

        for i in order.tolist():
            c = centers[i]
            if (
                np.any(np.sum((poor - c) ** 2, axis=1) < (radius / 2) ** 2)
                or any(np.sum((centers[j] - c) ** 2) < radius**2 for j in picked)
                or not history.holds(codes[i])
            ):
                continue
            picked.append(i)
            if len(picked) == batch:
                found = look()
                if found is not None:
                    return found
                poor, picked = np.vstack([poor, centers[picked]]), []
        found = look() if picked else None
        return found if found is not None else history.nearest(codes, lengths)


class Fbet(DepthFirst):
    """Depth-first with the rules its benchmarks chose: the goal stays while it is a frontier
    and no new candidate beats it by Eq. (1); it is held for min_goal_hold_s before new candidates
    compete with it (keep_goal: until it is seen), and, once it stops being a frontier, first
    moves to the nearest frontier cell of a big cluster within goal_shift_radius_m."""

    keeps_goal = True

    def hold(self, sel, u):
        p = sel.p
        if sel.goal is None:
            return None
        if p.goal_shift_radius_m > 0.0:
            self._shift_goal(sel, u)
        if not (p.keep_goal or u.now - sel.goal_since < p.min_goal_hold_s):
            return None
        # A goal that moves at every update makes a planner re-plan at every update; the goal
        # still borders unknown space, so flying on to it still explores.
        if not sel.history(u).holds(sel.goal):
            return None
        if not p.keep_goal:  # evaluated when the hold ends
            self.unevaluated = np.union1d(self.unevaluated, u.new)
        return "goal kept: still a frontier"

    def _shift_goal(self, sel, u):
        """A goal that stopped being a selectable frontier cell of a big cluster moves to the
        nearest one within goal_shift_radius_m of it, if there is one: the camera most often
        sees the goal cell as the MAV turns towards it, while the frontier it belongs to goes on
        beside it, and a goal that jumps elsewhere makes the planner re-plan."""
        history = sel.history(u)
        if history.holds(sel.goal):
            return
        codes = np.fromiter(u.frontiers.keys(), dtype=np.int64, count=len(u.frontiers))
        d2 = np.sum((sel.centers(codes, u) - sel.centers(sel.goal, u)[0]) ** 2, axis=1)
        near = d2 <= sel.p.goal_shift_radius_m**2
        shifted = history.nearest(codes[near], d2[near])
        if shifted is not None:
            sel.goal = shifted

    def compete(self, sel, u, candidates):
        # The goal competes with the new candidates: it moves for a better score, or when it
        # stops being a frontier, not with every update.
        g = sel.goal
        if (
            len(candidates)
            and g is not None
            and g in u.frontiers
            and g not in candidates
            and sel.selectable(np.array([g]), u)[0]
        ):
            return np.append(candidates, g)
        return candidates


class ClusterCentres(Strategy):
    """The baselines: the centres of all clusters compete, anew only once the goal is gone (as
    Yamauchi's robot does: choosing at every update made the goal alternate between two
    clusters for ever)."""

    def history_candidates(self, sel, u, codes, mask):
        cands, _ = clustering.candidates(codes, u.resolution, sel.p.min_cluster_size, mask)
        return cands, "best cluster centre (%s)" % sel.p.strategy


class Nearest(ClusterCentres):
    """The nearest frontier (Yamauchi's)."""

    def scores(self, unknown, total, distances, w1, w2):
        return -np.asarray(distances, dtype=float)


class Gain(ClusterCentres):
    """The largest share of unknown space only."""

    def scores(self, unknown, total, distances, w1, w2):
        return np.asarray(unknown, dtype=float) / np.maximum(np.asarray(total, dtype=float), 1.0)


class Tour(ClusterCentres):
    """A global tour in the spirit of FUEL (Zhou et al., RA-L 2021): every cluster centre is a
    stop, each looked at facing its unknown neighbours; the goal is the first stop of the open
    tour from the robot through all of them that takes the least time (path length over
    max_speed_mps, the turns between the stops' yaws over yaw_rate_radps), found by nearest
    neighbour and improved by 2-opt. The first leg is the path length through the known free
    space (with path_distance), the others the straight line (a lower bound of it). The goal stays
    until it is no frontier (as the baselines'), then the tour is planned again."""

    MAX_STOPS = 40  # the nearest stops toured; the others come after them, nearest first

    def compete(self, sel, u, candidates):
        if len(candidates) < 2:
            return candidates
        centers = sel.centers(candidates, u)
        first = np.asarray(u.distances(centers), dtype=float)
        order = np.argsort(first, kind="stable")
        near, rest = order[: self.MAX_STOPS], order[self.MAX_STOPS :]
        yaws = np.array(
            [evaluation.facing_yaw(u.frontiers.get(int(c), 0), frontier.OFFSETS) for c in candidates]
        )
        tour = open_tour(
            first[near] / sel.p.max_speed_mps,
            travel_times(centers[near], yaws[near], sel.p.max_speed_mps, sel.p.yaw_rate_radps),
        )
        return candidates[np.concatenate([near[tour], rest])]

    def scores(self, unknown, total, distances, w1, w2):
        # compete gave the candidates in tour order: the first stop is the best.
        return -np.arange(len(distances), dtype=float)


def travel_times(points, yaws, speed_mps, yaw_rate_radps):
    """n x n times (s) between stops: the straight line at speed_mps or the turn between their
    yaws at yaw_rate_radps, whichever takes longer (a MAV turns while it flies)."""
    line = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2) / speed_mps
    turn = np.abs(np.angle(np.exp(1j * (yaws[:, None] - yaws[None, :])))) / yaw_rate_radps
    return np.maximum(line, turn)


def open_tour(start, between, passes=20):
    """The order of the stops of an open tour from the robot (start: time to each stop; between:
    n x n times, symmetric) that takes little time: nearest neighbour, then 2-opt (a part of the
    tour reversed) and Or-opt (a stop moved elsewhere) moves while one shortens it."""
    n = len(start)
    # Costs with the robot as node n and a free end as node n + 1: the tour runs from n to n + 1.
    c = np.full((n + 2, n + 2), np.inf)
    c[:n, :n] = between
    c[n, :n] = start
    c[:n, n + 1] = 0.0
    tour, left = [n], set(range(n))
    while left:
        rest = np.fromiter(left, dtype=np.int64)
        tour.append(int(rest[np.argmin(c[tour[-1], rest])]))
        left.discard(tour[-1])
    tour.append(n + 1)
    for _ in range(passes):
        improved = False
        for a in range(1, n):  # 2-opt: tour[a..b] reversed
            for b in range(a + 1, n + 1):
                delta = (
                    c[tour[a - 1], tour[b]]
                    + c[tour[a], tour[b + 1]]
                    - c[tour[a - 1], tour[a]]
                    - c[tour[b], tour[b + 1]]
                )
                if delta < -1e-9:
                    tour[a : b + 1] = tour[a : b + 1][::-1]
                    improved = True
        for k in range(1, n + 1):  # Or-opt: tour[k] moved between two other stops
            node = tour[k]
            removed = c[tour[k - 1], node] + c[node, tour[k + 1]] - c[tour[k - 1], tour[k + 1]]
            rest = tour[:k] + tour[k + 1 :]
            added = [
                c[rest[m - 1], node] + c[node, rest[m]] - c[rest[m - 1], rest[m]] for m in range(1, len(rest))
            ]
            m = int(np.argmin(added)) + 1
            if added[m - 1] < removed - 1e-9:
                tour = rest[:m] + [node] + rest[m:]
                improved = True
        if not improved:
            break
    return np.array(tour[1:-1])


REGISTRY = {"fbet": Fbet, "paper": DepthFirst, "nearest": Nearest, "gain": Gain, "tour": Tour}
NAMES = tuple(REGISTRY)


def make(name):
    """A new strategy object of that name (its own state: one per GoalSelector)."""
    if name not in REGISTRY:
        raise ValueError("strategy must be one of %s, not %r" % (", ".join(NAMES), name))
    return REGISTRY[name]()
