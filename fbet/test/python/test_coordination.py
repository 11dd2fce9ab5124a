"""The coordination rule of several vehicles on hand-built goal sets: claims and their lapse,
claimed cells, the utility reduction, who yields, and decisions with other vehicles' goals."""
import numpy as np
import pytest

from fbet.core import coordination, decision
from test_decision import FAR, RES, center, cluster, frontiers, gain_of, params


def test_claims_lapse_are_withdrawn_and_stay_bounded():
    c = coordination.Claims("mav_b", timeout_s=5.0, max_vehicles=2)
    assert not c.heard("mav_b", [0, 0, 0], 0.0)  # its own
    assert not c.heard("mav_a", [np.nan, 0, 0], 0.0)
    assert c.heard("mav_a", [1, 2, 3], 0.0) and c.heard("mav_c", [4, 5, 6], 1.0)
    assert not c.heard("mav_d", [7, 8, 9], 1.0)  # one vehicle too many
    ids, goals = c.active(4.0)
    assert ids == ["mav_a", "mav_c"] and goals.tolist() == [[1, 2, 3], [4, 5, 6]]
    ids, _ = c.active(5.5)  # mav_a silent for more than 5 s: its claim lapsed
    assert ids == ["mav_c"]
    assert c.heard("mav_c", None, 6.0)  # no goal any more
    assert c.active(6.0)[0] == [] and c.heard("mav_d", [7, 8, 9], 6.0)
    c.clear()  # time went back
    assert c.active(0.0)[0] == []


def test_claimed_cells_and_the_share_others_will_see():
    goals = np.array([[0.0, 0.0, 0.0]])
    points = np.array([[0.5, 0, 0], [1.5, 0, 0], [3.0, 0, 0], [0.0, 0, 0]])
    assert coordination.unclaimed(points, goals, 1.0).tolist() == [False, True, True, False]
    assert coordination.unclaimed(points, np.zeros((0, 3)), 1.0).all()
    share = coordination.seen_by_others(points, goals, 1.0)
    assert share[3] == pytest.approx(1.0) and share[2] == 0.0  # the same sphere; 3 m > 2 r apart
    # Two unit spheres 1 m apart share 5 pi / 12 of the 4 pi / 3 of one: 5/16.
    assert share[0] > share[1] > 0 and coordination.seen_by_others([[1, 0, 0]], goals, 1.0)[
        0
    ] == pytest.approx(5 / 16)
    assert coordination.seen_by_others(points, np.array([[0, 0, 0], [0.1, 0, 0]]), 1.0)[3] == 1.0  # capped


def test_of_two_close_goals_exactly_one_vehicle_yields():
    a, b = np.array([0.0, 0, 0]), np.array([0.5, 0, 0])
    assert coordination.yields("mav_b", b, ["mav_a"], a[None, :], 1.0)
    assert not coordination.yields("mav_a", a, ["mav_b"], b[None, :], 1.0)
    assert not coordination.yields("mav_b", b + [2, 0, 0], ["mav_a"], a[None, :], 1.0)  # far enough


def test_a_vehicle_takes_no_goal_another_claims_and_gives_up_one_it_must():
    near, far = cluster(0), cluster(40)  # 4 m apart
    s = decision.GoalSelector(params(w2=0.0))
    # Without the others, the better candidate (near); claimed by mav_a, the other one.
    d = s.decide(
        frontiers(near, far),
        near + far,
        RES,
        FAR,
        0.0,
        gain_of({near[1]: 0.9, far[1]: 0.5}),
        others=(["mav_a"], center(near[1])[None, :]),
    )
    assert d.goal == far[1]
    # The claim lapses (no others): the better one again.
    d = s.decide(frontiers(near, far), near + far, RES, FAR, 1.0, gain_of({near[1]: 0.9, far[1]: 0.5}))
    assert d.goal == near[1]
    # mav_a (sorting first) picks a goal next to it: this vehicle gives it up.
    d = s.decide(
        frontiers(near, far), [], RES, FAR, 2.0, gain_of({}), others=(["mav_a"], center(near[0])[None, :])
    )
    assert d.goal in far
    # Every frontier claimed: no goal, and exploration is not complete.
    d = s.decide(
        frontiers(near), [], RES, FAR, 3.0, gain_of({}), others=(["mav_a"], center(near[1])[None, :])
    )
    assert d.goal is None and d.complete is False and "claimed" in d.reason


def test_the_gain_others_will_see_does_not_count():
    a, b = cluster(0), cluster(40)
    s = decision.GoalSelector(params(w2=0.0, claim_radius_m=0.5, sphere_radius_m=1.5))
    # a scores higher alone, but another vehicle's goal 1 m away will see most of its sphere.
    other = center(a[1]) + [0, -1.0, 0]
    d = s.decide(
        frontiers(a, b),
        a + b,
        RES,
        FAR,
        0.0,
        gain_of({a[1]: 0.8, b[1]: 0.6}),
        others=(["mav_a"], other[None, :]),
    )
    assert d.goal == b[1]
    share = coordination.seen_by_others(center(a[1])[None, :], other[None, :], 1.5)[0]
    assert sorted(d.scores.tolist()) == pytest.approx(sorted([0.8 * (1 - share), 0.6]))


def test_a_region_heard_twice_is_blacklisted_once_with_the_fewer_retries():
    s = decision.GoalSelector(params())
    assert s.blacklist.add([1, 2, 3], 0.5, 2) == 2
    assert s.blacklist.add([1, 2, 3], 0.5, 1) == 1 and len(s.blacklist) == 1
    assert s.blacklist.add([1, 2, 3], 0.5, 5) == 1  # not more than it had
    assert s.blacklist.add([1, 2, 3], 0.7, 0) == 0 and len(s.blacklist) == 2  # another radius: another region
    assert s.blacklist.retry() == 1 and len(s.blacklist) == 1
    assert s.blacklist.add([1, 2, 3], 0.5, 1) == 0  # failed again after its retry
