"""The decision layer on hand-built frontier sets: Eq. (1)'s argmax, depth-first order, the nearest
history fallback, goal persistence, the blacklist, goal timeouts and completion."""
import numpy as np
import pytest

from conftest import decision_params
from fbet.core import decision, grid

RES = 0.1
BASE = np.array([32768, 32768, 32768])
FAR = np.array([100.0, 100.0, 100.0])  # a robot far from every cell: every cell selectable


def params(**changes):
    return decision_params(**changes)


def cluster(x, n=3):
    """n frontier cells in a row along y at cell x (a cluster of n), as codes."""
    return [int(grid.codes_of(np.array([[x, y, 0]]) + BASE)[0]) for y in range(n)]


def center(code):
    return decision._centers(np.array([code]), RES)[0]


def frontiers(*clusters):
    return {c: 1 for cl in clusters for c in cl}


def gain_of(table):
    """A gain callable: the unknown share of each candidate from a {code: share} table."""

    def gain(codes):
        share = np.array([table.get(int(c), 0.0) for c in codes])
        return share * 100, np.full(len(codes), 100)

    return gain


def test_the_candidate_with_the_best_eq1_score_wins():
    a, b = cluster(0), cluster(20)
    s = decision.GoalSelector(params())
    position = center(a[1]) + [0.0, 0.0, 1.0]  # 1 m from a, about 2.2 m from b
    # b has more unknown space around it, by more than w2 times the extra distance
    d = s.decide(frontiers(a, b), a + b, RES, position, 0.0, gain_of({a[1]: 0.2, b[1]: 0.5}))
    assert d.goal == b[1] and d.reason == "best new frontier (Eq. 1)"
    assert d.score == pytest.approx(0.5 - 0.1 * np.linalg.norm(center(b[1]) - position))
    assert set(d.candidates) == {a[1], b[1]}  # one candidate per cluster: its central cell
    # With distance weighing more, the near one wins.
    s = decision.GoalSelector(params(w2=1.0))
    assert s.decide(frontiers(a, b), a + b, RES, position, 0.0, gain_of({a[1]: 0.2, b[1]: 0.5})).goal == a[1]


def test_new_frontiers_come_before_the_history():
    old, fresh = cluster(0), cluster(30)
    s = decision.GoalSelector(params())
    # The old cluster is nearer and has more unknown space, but only the new one is evaluated.
    d = s.decide(
        frontiers(old, fresh),
        fresh,
        RES,
        center(old[1]) + [0, 0, 1.0],
        0.0,
        gain_of({old[1]: 0.9, fresh[1]: 0.1}),
    )
    assert d.goal == fresh[1]


def test_without_new_frontiers_the_goal_stays_then_the_nearest_history_cell():
    a, b = cluster(0), cluster(30)
    s = decision.GoalSelector(params())
    s.decide(frontiers(a, b), b, RES, FAR, 0.0, gain_of({b[1]: 0.5}))
    assert s.goal == b[1]
    d = s.decide(frontiers(a, b), [], RES, center(a[1]) + [0, 0, 1.0], 1.0, gain_of({}))
    assert d.goal == b[1] and d.reason == "goal kept"
    # The goal's cluster is explored: the history cell nearest the robot becomes the goal.
    position = center(a[2]) + [0, 0.5, 1.0]
    d = s.decide(frontiers(a), [], RES, position, 2.0, gain_of({}))
    distances = [np.linalg.norm(center(c) - position) for c in a]
    assert d.goal == a[int(np.argmin(distances))] and d.reason == "nearest history frontier"
    assert d.complete is False


def test_the_goal_competes_with_new_candidates_and_keeps_its_place_when_it_scores_best():
    a, b = cluster(0), cluster(30)
    s = decision.GoalSelector(params(w2=0.0))  # the unknown share alone decides
    s.decide(frontiers(a), a, RES, FAR, 0.0, gain_of({a[1]: 0.6}))
    assert s.goal == a[1]
    d = s.decide(frontiers(a, b), b, RES, FAR, 1.0, gain_of({a[1]: 0.6, b[1]: 0.5}))
    assert a[1] in d.candidates and d.goal == a[1] and d.reason == "goal kept: it scores best"
    d = s.decide(frontiers(a, b), b, RES, FAR, 2.0, gain_of({a[1]: 0.6, b[1]: 0.8}))
    assert d.goal == b[1]


