"""Goal selection, the decision layer of fbet_frontier: which frontier cells may be goals, goal
progress and timeouts, the blacklist, claims and completion, around a strategy
(fbet.core.strategies). No ROS in here: frontier cells and a position in, a Decision out; the
information gain of candidates comes from a callable (in the node, fbet_server's sphere
statistics)."""
import collections
import time

import numpy as np

from fbet.core import clustering, coordination, evaluation, frontier, grid, strategies

# goal: code of the goal cell or None; score: its Eq. (1) (or strategy) score, NaN if not scored;
# reason: why this goal; complete: exploration complete (None: not decided, an empty map);
# candidates, scores: what was evaluated; blacklisted: the region (centre (3,), radius, retries)
# blacklisted by a goal timeout in this decision, or None; clustering_s, evaluation_s: time of
# those stages.
Decision = collections.namedtuple(
    "Decision", "goal score reason complete candidates scores blacklisted " "clustering_s evaluation_s"
)
# What a strategy sees of one update: gain memoised, distances(points) from the robot.
Update = collections.namedtuple("Update", "frontiers new resolution position now gain distances")

NO_CODES = strategies.NO_CODES


class GoalSelector:
    """Chooses goals update after update: what every strategy shares. Parameters (a dict,
    replaced on reconfiguration): strategy, w1, w2, min_cluster_size, min_goal_distance_m,
    blacklist_radius_m, goal_timeout_s, max_blacklist_radius_m, goal_retries, keep_goal,
    min_goal_hold_s, goal_shift_radius_m, vehicle_id (this vehicle's id among others),
    claim_radius_m, sphere_radius_m, min_gain_fraction. How a goal is chosen is the strategy's
    (fbet.core.strategies).

    Clusters are formed before cells are filtered: a cluster keeps its size and centre whatever
    part of it is blacklisted or next to the robot, and its candidate is its selectable cell
    nearest the centre. Exploration is complete when no cluster of at least min_cluster_size
    cells has a selectable cell (not blacklisted, not next to the robot), none is left only
    because other vehicles claim it, and no blacklisted region (of a goal timeout here, or of a
    goal the navigation gave up, in the node) has a retry left: when nothing else is left, such
    regions are lifted for goal_retries more tries each.

    With other vehicles (fbet.core.coordination), a cell within claim_radius_m of another's goal
    is not selectable, a candidate's unknown count is reduced by the share of its sphere that the
    others' goals' spheres cover, and a goal within claim_radius_m of the goal of a vehicle whose
    id sorts first is given up."""

    def __init__(self, params):
        self.p = params
        self.strategy = strategies.make(params.strategy)
        self.blacklist = evaluation.Blacklist(params.max_blacklist_radius_m)
        self.goal = None
        self.others = np.zeros((0, 3))  # the other vehicles' goals in this decision
        self._history = None  # the update's big clusters, built once (history())
        self.restart_timeouts()

    def restart_timeouts(self):
        """Forgets the goal progress records (time went back)."""
        self.progress = evaluation.GoalProgress(self.p.blacklist_radius_m, self.p.goal_timeout_s)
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
            keep &= np.sum((centers - position) ** 2, axis=1) >= self.p.min_goal_distance_m**2
            keep &= coordination.unclaimed(centers, self.others, self.p.claim_radius_m)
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

        start = time.perf_counter()
        previous = self.goal
        blacklisted = self._check_progress(resolution, position, now)
        ids, self.others = others if others is not None else ([], np.zeros((0, 3)))
        if self.goal is not None and coordination.yields(
            self.p.vehicle_id,
            _centers(self.goal, resolution)[0],
            ids,
            self.others,
            self.p.claim_radius_m,
        ):
            self.goal = None
        u = Update(
            frontiers, np.asarray(new, dtype=np.int64), resolution, position, now, _memoised(gain), distances
        )
        self._history = None
        reason = self.strategy.hold(self, u)
        if reason is not None:
            return _unscored(self.goal, reason, False, blacklisted, start)
        cands, reason = self.strategy.new_candidates(self, u)
        complete, nearest = False, None
        if len(cands) == 0:
            left, cands, nearest, reason, complete = self._from_history(u, reason, map_seen)
            if not left:
                self.goal = None
                return _unscored(None, reason, complete, blacklisted, start)
        clustered = time.perf_counter()
        cands = self.strategy.compete(self, u, cands)
        scores, score, reason = self._score(u, cands, nearest, reason, previous)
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

    def _from_history(self, u, reason, map_seen):
        """With no new candidate: the goal kept while it is a frontier (if the strategy keeps
        it), else the strategy's candidates from all frontiers or its nearest history cell.
        Returns (left, candidates, nearest, reason, complete): left, whether a goal is left;
        complete, whether exploration is (None: not decided, an empty map)."""
        history = self.history(u)
        goal_kept = self.strategy.keeps_goal and self.goal is not None and history.holds(self.goal)
        cands, nearest, reason = NO_CODES, None, "goal kept"
        if not goal_kept:
            codes = np.fromiter(u.frontiers.keys(), dtype=np.int64, count=len(u.frontiers))
            mask = self.selectable(codes, u)
            allowed = codes[mask]
            cands, why = self.strategy.history_candidates(self, u, codes, mask)
            reason = why or reason
            if len(cands) == 0 and len(allowed):
                lengths = u.distances(_centers(allowed, u.resolution))
                nearest = self.strategy.nearest(self, u, history, allowed, lengths)
                reason = "nearest history frontier"
        if goal_kept or len(cands) or nearest is not None:
            return True, cands, nearest, reason, False
        codes = np.fromiter(u.frontiers, dtype=np.int64)
        claimed = len(self.others) > 0 and not np.all(
            coordination.unclaimed(_centers(codes, u.resolution), self.others, self.p.claim_radius_m)
        )
        # Nothing left but blacklisted regions that may be tried again: they are, before
        # exploration is called complete (the map may offer a path or a view now).
        retried = self.blacklist.retry() if not claimed and len(u.frontiers) else 0
        complete = (not claimed and not retried) if map_seen else None
        reason = (
            "every selectable frontier claimed by another vehicle"
            if claimed
            else "%d blacklisted regions lifted for another try" % retried
            if retried
            else "no selectable frontier"
        )
        return False, NO_CODES, None, reason, complete

    def _score(self, u, cands, nearest, reason, previous):
        """The best candidate by the strategy's score (or the nearest history cell) becomes the
        goal; returns (scores, its score, reason)."""
        scores, score = np.zeros(0), float("nan")
        if len(cands):
            counts = u.gain(cands)
            if counts is None:
                return scores, score, "goal kept: no information gain to be had"
            centers = _centers(cands, u.resolution)
            # What another vehicle's goal will see is no gain of this one's.
            unknown = np.asarray(counts[0], dtype=float) * (
                1.0 - coordination.seen_by_others(centers, self.others, self.p.sphere_radius_m)
            )
            scores = self.strategy.scores(unknown, counts[1], u.distances(centers), self.p.w1, self.p.w2)
            best = int(np.argmax(scores))
            self.goal, score = int(cands[best]), float(scores[best])
            if self.goal == previous:
                reason = "goal kept: it scores best"
        elif nearest is not None:
            self.goal = nearest
        return scores, score, reason

    def history(self, u):
        """The update's big clusters of all frontier cells (specks dropped), built once."""
        if self._history is None:
            self._history = clustering.BigClusters(
                u.frontiers, self.p.min_cluster_size, lambda codes: self.selectable(codes, u)
            )
        return self._history

    def selectable(self, codes, u):
        return self.selectable_mask(codes, u.resolution, u.position)

    def centers(self, codes, u):
        return _centers(codes, u.resolution)

    def new_map(self):
        """The server has a new map (reset, load, restart): what was learnt of the old one goes.
        Returns how many blacklisted regions were cleared."""
        n = len(self.blacklist)
        self.blacklist.clear()
        self.strategy.reset()
        return n

    def drop_goal(self, code=None):
        """No goal (paused), or none if the goal is code (given up)."""
        if code is None or self.goal == code:
            self.goal = None

    def drop_goal_if_blacklisted(self, resolution):
        """No goal if the goal lies in a blacklisted region (one added outside a decision)."""
        if self.goal is not None and not self.blacklist.allowed(_centers(self.goal, resolution))[0]:
            self.goal = None

    def give_up(self, frontiers, code, centre, resolution, reason):
        """A goal the navigation gave up (aborted or rejected it, for reason): its region is
        blacklisted (blacklist_radius_m, goal_retries), so is its frontier cluster when the camera
        could not see it (unseen_cluster), and it is no longer the goal. Returns the regions added
        ((centre, radius, retries) each), for the other vehicles."""
        radius = self.p.blacklist_radius_m
        regions = [(centre, radius, self.blacklist.add(centre, radius, self.p.goal_retries))]
        if frontiers is not None:
            regions += self.unseen_cluster(frontiers, code, resolution, reason)
        self.drop_goal(code)
        return regions

    def blacklist_region(self, centre, radius, reason, frontiers, resolution):
        """A region a caller blacklists (~blacklist): with a navigator's reason a goal given up,
        tried again as an aborted goal's region is; without one (a no-go zone) for good. Returns
        the cluster regions added with it (unseen_cluster). ValueError for a bad region."""
        self.blacklist.add(centre, radius, self.p.goal_retries if reason else 0)
        if frontiers is None:
            return []
        regions = self.unseen_cluster(
            frontiers, int(grid.codes_of(grid.keys_of(centre, resolution))[0]), resolution, reason
        )
        self.drop_goal_if_blacklisted(resolution)
        return regions

    def unseen_cluster(self, frontiers, code, resolution, reason):
        """With cannot_see_cluster_radius_m, a goal given up because the camera cannot see it
        (reason "cannot see ...", on either interface) blacklists its frontier cluster within that
        distance too (blacklist_cluster); the regions added."""
        reach = self.p.cannot_see_cluster_radius_m
        if not (reason or "").startswith("cannot see") or reach <= 0.0:
            return []
        return self.blacklist_cluster(frontiers, code, resolution, reach)

    def blacklist_cluster(self, frontiers, code, resolution, reach_m):
        """Blacklists the cells of code's frontier cluster within reach_m of it, in regions of
        blacklist_radius_m, each with goal_retries: a frontier the camera could not see from a
        view facing it lies most often in a gap between furniture and a wall, and so do the cells
        of its cluster next to it. Returns the regions added ((centre, radius, retries) each);
        none once the blacklist is full."""
        radius, regions = self.p.blacklist_radius_m, []
        points = _centers(clustering.connected_within(frontiers, code, resolution, reach_m), resolution)
        while len(points) and len(self.blacklist) < self.blacklist.max_regions:
            centre = points[0]
            regions.append(
                (centre, radius, self.blacklist.add(centre, radius, self.p.goal_retries, failed=False))
            )
            points = points[np.sum((points - centre) ** 2, axis=1) > radius**2]
        return regions

    def _check_progress(self, resolution, position, now):
        """Blacklists a goal that the robot has not come 0.1 m closer to for goal_timeout_s, however
        often it changed to other goals and back; returns the region (centre, radius, retries) if so."""
        if self.goal is None:
            return None
        c = _centers(np.array([self.goal]), resolution)[0]
        if not self.progress.failed(self.goal, c, float(np.linalg.norm(c - position)), now):
            return None
        retries = self.blacklist.add(c, self.p.blacklist_radius_m, self.p.goal_retries)
        self.goal = None
        return c, self.p.blacklist_radius_m, retries


