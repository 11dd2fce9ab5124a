"""Goal selection, the decision layer of fbet_frontier: the strategy, which frontier cells may be
goals, goal progress and timeouts, the blacklist and completion. No ROS in here: frontier cells
and a position in, a Decision out; the information gain of candidates comes from a callable (in
the node, fbet_server's sphere statistics)."""
import collections
import time

import numpy as np

from fbet.core import clustering, coordination, evaluation, frontier, grid

# goal: code of the goal cell or None; score: its Eq. (1) (or strategy) score, NaN if not scored;
# reason: why this goal; complete: exploration complete (None: not decided, an empty map);
# candidates, scores: what was evaluated; blacklisted: the region (centre (3,), radius, retries)
# blacklisted by a goal timeout in this decision, or None; clustering_s, evaluation_s: time of
# those stages.
Decision = collections.namedtuple(
    "Decision", "goal score reason complete candidates scores blacklisted " "clustering_s evaluation_s"
)

NO_CODES = np.zeros(0, dtype=np.int64)


class GoalSelector:
    """Chooses goals update after update. Parameters (a dict, replaced on reconfiguration):
    strategy, w1, w2, min_cluster_size, min_goal_distance_m, blacklist_radius_m, goal_timeout_s,
    max_blacklist_radius_m, goal_retries, keep_goal, min_goal_hold_s, goal_shift_radius_m,
    robot_frame (this vehicle's id among others), claim_radius_m, sphere_radius_m, min_gain_fraction.

    Depth-first (strategies fbet and paper): the clusters of the frontier cells new in this
    update are evaluated with Eq. (1). paper is the paper as published: the best new candidate,
    or, in an update without one, the nearest history cell, chosen anew at every update. fbet
    with keep_goal keeps its goal while it is a selectable frontier cell of a cluster of
    min_cluster_size cells (until it is seen, blacklisted or next to the robot), and only then
    takes the best new candidate or the nearest such history cell; without keep_goal, the goal
    competes with the new candidates by Eq. (1) at every update once it has been held for
    min_goal_hold_s, the candidates then being those of every frontier cell that came in the
    meantime. With min_gain_fraction > 0 (fbet and paper), a candidate or history cell with less
    of its Eq. (1) sphere unknown is a goal only when no richer one is found. With
    goal_shift_radius_m, fbet's goal, once it is no longer such a cell, first moves to the nearest
    one within that distance (if any), keeping its hold time. nearest and gain
    choose among the centres of all clusters, anew only once their goal is gone. Clusters are
    formed before cells are filtered: a cluster keeps its size and centre whatever part of it is
    blacklisted or next to the robot, and its candidate is its selectable cell nearest the centre.
    Exploration is complete when no cluster of at least min_cluster_size cells has a selectable
    cell (not blacklisted, not next to the robot), none is left only because other vehicles
    claim it, and no blacklisted region (of a goal timeout here, or of a goal the navigation gave
    up, in the node) has a retry left: when nothing else is left, such regions are lifted for
    goal_retries more tries each.

    With other vehicles (fbet.core.coordination), a cell within claim_radius_m of another's goal
    is not selectable, a candidate's unknown count is reduced by the share of its sphere that the
    others' goals' spheres cover, and a goal within claim_radius_m of the goal of a vehicle whose
    id sorts first is given up."""

    def __init__(self, params):
        self.p = params
        self.blacklist = evaluation.Blacklist(params["max_blacklist_radius_m"])
        # Regions of the history found with too little unknown around them (min_gain_fraction),
        # of half the sphere's radius, which reconfiguration may change.
        self.deferred = evaluation.Blacklist(float("inf"))
        self.goal = None
        self.others = np.zeros((0, 3))  # the other vehicles' goals in this decision
        self.unevaluated = NO_CODES  # frontiers new while the goal was held
        self.restart_timeouts()

    def restart_timeouts(self):
        """Forgets the goal progress records (time went back)."""
        self.progress = evaluation.GoalProgress(self.p["blacklist_radius_m"], self.p["goal_timeout_s"])
        self.goal_since = -np.inf  # when the goal was taken

    def selectable_mask(self, codes, resolution, position):
        """Which frontier cells may become goals: not blacklisted, not within
        min_goal_distance_m of the robot (there the camera sees nothing, so frontiers bordering
        the unseen space around the robot stay until it looks back from elsewhere), and not
        claimed by another vehicle."""
        keep = np.ones(len(codes), dtype=bool)
        if len(codes):
            centers = _centers(codes, resolution)
            keep = self.blacklist.allowed(centers)
            keep &= np.sum((centers - position) ** 2, axis=1) >= self.p["min_goal_distance_m"] ** 2
            keep &= coordination.unclaimed(centers, self.others, self.p["claim_radius_m"])
        return keep

    def decide(
        self, frontiers, new, resolution, position, now, gain, map_seen=True, others=None, distances=None
    ):
        """One update's decision. frontiers: {code: unknown-neighbour mask} of every frontier
        cell; new: codes that became frontiers in this update; position: the robot's (m); now:
        the goal timeouts' time (s); gain(codes) -> (unknown, total) cell counts of the spheres
        around them, or None if they cannot be had; map_seen: whether the map knows any cell (an
        empty map is not explored yet); others: (ids, goals (k, 3)) of the other vehicles' claims;
        distances(points) -> the distance term's lengths (m) from the robot (None: straight lines)."""
        if distances is None:

            def distances(points):
                return np.linalg.norm(points - position, axis=1)

        p, min_size = self.p, self.p["min_cluster_size"]
        gain = _memoised(gain)
        start = time.perf_counter()
        previous = self.goal
        blacklisted = self._check_progress(resolution, position, now)
        ids, self.others = others if others is not None else ([], np.zeros((0, 3)))
        if self.goal is not None and coordination.yields(
            p["robot_frame"], _centers(self.goal, resolution)[0], ids, self.others, p["claim_radius_m"]
        ):
            self.goal = None
        cands, reason, complete = NO_CODES, None, False
        new = np.asarray(new, dtype=np.int64)
        if p["strategy"] == "fbet" and self.goal is not None and p["goal_shift_radius_m"] > 0.0:
            self._shift_goal(frontiers, resolution, position)
        held = p["keep_goal"] or now - self.goal_since < p["min_goal_hold_s"]
        if p["strategy"] == "fbet" and held and self.goal is not None:
            # A goal that moves at every update makes a planner re-plan at every update; the
            # goal still borders unknown space, so flying on to it still explores.
            history = clustering.BigClusters(
                frontiers, min_size, lambda codes: self.selectable_mask(codes, resolution, position)
            )
            if history.holds(self.goal):
                if not p["keep_goal"]:  # evaluated when the hold ends
                    self.unevaluated = np.union1d(self.unevaluated, new)
                clustered = time.perf_counter()
                return Decision(
                    self.goal,
                    float("nan"),
                    "goal kept: still a frontier",
                    False,
                    NO_CODES,
                    np.zeros(0),
                    blacklisted,
                    clustered - start,
                    0.0,
                )
        depth_first = p["strategy"] in ("fbet", "paper")
        if depth_first:  # the frontiers new in this update (or since the goal was taken) first
            pending, self.unevaluated = self.unevaluated, NO_CODES
            pending = pending[
                np.fromiter((c in frontiers for c in pending.tolist()), dtype=bool, count=len(pending))
            ]
            if len(pending):
                new = np.union1d(pending, new)
            cands, _ = clustering.candidates(
                new, resolution, min_size, self.selectable_mask(new, resolution, position)
            )
            if p["min_gain_fraction"] > 0.0:
                cands = cands[self._gainful(cands, gain)]
            reason = "best new frontier (Eq. 1)"
        nearest = None
        if len(cands) == 0:
            # The history, specks dropped; all of it is looked at only when the goal has gone.
            history = clustering.BigClusters(
                frontiers, min_size, lambda codes: self.selectable_mask(codes, resolution, position)
            )
            goal_kept = p["strategy"] != "paper" and self.goal is not None and history.holds(self.goal)
            reason = "goal kept"
            if not goal_kept:
                codes = np.fromiter(frontiers.keys(), dtype=np.int64, count=len(frontiers))
                mask = self.selectable_mask(codes, resolution, position)
                allowed = codes[mask]
                if not depth_first:
                    # Anew only once the goal is explored (as Yamauchi's robot does): choosing at
                    # every update made the goal alternate between two clusters for ever.
                    cands, _ = clustering.candidates(codes, resolution, min_size, mask)
                    reason = "best cluster centre (%s)" % p["strategy"]
                if len(cands) == 0 and len(allowed):
                    lengths = distances(_centers(allowed, resolution))
                    if p["min_gain_fraction"] > 0.0 and depth_first:
                        nearest = self._nearest_gainful(history, allowed, lengths, resolution, gain)
                    else:
                        nearest = history.nearest(allowed, lengths)
                    reason = "nearest history frontier"
            left = goal_kept or len(cands) > 0 or nearest is not None
            claimed = (
                len(self.others) > 0
                and not left
                and not np.all(
                    coordination.unclaimed(
                        _centers(np.fromiter(frontiers, dtype=np.int64), resolution),
                        self.others,
                        p["claim_radius_m"],
                    )
                )
            )
            # Nothing left but blacklisted regions that may be tried again: they are, before
            # exploration is called complete (the map may offer a path or a view now).
            retried = self.blacklist.retry() if not left and not claimed and len(frontiers) else 0
            complete = (not left and not claimed and not retried) if map_seen else None
            if not left:
                self.goal = None
                clustered = time.perf_counter()
                reason = (
                    "every selectable frontier claimed by another vehicle"
                    if claimed
                    else "%d blacklisted regions lifted for another try" % retried
                    if retried
                    else "no selectable frontier"
                )
                return Decision(
                    None,
                    float("nan"),
                    reason,
                    complete,
                    NO_CODES,
                    np.zeros(0),
                    blacklisted,
                    clustered - start,
                    0.0,
                )
        clustered = time.perf_counter()
        if (
            p["strategy"] == "fbet"
            and len(cands)
            and self.goal is not None
            and self.goal in frontiers
            and self.goal not in cands
            and self.selectable_mask(np.array([self.goal]), resolution, position)[0]
        ):
            # The goal competes with the new candidates: it moves for a better score, or when it
            # stops being a frontier, not with every update.
            cands = np.append(cands, self.goal)
        scores, score = np.zeros(0), float("nan")
        if len(cands):
            counts = gain(cands)
            if counts is None:
                reason = "goal kept: no information gain to be had"
            else:
                centers = _centers(cands, resolution)
                # What another vehicle's goal will see is no gain of this one's.
                unknown = np.asarray(counts[0], dtype=float) * (
                    1.0 - coordination.seen_by_others(centers, self.others, p["sphere_radius_m"])
                )
                scores = evaluation.strategy_scores(
                    p["strategy"], unknown, counts[1], distances(centers), p["w1"], p["w2"]
                )
                best = int(np.argmax(scores))
                self.goal, score = int(cands[best]), float(scores[best])
                if self.goal == previous:
                    reason = "goal kept: it scores best"
        elif nearest is not None:
            self.goal = nearest
        if self.goal != previous:
            self.goal_since = now
        return Decision(
            self.goal,
            score,
            reason,
            complete,
            cands,
            scores,
            blacklisted,
            clustered - start,
            time.perf_counter() - clustered,
        )

    def blacklist_cluster(self, frontiers, code, resolution, reach_m):
        """Blacklists the cells of code's frontier cluster within reach_m of it, in regions of
        blacklist_radius_m, each with goal_retries: a frontier the camera could not see from a
        view facing it lies most often in a gap between furniture and a wall, and so do the cells
        of its cluster next to it. Returns the regions added ((centre, radius, retries) each);
        none once the blacklist is full."""
        radius, regions = self.p["blacklist_radius_m"], []
        points = _centers(clustering.connected_within(frontiers, code, resolution, reach_m), resolution)
        while len(points) and len(self.blacklist) < self.blacklist.max_regions:
            centre = points[0]
            regions.append(
                (centre, radius, self.blacklist.add(centre, radius, self.p["goal_retries"], failed=False))
            )
            points = points[np.sum((points - centre) ** 2, axis=1) > radius**2]
        return regions

    def _shift_goal(self, frontiers, resolution, position):
        """A goal that stopped being a selectable frontier cell of a big cluster moves to the
        nearest one within goal_shift_radius_m of it, if there is one: the camera most often
        sees the goal cell as the MAV turns towards it, while the frontier it belongs to goes on
        beside it, and a goal that jumps elsewhere makes the planner re-plan."""
        history = clustering.BigClusters(
            frontiers,
            self.p["min_cluster_size"],
            lambda codes: self.selectable_mask(codes, resolution, position),
        )
        if history.holds(self.goal):
            return
        codes = np.fromiter(frontiers.keys(), dtype=np.int64, count=len(frontiers))
        d2 = np.sum((_centers(codes, resolution) - _centers(self.goal, resolution)[0]) ** 2, axis=1)
        near = d2 <= self.p["goal_shift_radius_m"] ** 2
        shifted = history.nearest(codes[near], d2[near])
        if shifted is not None:
            self.goal = shifted

    def _gainful(self, codes, gain):
        """Which candidates have at least min_gain_fraction of their Eq. (1) sphere unknown (all
        of them if the gain cannot be had)."""
        counts = gain(codes) if len(codes) else None
        if counts is None:
            return np.ones(len(codes), dtype=bool)
        return np.asarray(counts[0], float) >= self.p["min_gain_fraction"] * np.maximum(
            np.asarray(counts[1], float), 1.0
        )

    def _nearest_gainful(self, history, codes, lengths, resolution, gain, batch=16):
        """The nearest cell of a big cluster with min_gain_fraction of its sphere unknown, or the
        nearest cell of a big cluster if none has one: a frontier with little unknown around it (a
        gap under a desk, a strip at the ceiling) waits until nothing richer is left. Cells are
        looked at in batches, nearest first, at least sphere_radius_m apart. A cell found poorer
        than that defers the cells within half the radius for the rest of the run (the unknown
        around a cell only shrinks), so that each part of the history is looked at about once."""
        radius = self.p["sphere_radius_m"]
        centers = _centers(codes, resolution)
        order = np.argsort(np.asarray(lengths), kind="stable")
        order = order[self.deferred.allowed(centers[order])]
        picked, poor = [], np.zeros((0, 3))

        def look():
            ok = self._gainful(codes[picked], gain)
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

    def _check_progress(self, resolution, position, now):
        """Blacklists a goal that the robot has not come 0.1 m closer to for goal_timeout_s, however
        often it changed to other goals and back; returns the region (centre, radius, retries) if so."""
        if self.goal is None:
            return None
        c = _centers(np.array([self.goal]), resolution)[0]
        if not self.progress.failed(self.goal, c, float(np.linalg.norm(c - position)), now):
            return None
        retries = self.blacklist.add(c, self.p["blacklist_radius_m"], self.p["goal_retries"])
        self.goal = None
        return c, self.p["blacklist_radius_m"], retries


def _memoised(gain):
    """gain, each cell's counts asked for once (a candidate is looked at in two stages)."""
    known = {}

    def counts(codes):
        todo = [c for c in dict.fromkeys(np.asarray(codes, dtype=np.int64).tolist()) if c not in known]
        if todo:
            got = gain(np.array(todo, dtype=np.int64))
            if got is None:
                return None
            known.update(zip(todo, zip(np.asarray(got[0]).tolist(), np.asarray(got[1]).tolist())))
        pairs = [known[c] for c in np.asarray(codes, dtype=np.int64).tolist()]
        return np.array([u for u, _ in pairs]), np.array([t for _, t in pairs])

    return counts


def _centers(codes, resolution):
    return grid.centers_of(frontier.keys_from_codes(np.atleast_1d(codes)), resolution)
