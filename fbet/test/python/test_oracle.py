"""The oracle of the benchmarks: greedy views that see 95 % of what can be seen, and a tour
through them, on the small room."""
import numpy as np

from fbet.bench import oracle
from fbet.sim import world as world_mod


def test_greedy_views_cover_the_share_asked_for():
    seen = [np.array([0, 1, 2, 3]), np.array([3, 4]), np.array([5]), np.array([0, 1])]
    chosen, covered = oracle.choose_views(seen, 0.8)
    assert chosen[0] == 0 and covered >= 0.8
    assert oracle.choose_views(seen, 1.0)[1] == 1.0


def test_the_small_room_oracle_sees_95_percent_in_a_short_tour():
    r = oracle.oracle(world_mod.load_world("small_room"))
    assert r["covered"] >= 0.95
    assert 1 <= r["views"] < r["candidates"]
    # The room is 4 x 3 m: a few views and some metres of flight at 0.5 m/s, turns at 0.75 rad/s.
    assert 2.0 < r["time_s"] < 60.0