def test_specks_are_no_goals_and_do_not_hold_off_completion():
    speck = cluster(0, n=2)  # smaller than min_cluster_size
    s = decision.GoalSelector(params())
    d = s.decide(frontiers(speck), speck, RES, FAR, 0.0, gain_of({}))
    assert d.goal is None and d.complete is True and d.reason == "no selectable frontier"
    # An empty map is not explored: no verdict.
    assert s.decide({}, [], RES, FAR, 0.0, gain_of({}), map_seen=False).complete is None


def test_blacklisted_cells_and_cells_next_to_the_robot_are_no_goals():
    a, b = cluster(0), cluster(30)
    s = decision.GoalSelector(params())
    s.blacklist.add(center(b[1]), 0.5)
    d = s.decide(frontiers(a, b), a + b, RES, FAR, 0.0, gain_of({a[1]: 0.1, b[1]: 0.9}))
    assert d.goal == a[1]
    # The robot next to a: only b is left, and it is blacklisted: complete.
    d = s.decide(frontiers(a, b), [], RES, center(a[1]), 1.0, gain_of({}))
    assert d.goal is None and d.complete is True


def test_a_goal_without_progress_is_blacklisted_after_the_timeout():
    a, b = cluster(0), cluster(30)
    s = decision.GoalSelector(params(goal_timeout_s=10.0))
    position = center(a[1]) + [0, 0, 2.0]
    s.decide(frontiers(a, b), a + b, RES, position, 0.0, gain_of({a[1]: 0.9, b[1]: 0.1}))
    assert s.goal == a[1]
    # The clock of a goal starts when it is first checked (t = 1), at the next decision.
    for now in (1.0, 6.0, 11.0):
        assert s.decide(frontiers(a, b), [], RES, position, now, gain_of({})).blacklisted is None
    d = s.decide(frontiers(a, b), [], RES, position, 11.5, gain_of({}))
    assert np.allclose(d.blacklisted[0], center(a[1])) and d.blacklisted[1:] == (0.5, 0)
    assert d.goal == b[1]  # chosen anew, away from the blacklisted region
    # Coming 0.2 m closer a second is progress: no timeout for as long as it goes on.
    s = decision.GoalSelector(params(goal_timeout_s=10.0))
    s.decide(frontiers(a), a, RES, position, 0.0, gain_of({a[1]: 0.9}))
    for now in range(1, 25):
        step = center(a[1]) + [0, 0, 5.0 - 0.2 * now]
        assert s.decide(frontiers(a), [], RES, step, float(now), gain_of({})).blacklisted is None, now


def test_no_information_gain_keeps_the_goal():
    a, b = cluster(0), cluster(30)
    s = decision.GoalSelector(params())
    s.decide(frontiers(a), a, RES, FAR, 0.0, gain_of({a[1]: 0.5}))
    d = s.decide(frontiers(a, b), b, RES, FAR, 1.0, lambda codes: None)
    assert d.goal == a[1] and "no information gain" in d.reason


@pytest.mark.parametrize("strategy", ["nearest", "gain"])
def test_the_baselines_keep_their_goal_until_it_is_explored(strategy):
    a, b = cluster(0), cluster(30)
    s = decision.GoalSelector(params(strategy=strategy))
    position = center(a[1]) + [0, 0, 1.0]
    d = s.decide(frontiers(a, b), a + b, RES, position, 0.0, gain_of({a[1]: 0.2, b[1]: 0.9}))
    assert d.goal == (a[1] if strategy == "nearest" else b[1])
    first = d.goal
    # A new, better cluster does not take the goal over while the goal is a frontier.
    c = cluster(60)
    d = s.decide(frontiers(a, b, c), c, RES, center(c[1]) + [0, 0, 1.0], 1.0, gain_of({c[1]: 1.0}))
    assert d.goal == first


