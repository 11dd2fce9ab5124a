"""The tour strategy: its open-tour solver against exact solutions on small instances, and the
goal it picks where the nearest frontier is the wrong way to start."""
import itertools

import numpy as np

from conftest import decision_params
from fbet.core import decision, grid, strategies

RES = 0.1
BASE = np.array([32768, 32768, 32768])


def cost(tour, start, between):
    return start[tour[0]] + sum(between[a, b] for a, b in zip(tour[:-1], tour[1:]))


def test_the_open_tour_is_near_the_exact_one_on_small_instances():
    rng = np.random.default_rng(0)
    ratios = []
    for _ in range(200):
        n = int(rng.integers(2, 8))
        points = rng.uniform(0, 10, size=(n, 3))
        robot = rng.uniform(0, 10, size=3)
        yaws = rng.uniform(-np.pi, np.pi, size=n)
        between = strategies.travel_times(points, yaws, 0.5, 0.75)
        start = np.linalg.norm(points - robot, axis=1) / 0.5
        tour = strategies.open_tour(start, between)
        assert sorted(tour.tolist()) == list(range(n))
        best = min(cost(p, start, between) for p in itertools.permutations(range(n)))
        ratios.append(cost(tour, start, between) / best)
    # Nearest neighbour and 2-opt: exact on most instances, never far off.
    assert np.median(ratios) <= 1.0 + 1e-9
    assert np.percentile(ratios, 90) <= 1.05
    assert max(ratios) <= 1.3


def cluster(x):
    """A frontier cluster of 3 cells in a row along y at cell x."""
    return [int(grid.codes_of(np.array([[x, y, 0]]) + BASE)[0]) for y in range(3)]


def test_the_tour_starts_the_other_way_when_that_is_shorter():
    """Clusters 1.0 m to the right, 1.1 m to the left and 2 and 3 m to the right: the nearest
    frontier goes right first and must come back; the tour takes the left one first."""
    clusters = [cluster(10), cluster(-11), cluster(20), cluster(30)]
    frontiers = {c: 1 for cl in clusters for c in cl}
    position = (BASE - grid.KEY_OFFSET + np.array([0.5, 1.5, 0.5])) * RES

    def gain(codes):
        return np.full(len(codes), 10), np.full(len(codes), 100)

    goals = {}
    for name in ("nearest", "tour"):
        selector = decision.GoalSelector(decision_params(strategy=name))
        goals[name] = selector.decide(frontiers, [], RES, position, 0.0, gain).goal
    assert goals["nearest"] in clusters[0]
    assert goals["tour"] in clusters[1]