class ReturnHome:
    """~return_home's state: the start (the robot's first pose: position, quaternion) and how
    the navigation ended the way back (outcome, a text; None while it has not)."""

    def __init__(self, enabled, tolerance_m):
        self.enabled, self.tolerance_m = enabled, tolerance_m
        self.start, self.outcome = None, None

    def saw(self, pose):
        """A pose of the robot: the first is the start."""
        if self.start is None:
            self.start = pose

    def state(self, complete, reason, position):
        """(state name, reason) after a decision (exploration_state); new frontiers forget how a
        way back ended."""
        if not complete:
            self.outcome = None
        distance = None if self.start is None else float(np.linalg.norm(position - self.start[0]))
        return exploration_state(complete, reason, self.enabled, self.outcome, distance, self.tolerance_m)


def exploration_state(complete, reason, return_home, home_outcome, distance_home_m, home_tolerance_m):
    """("exploring", "complete" or "returning", reason) after a decision on a map with known cells.
    With return_home, a complete exploration returns to the start until the robot is within
    home_tolerance_m of it (distance_home_m) or the navigation ended the way back (home_outcome,
    its text; None while it has not); new frontiers make it explore again."""
    if not complete:
        return "exploring", "frontiers to explore"
    if not return_home:
        return "complete", reason
    if home_outcome is not None:
        return "complete", home_outcome
    if distance_home_m is not None and distance_home_m <= home_tolerance_m:
        return "complete", "back at the start (%.2f m from it)" % distance_home_m
    return "returning", "exploration complete (%s)" % reason


def _unscored(goal, reason, complete, blacklisted, start):
    """A decision that scored no candidate (a goal held, or none left)."""
    return Decision(
        goal,
        float("nan"),
        reason,
        complete,
        NO_CODES,
        np.zeros(0),
        blacklisted,
        time.perf_counter() - start,
        0.0,
    )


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