def test_paper_takes_the_best_new_candidate_without_weighing_the_goal():
    a, b, c = cluster(0), cluster(20), cluster(40)
    s = decision.GoalSelector(params(strategy="paper"))
    s.decide(frontiers(a, b), a + b, RES, FAR, 0.0, gain_of({a[1]: 0.9, b[1]: 0.1}))
    assert s.goal == a[1]
    # A new cluster comes: it is the only candidate, though the goal would score better.
    d = s.decide(frontiers(a, b, c), c, RES, FAR, 1.0, gain_of({a[1]: 0.9, c[1]: 0.1}))
    assert d.goal == c[1] and list(d.candidates) == [c[1]]
    assert d.score == pytest.approx(0.1 - 0.1 * np.linalg.norm(center(c[1]) - FAR))


def test_paper_takes_the_nearest_history_cell_at_every_update():
    a, b = cluster(0), cluster(30)
    s = decision.GoalSelector(params(strategy="paper"))
    s.decide(frontiers(a, b), b, RES, FAR, 0.0, gain_of({b[1]: 0.5}))
    assert s.goal == b[1]
    # No new frontier: not the goal kept (as fbet would), the history cell nearest the robot.
    position = center(a[0]) + [0, 0, 1.0]
    d = s.decide(frontiers(a, b), [], RES, position, 1.0, gain_of({}))
    assert d.goal == a[0] and d.reason == "nearest history frontier"
    position = center(b[2]) + [0, 0, 1.0]
    assert s.decide(frontiers(a, b), [], RES, position, 2.0, gain_of({})).goal == b[2]


def test_a_blacklist_or_the_blind_range_neither_splits_nor_shrinks_a_cluster():
    row = cluster(0, n=9)  # min_cluster_size 3 in params(): make it 7 here
    s = decision.GoalSelector(params(min_cluster_size=7))
    s.blacklist.add(center(row[4]), 0.15)  # the middle three cells
    d = s.decide(frontiers(row), row, RES, FAR, 0.0, gain_of({row[2]: 0.5, row[6]: 0.5}))
    assert d.goal in (row[2], row[6]) and len(d.candidates) == 1
    assert s.blacklist.allowed(center(d.goal)[None, :])[0]
    # The robot next to one end: the cells within min_goal_distance_m are no goals, but count.
    s = decision.GoalSelector(params(min_cluster_size=9))
    d = s.decide(frontiers(row), row, RES, center(row[0]) + [0, 0, 0.3], 0.0, gain_of({}))
    assert len(d.candidates) == 1 and d.complete is False
    # Without new frontiers, the nearest history cell of the whole cluster.
    d = s.decide(frontiers(row), [], RES, center(row[0]) + [0, 0, 0.3], 1.0, gain_of({}))
    assert d.goal is not None and np.linalg.norm(center(d.goal) - center(row[0]) - [0, 0, 0.3]) >= 0.5


def test_with_keep_goal_the_goal_stays_while_it_is_a_frontier_of_a_big_cluster():
    a, b = cluster(0), cluster(30)
    s = decision.GoalSelector(params(keep_goal=True))
    s.decide(frontiers(a), a, RES, FAR, 0.0, gain_of({a[1]: 0.5}))
    assert s.goal == a[1]
    d = s.decide(frontiers(a, b), b, RES, FAR, 1.0, gain_of({a[1]: 0.5, b[1]: 0.9}))
    assert d.goal == a[1] and d.reason == "goal kept: still a frontier" and d.complete is False
    # The goal cell seen (no longer a frontier): the best new candidate.
    rest = [a[0], a[2]]
    d = s.decide(frontiers(rest, b), b, RES, FAR, 2.0, gain_of({b[1]: 0.9}))
    assert d.goal == b[1] and d.score == pytest.approx(0.9 - 0.1 * np.linalg.norm(center(b[1]) - FAR))
    # Its cluster shrunk below min_cluster_size: the nearest cell of a big cluster instead.
    c = cluster(60)
    d = s.decide(frontiers([b[1]], c), [], RES, FAR, 3.0, gain_of({}))
    assert d.goal in c
    # Blacklisted: a new goal at once.
    s.blacklist.add(center(d.goal), 0.5)
    d = s.decide(frontiers(a, c), [], RES, FAR, 4.0, gain_of({}))
    assert d.goal in a


def test_without_keep_goal_a_better_new_candidate_replaces_the_goal():
    a, b = cluster(0), cluster(30)
    s = decision.GoalSelector(params(keep_goal=False, w2=0.0))
    s.decide(frontiers(a), a, RES, FAR, 0.0, gain_of({a[1]: 0.5}))
    d = s.decide(frontiers(a, b), b, RES, FAR, 1.0, gain_of({a[1]: 0.5, b[1]: 0.6}))
    assert d.goal == b[1] and d.score == pytest.approx(0.6)
    d = s.decide(frontiers(a, b), [], RES, FAR, 2.0, gain_of({}))
    assert d.goal == b[1] and d.reason == "goal kept"


def test_a_goal_is_held_for_min_goal_hold_s_and_what_came_meanwhile_competes_then():
    a, b, c = cluster(0), cluster(30), cluster(60)
    s = decision.GoalSelector(params(w2=0.0, min_goal_hold_s=2.0))
    s.decide(frontiers(a), a, RES, FAR, 0.0, gain_of({a[1]: 0.5}))
    gains = gain_of({a[1]: 0.5, b[1]: 0.9, c[1]: 0.6})
    # b is better, but new while the goal is held: the goal stays.
    d = s.decide(frontiers(a, b), b, RES, FAR, 1.0, gains)
    assert d.goal == a[1] and d.reason == "goal kept: still a frontier"
    # The hold over, b (new one update ago) competes with the goal and c (new now) and wins.
    d = s.decide(frontiers(a, b, c), c, RES, FAR, 2.5, gains)
    assert d.goal == b[1] and set(d.candidates) == {a[1], b[1], c[1]}
    # A new goal is held in its turn; one that stops being a frontier is not.
    assert s.decide(frontiers(a, b, c), [], RES, FAR, 3.0, gains).goal == b[1]
    d = s.decide(frontiers(a, c), c, RES, FAR, 3.5, gains)
    assert d.goal == c[1] and d.reason == "best new frontier (Eq. 1)"


def test_a_goal_seen_moves_to_the_nearest_frontier_cell_within_goal_shift_radius_m():
    a, b = cluster(0, n=9), cluster(30)
    gains = gain_of({a[4]: 0.9, b[1]: 0.1})
    for radius, seen, expected in (
        (0.5, a[:4] + a[5:], (a[3], a[5])),
        (0.0, a[:4] + a[5:], (b[1],)),
        (0.15, a[:3] + a[6:], (b[1],)),
        (0.25, a[:2] + a[6:7], (b[1],)),
    ):
        s = decision.GoalSelector(params(min_goal_hold_s=2.0, goal_shift_radius_m=radius))
        assert s.decide(frontiers(a), a, RES, FAR, 0.0, gains).goal == a[4]
        # The goal cell is seen and b is new. Within the radius, the goal moves to the nearest
        # cell of a big cluster (a[3] and a[5] are as near); without one there (off, the
        # nearest 0.2 m away, a single cell), b wins.
        assert s.decide(frontiers(seen, b), b, RES, FAR, 1.0, gains).goal in expected


def test_when_nothing_else_is_left_blacklisted_regions_are_tried_again_then_for_good():
    a = cluster(0)
    s = decision.GoalSelector(params(goal_retries=1))
    s.blacklist.add(center(a[1]), 0.5, retries=1)  # e.g. a goal the navigation gave up
    d = s.decide(frontiers(a), [], RES, FAR, 0.0, gain_of({}))
    assert d.goal is None and d.complete is False and "lifted" in d.reason
    d = s.decide(frontiers(a), [], RES, FAR, 1.0, gain_of({}))
    assert d.goal in a  # tried again
    s.blacklist.add(center(d.goal), 0.5, retries=1)  # failed again: no retry left
    d = s.decide(frontiers(a), [], RES, FAR, 2.0, gain_of({}))
    assert d.goal is None and d.complete is True
    # Regions of the ~blacklist service (no retries) are for good from the start.
    s = decision.GoalSelector(params(goal_retries=1))
    s.blacklist.add(center(a[1]), 0.5)
    assert s.decide(frontiers(a), [], RES, FAR, 0.0, gain_of({})).complete is True


def strip(x, y0, n, z=0):
    """n frontier cells in a row along y from cell (x, y0, z), as codes."""
    return [int(grid.codes_of(np.array([[x, y, z]]) + BASE)[0]) for y in range(y0, y0 + n)]


def test_a_search_within_reach_stays_in_the_cluster_and_the_ball():
    from fbet.core import clustering

    line = strip(0, 0, 40)  # 4 m along y
    hook = strip(2, 0, 40)  # 0.2 m beside it, joined to it only at its far end, 4 m away
    joint = [int(grid.codes_of(np.array([[1, 39, 0]]) + BASE)[0])]
    members = set(line + hook + joint)
    got = clustering.connected_within(members, line[20], RES, 1.45)
    np.testing.assert_array_equal(got, sorted(line[6:35]))  # 14 cells either way, not the hook
    assert set(clustering.connected_within(members, line[20], RES, 10.0)) == members
    assert list(clustering.connected_within(members, line[20], RES, 0.0)) == [line[20]]


def test_a_goal_the_camera_cannot_see_blacklists_its_cluster_nearby():
    gap = strip(0, 0, 60)  # a strip along a wall, 6 m
    beside = strip(15, 25, 10)  # another frontier 1.5 m away, not joined to it
    s = decision.GoalSelector(params(goal_retries=2))
    regions = s.blacklist_cluster(frontiers(gap, beside), gap[30], RES, 1.45)
    assert len(regions) >= 3 and all(r == 0.5 and retries == 2 for _, r, retries in regions)
    assert not s.selectable_mask(np.array(gap[16:45]), RES, FAR).any()
    # Beyond the reach and a region's radius, the strip stays goals, and so does the other frontier.
    assert s.selectable_mask(np.array(gap[:10] + gap[51:] + beside), RES, FAR).all()


def test_after_a_retry_the_cluster_of_a_goal_that_failed_again_keeps_its_retries():
    # The strip was blacklisted once and lifted; a goal in it fails again (no retry left), and
    # the cells around it, which did not fail themselves, may be tried again.
    gap = strip(0, 0, 60)
    s = decision.GoalSelector(params(goal_retries=1))
    for y in range(0, 60, 5):
        s.blacklist.add(center(gap[y]), 0.5, retries=1)
    assert s.blacklist.retry() == 12
    assert s.blacklist.add(center(gap[30]), 0.5, retries=1) == 0  # the goal itself: failed again
    regions = s.blacklist_cluster(frontiers(gap), gap[30], RES, 1.45)
    assert regions and all(retries == 1 for _, _, retries in regions)
    # Nothing else left: they are lifted again, the goal's region is not.
    assert s.blacklist.retry() == len(regions)
    assert not s.selectable_mask(np.array([gap[30]]), RES, FAR)[0]


def test_a_full_blacklist_takes_no_cluster():
    gap = strip(0, 0, 40)
    s = decision.GoalSelector(params())
    s.blacklist.max_regions = 1
    s.blacklist.add(FAR, 0.5)
    assert s.blacklist_cluster(frontiers(gap), gap[20], RES, 1.5) == []
    assert len(s.blacklist) == 1


def test_poor_frontiers_wait_while_richer_ones_are_left():
    near, far = cluster(0), cluster(40)
    robot = center(near[1]) + [0, 0, 1.0]
    # New frontiers: Eq. (1) with a heavy distance term would take the near one, which has too
    # little unknown space around it.
    s = decision.GoalSelector(params(w2=1.0, min_gain_fraction=0.1))
    d = s.decide(frontiers(near, far), near + far, RES, robot, 0.0, gain_of({near[1]: 0.05, far[1]: 0.3}))
    assert d.goal == far[1]
    # The history: the nearest cell whose sphere is rich enough, not the nearest cell.
    s = decision.GoalSelector(params(min_gain_fraction=0.1))
    rich = {c: 0.5 for c in far}
    d = s.decide(frontiers(near, far), [], RES, robot, 0.0, gain_of({**{c: 0.05 for c in near}, **rich}))
    assert d.goal in far and d.reason == "nearest history frontier"
    assert not s.strategy.deferred.allowed(center(near[1])[None])[0]  # looked at once for the run
    # Nothing rich is left: the nearest cell after all, and exploration goes on.
    s = decision.GoalSelector(params(min_gain_fraction=0.1))
    d = s.decide(frontiers(near, far), [], RES, robot, 0.0, gain_of({}))
    distances = [np.linalg.norm(center(c) - robot) for c in near]
    assert d.goal == near[int(np.argmin(distances))] and d.complete is False
    # Off (0), the nearest cell whatever its gain.
    s = decision.GoalSelector(params())
    assert s.decide(frontiers(near, far), [], RES, robot, 0.0, gain_of(rich)).goal in near


def test_poor_regions_set_aside_survive_a_larger_sphere():
    near, far = cluster(0), cluster(40)
    robot = center(near[1]) + [0, 0, 1.0]
    s = decision.GoalSelector(params(min_gain_fraction=0.1, sphere_radius_m=0.5))
    s.decide(frontiers(near, far), [], RES, robot, 0.0, gain_of({c: 0.5 for c in far}))
    assert not s.strategy.deferred.allowed(center(near[1])[None])[0]
    s.p = params(min_gain_fraction=0.1, sphere_radius_m=4.0)  # reconfigured: regions of 2 m
    other = cluster(20)  # far has gone; only poor cells are left, and they are set aside
    d = s.decide(frontiers(other), [], RES, robot, 1.0, gain_of({}))
    assert d.goal in other and d.complete is False
    assert not s.strategy.deferred.allowed(center(other[1])[None])[0]


def test_a_strategy_added_from_outside_plugs_into_the_shared_infrastructure():
    """A strategy is a class answering the interface's questions; blacklist and completion stay
    the selector's."""
    from fbet.core import strategies

    class Farthest(strategies.ClusterCentres):
        def scores(self, unknown, total, distances, w1, w2):
            return np.asarray(distances, dtype=float)

    near, far = cluster(0), cluster(40)
    s = decision.GoalSelector(params(strategy="nearest"))
    s.strategy = Farthest()
    robot = center(near[1]) + [0, 0, 1.0]
    d = s.decide(frontiers(near, far), near + far, RES, robot, 0.0, gain_of({}))
    assert d.goal in far and d.reason == "best cluster centre (nearest)"
    s.blacklist.add(center(far[1]), 0.5)
    s.drop_goal_if_blacklisted(RES)
    assert s.goal is None
    d = s.decide(frontiers(near, far), [], RES, robot, 1.0, gain_of({}))
    assert d.goal in near
    assert set(strategies.NAMES) == {"fbet", "paper", "nearest", "gain", "tour"}
    with pytest.raises(ValueError, match="strategy must be one of"):
        strategies.make("farthest")


def test_a_new_map_forgets_the_blacklist_and_the_regions_set_aside():
    near, far = cluster(0), cluster(40)
    robot = center(near[1]) + [0, 0, 1.0]
    s = decision.GoalSelector(params(min_gain_fraction=0.1))
    s.decide(frontiers(near, far), [], RES, robot, 0.0, gain_of({c: 0.5 for c in far}))
    s.blacklist.add(center(far[1]), 0.5)
    assert not s.strategy.deferred.allowed(center(near[1])[None])[0]
    assert s.new_map() == 1
    assert len(s.blacklist) == 0 and s.strategy.deferred.allowed(center(near[1])[None])[0]


@pytest.mark.parametrize(
    "complete, return_home, outcome, distance, expected",
    [
        (False, True, None, 5.0, ("exploring", "frontiers to explore")),
        (True, False, None, 5.0, ("complete", "no selectable frontier")),
        (True, True, None, 5.0, ("returning", "exploration complete (no selectable frontier)")),
        (True, True, None, 0.2, ("complete", "back at the start (0.20 m from it)")),
        (
            True,
            True,
            "could not return to the start: blocked",
            5.0,
            ("complete", "could not return to the start: blocked"),
        ),
    ],
)
def test_exploration_state_with_and_without_the_way_home(complete, return_home, outcome, distance, expected):
    got = decision.exploration_state(complete, "no selectable frontier", return_home, outcome, distance, 0.3)
    assert got == expected
