import numpy as np
import pytest

from conftest import random_octree
from fbet.core import clustering, evaluation, frontier, grid, strategies

RES = 0.1
BASE = np.array([32768, 32768, 32768])


def code(x, y, z):
    return int(grid.codes_of(np.array([[x, y, z]]) + BASE)[0])


def neighbor_states(cells, codes):
    nb = frontier.neighbor_codes(codes)
    return np.array([[cells.get(c, frontier.UNKNOWN) for c in row] for row in nb.tolist()], dtype=np.uint8)


def step(tracker, cells, changes):
    """Apply {code: new state} to the map `cells` and to the tracker, as fbet_frontier does."""
    codes = np.array(list(changes.keys()), dtype=np.int64)
    states = np.array(list(changes.values()), dtype=np.uint8)
    cells.update(changes)
    check = tracker.cells_to_check(codes, states)
    return tracker.apply(codes, states, check, neighbor_states(cells, check).ravel())


def test_a_free_cell_with_an_unknown_neighbour_is_a_frontier():
    cells = {code(0, 0, 0): frontier.FREE, code(1, 0, 0): frontier.FREE}
    # Surround (0, 0, 0) with known cells except one: still a frontier, with exactly that bit.
    for dx, dy, dz in frontier.OFFSETS.tolist():
        if (dx, dy, dz) != (-1, 0, 0):
            cells.setdefault(code(dx, dy, dz), frontier.OCCUPIED)
    found = frontier.full_frontiers(np.array(list(cells)), np.array(list(cells.values())), RES)
    n = [tuple(o) for o in frontier.OFFSETS.tolist()].index((-1, 0, 0))
    assert found[code(0, 0, 0)] == 1 << n
    cells[code(-1, 0, 0)] = frontier.OCCUPIED
    found = frontier.full_frontiers(np.array(list(cells)), np.array(list(cells.values())), RES)
    assert code(0, 0, 0) not in found
    assert code(1, 0, 0) in found  # it still borders unknown space
    # Occupied cells are never frontiers.
    assert all(cells[c] == frontier.FREE for c in found)


def test_unknown_beyond_the_bounds_makes_no_frontier():
    # (0, 0, 0) on the box's face x = 0: its unknown neighbours at x < 0 lie outside.
    cells = {code(0, 0, 0): frontier.FREE}
    for dx, dy, dz in frontier.OFFSETS.tolist():
        if dx >= 0:
            cells[code(dx, dy, dz)] = frontier.OCCUPIED
    codes, states = np.array(list(cells)), np.array(list(cells.values()))
    bounds = [0.0, -0.5, -0.5, 0.5, 0.5, 0.5]
    assert code(0, 0, 0) in frontier.full_frontiers(codes, states, RES)
    assert frontier.full_frontiers(codes, states, RES, bounds) == {}
    tracker = frontier.FrontierTracker(RES, bounds)
    assert len(step(tracker, {}, cells)) == 0
    # An unknown neighbour inside the box makes it a frontier again.
    del cells[code(1, 1, 1)]
    n = [tuple(o) for o in frontier.OFFSETS.tolist()].index((1, 1, 1))
    assert frontier.full_frontiers(np.array(list(cells)), np.array(list(cells.values())), RES, bounds) == {
        code(0, 0, 0): 1 << n
    }


def test_the_original_rule_also_needs_a_free_neighbour():
    cells = {code(0, 0, 0): frontier.FREE}
    codes, states = np.array(list(cells)), np.array(list(cells.values()))
    assert code(0, 0, 0) in frontier.full_frontiers(codes, states, RES)
    assert frontier.full_frontiers(codes, states, RES, require_free_neighbor=True) == {}


@pytest.mark.parametrize("require_free_neighbor", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_incremental_update_equals_full_recomputation(seed, require_free_neighbor):
    """The invariant: after every batch of changes, the tracked set equals a recomputation over the
    whole map, on random maps that grow and flip cells between free and occupied, with either
    frontier rule; and a tracker rebuilt from the whole map at every batch (a client the server
    forgot) finds the same frontiers new."""
    rng = np.random.default_rng(seed)
    bounds = None if seed % 2 else [-0.75, -0.75, -0.35, 0.75, 0.75, 0.35]
    tracker = frontier.FrontierTracker(RES, bounds, require_free_neighbor)
    rebuilt = frontier.FrontierTracker(RES, bounds, require_free_neighbor)
    cells = {}
    for _ in range(25):
        changes = {}
        centre = rng.integers(-6, 7, size=3)
        for offset in rng.integers(-3, 4, size=(rng.integers(1, 60), 3)):
            c = code(*(centre + offset))
            old = cells.get(c, frontier.UNKNOWN)
            new = int(rng.choice([frontier.FREE, frontier.OCCUPIED], p=[0.8, 0.2]))
            if new != old:
                changes[c] = new
        new = step(tracker, cells, changes)
        expected = frontier.full_frontiers(
            np.array(list(cells)), np.array(list(cells.values())), RES, bounds, require_free_neighbor
        )
        assert tracker.frontiers == expected
        assert sorted(
            rebuilt.rebuild(np.array(list(cells)), np.array(list(cells.values()))).tolist()
        ) == sorted(new.tolist())
        assert rebuilt.frontiers == expected


def test_a_neighbour_turning_free_again_makes_a_frontier_under_the_original_rule():
    """F free, then F occupied, then F free again: with require_free_neighbor its free neighbour
    G (unknown neighbours, but no free one while F is occupied) must come back as a frontier."""
    tracker = frontier.FrontierTracker(RES, require_free_neighbor=True)
    cells = {}
    f, g = code(0, 0, 0), code(1, 0, 0)
    step(tracker, cells, {f: frontier.FREE, g: frontier.FREE})
    assert set(tracker.frontiers) == {f, g}
    step(tracker, cells, {f: frontier.OCCUPIED})
    assert set(tracker.frontiers) == set()
    new = step(tracker, cells, {f: frontier.FREE})
    assert set(tracker.frontiers) == {f, g} and set(new.tolist()) == {f, g}


@pytest.mark.parametrize("bounds", [None, [-0.35, -0.35, -0.35, 0.75, 0.35, 0.35]])
def test_leaves_give_the_frontiers_of_their_cells(bounds):
    """A full answer's pruned leaves give the same frontiers as the cells they hold."""
    rng = np.random.default_rng(1)
    base = grid.KEY_OFFSET
    keys = np.array(
        [
            [base - 4, base - 4, base - 4],
            [base, base - 4, base - 4],
            [base - 4, base, base],
            [base + 4, base, base],
        ]
    )
    sizes = np.array([4, 4, 2, 1])
    states = np.array([frontier.FREE, frontier.OCCUPIED, frontier.FREE, frontier.FREE], dtype=np.uint8)
    extra = np.unique(rng.integers(-3, 3, size=(40, 3)), axis=0) + base + 8  # cells beside the leaves
    keys = np.vstack([keys, extra])
    sizes = np.append(sizes, np.ones(len(extra), dtype=np.int64))
    states = np.append(states, rng.choice([frontier.FREE, frontier.OCCUPIED], size=len(extra)))
    cell_keys, cell_states = grid.expand_leaves(keys, sizes, states)
    for rule in (False, True):
        by_cells = frontier.full_frontiers(grid.codes_of(cell_keys), cell_states, RES, bounds, rule)
        tracker = frontier.FrontierTracker(RES, bounds, rule)
        tracker.rebuild(grid.codes_of(keys), states, sizes)
        assert tracker.frontiers == by_cells
        assert len(by_cells) > 0


def test_a_hostile_map_is_refused_not_expanded():
    """Eight free leaves of 2^45 cells each (a 20-byte .bt): no dense grid of that size is made."""
    keys = np.array([[x, y, z] for x in (0, 32768) for y in (0, 32768) for z in (0, 32768)])
    with pytest.raises(ValueError, match="bounds"):
        frontier.full_frontiers(grid.codes_of(keys), np.full(8, frontier.FREE), RES, sizes=np.full(8, 32768))
    # Within bounds, only the box is painted: the frontiers are the box's free cells next to the
    # unknown... of which there is none inside the box.
    assert (
        frontier.full_frontiers(
            grid.codes_of(keys), np.full(8, frontier.FREE), RES, [0, 0, 0, 1, 1, 1], sizes=np.full(8, 32768)
        )
        == {}
    )


def test_paint_leaves_clips_to_the_array():
    target = np.zeros((4, 4, 4), dtype=np.uint8)
    grid.paint_leaves(
        target,
        np.array([10, 10, 10]),
        np.array([[8, 8, 8], [13, 10, 10], [10, 10, 13]]),
        np.array([4, 1, 16]),
        np.array([1, 2, 3]),
    )
    assert target[:2, :2, :2].tolist() == np.ones((2, 2, 2)).tolist()
    assert target[3, 0, 0] == 2
    assert np.all(target[:, :, 3] == 3)
    assert np.count_nonzero(target) == 8 + 1 + 16


def test_rebuild_and_new_frontiers():
    tracker = frontier.FrontierTracker(RES)
    cells = {code(x, 0, 0): frontier.FREE for x in range(3)}
    new = tracker.rebuild(np.array(list(cells)), np.array(list(cells.values())))
    assert sorted(new.tolist()) == sorted(cells)
    new = step(tracker, cells, {code(3, 0, 0): frontier.FREE})
    assert new.tolist() == [code(3, 0, 0)]
    # The whole map again (the server forgot this client): only what changed since is new.
    cells[code(4, 0, 0)] = frontier.FREE
    new = tracker.rebuild(np.array(list(cells)), np.array(list(cells.values())))
    assert new.tolist() == [code(4, 0, 0)] and sorted(tracker.frontiers) == sorted(cells)
    with pytest.raises(ValueError, match="rebuild"):
        tracker.cells_to_check(np.array([code(0, 0, 0)]), np.array([frontier.UNKNOWN]))


def test_cost_follows_the_change_not_the_map():
    """A change far from every frontier checks only itself."""
    tracker = frontier.FrontierTracker(RES)
    cells = {code(x, y, 0): frontier.FREE for x in range(40) for y in range(40)}
    tracker.rebuild(np.array(list(cells)), np.array(list(cells.values())))
    check = tracker.cells_to_check(np.array([code(100, 100, 100)]), np.array([frontier.FREE]))
    assert check.tolist() == [code(100, 100, 100)]


def reference_components(codes):
    """Depth-first search over 26-neighbours, as the paper's Algorithm 2."""
    remaining = set(codes)
    count = 0
    while remaining:
        stack = [remaining.pop()]
        count += 1
        while stack:
            c = stack.pop()
            for n in (c + frontier.CODE_OFFSETS).tolist():
                if n in remaining:
                    remaining.remove(n)
                    stack.append(n)
    return count


@pytest.mark.parametrize("seed", range(5))
def test_clusters_match_a_depth_first_search(seed):
    rng = np.random.default_rng(seed)
    keys = np.unique(rng.integers(0, 15, size=(300, 3)), axis=0) + BASE
    codes = grid.codes_of(keys)
    labels = clustering.clusters(codes)
    assert len(np.unique(labels)) == reference_components(codes.tolist())
    # Cells in one component share a label: neighbours always agree.
    index = {c: i for i, c in enumerate(codes.tolist())}
    for i, c in enumerate(codes.tolist()):
        for n in (c + frontier.CODE_OFFSETS).tolist():
            if n in index:
                assert labels[index[n]] == labels[i]


def test_candidate_is_the_member_nearest_the_centroid():
    # An L: its centroid lies off the cells; the candidate must be a member.
    arm = [(x, 0, 0) for x in range(6)] + [(0, y, 0) for y in range(1, 6)]
    speck = [(20, 20, 20)]
    codes = np.array([code(*c) for c in arm + speck], dtype=np.int64)
    cands, sizes = clustering.candidates(codes, RES, min_size=2)
    assert sizes.tolist() == [11]
    centroid = np.mean(np.array(arm, dtype=float), axis=0)
    d = np.linalg.norm(np.array(arm) - centroid, axis=1)
    nearest = {code(*a) for a, di in zip(arm, d) if di <= d.min() + 1e-9}
    assert cands[0] in nearest
    assert len(clustering.candidates(codes, RES, min_size=1)[0]) == 2


def test_cells_not_allowed_keep_their_cluster_whole():
    # A row of 9 cells; the middle three are not allowed (blacklisted): the cluster stays one of 9
    # with its centroid, and the candidate is the allowed member nearest it.
    row = np.array([code(x, 0, 0) for x in range(9)], dtype=np.int64)
    allowed = np.array([x not in (3, 4, 5) for x in range(9)])
    cands, sizes = clustering.candidates(row, RES, min_size=7, allowed=allowed)
    assert sizes.tolist() == [9] and cands[0] in (code(2, 0, 0), code(6, 0, 0))
    # Filtered first, it would have split into two clusters of three, both below min_size.
    assert len(clustering.candidates(row[allowed], RES, min_size=7)[0]) == 0
    # A cluster without an allowed cell has no candidate.
    assert len(clustering.candidates(row, RES, allowed=np.zeros(9, dtype=bool))[0]) == 0


def test_equation_1_by_hand():
    # w1 * 30/100 - w2 * 2 = 0.6 - 0.2; w1 * 0/50 - w2 * 0.5
    got = evaluation.scores([30, 0], [100, 50], [2.0, 0.5], w1=2.0, w2=0.1)
    np.testing.assert_allclose(got, [0.4, -0.05])
    assert np.argmax(strategies.make("nearest").scores([30, 0], [100, 50], [2.0, 0.5], 2.0, 0.1)) == 1
    assert np.argmax(strategies.make("gain").scores([30, 0], [100, 50], [2.0, 0.5], 2.0, 0.1)) == 0
    np.testing.assert_allclose(strategies.make("paper").scores([30, 0], [100, 50], [2.0, 0.5], 2.0, 0.1), got)
    with pytest.raises(ValueError):
        strategies.make("random")


def test_blacklist():
    b = evaluation.Blacklist()
    assert b.allowed([[0, 0, 0]]).tolist() == [True]
    b.add([1, 1, 1], 0.5)
    assert b.allowed([[1.2, 1, 1], [2, 2, 2]]).tolist() == [False, True]
    for center, radius in (
        ([0, 0, 0], 0.0),
        ([0, 0, 0], float("inf")),
        ([0, 0, 0], float("nan")),
        ([0, 0, 0], 5.01),
        ([float("nan"), 0, 0], 0.5),
        ([0, float("inf"), 0], 0.5),
    ):
        with pytest.raises(ValueError):
            b.add(center, radius)
    assert len(b) == 1  # nothing refused was kept
    b.clear()
    assert len(b) == 0 and b.allowed([[1.2, 1, 1]]).tolist() == [True]
    small = evaluation.Blacklist(max_radius=1.0, max_regions=2)
    small.add([0, 0, 0], 1.0)
    small.add([1, 0, 0], 1.0)
    with pytest.raises(ValueError, match="2 regions"):
        small.add([2, 0, 0], 1.0)


def test_goal_faces_the_unknown():
    n = [tuple(o) for o in frontier.OFFSETS.tolist()].index((0, 1, 0))
    assert evaluation.facing_yaw(1 << n, frontier.OFFSETS) == pytest.approx(np.pi / 2)


@pytest.mark.parametrize(
    "name, value",
    [
        ("~w1", -1.0),
        ("~w2", -0.5),
        ("~sphere_radius_m", 0.0),
        ("~min_cluster_size", 0),
        ("~strategy", "random"),
        ("~bounds", [0, 0, 0, 1, 1]),
        ("~bounds", [0, 0, 0, -1, 1, 1]),
        ("~goal_timeout_s", 0.0),
        ("~claim_radius_m", -1.0),
        ("~claim_timeout_s", float("inf")),
        ("~goal_retries", -1),
        ("~min_goal_hold_s", -1.0),
        ("~min_goal_hold_s", float("nan")),
        ("~goal_shift_radius_m", -0.5),
        ("~goal_shift_radius_m", float("inf")),
        ("~path_resolution_m", 0.0),
        ("~visible_gain", True),
        ("~cannot_see_cluster_radius_m", -1.0),
        ("~min_gain_fraction", -0.1),
        ("~min_gain_fraction", 1.5),
        ("~min_gain_fraction", float("nan")),
        ("~bounds", ["a"] * 6),
        ("~bounds", [0, 0, 0, float("nan"), 1, 1]),
    ],
)
def test_invalid_frontier_parameters_are_refused_by_name(name, value):
    from fbet.core.frontier_params import load as load_params

    with pytest.raises(ValueError, match=name.lstrip("~").split("_")[0]):
        load_params(lambda n, default: value if n == name else default)


def test_default_frontier_parameters():
    from fbet.core.frontier_params import load as load_params

    p = load_params(lambda n, default: default)
    assert (p.w1, p.w2, p.sphere_radius_m, p.strategy, p.bounds) == (
        1.0,
        0.1,
        1.5,
        "fbet",
        None,
    )
    assert p.goal_timeout_s == 20.0


@pytest.mark.parametrize("strategy", ["fbet", "paper", "nearest", "gain"])
def test_strategy_defaults_are_the_benchmarked_ones_and_a_given_value_wins(strategy):
    from fbet.core.frontier_params import load as load_params

    box = [0.0, 0.0, 0.0, 7.0, 6.0, 3.0]
    given = {"~strategy": strategy, "~bounds": box, "fbet_server/sensor_model/max_range": 4.0}
    p = load_params(lambda n, default: given.get(n, default))
    fbet = strategy == "fbet"
    assert (
        p.min_goal_hold_s,
        p.goal_shift_radius_m,
        p.min_gain_fraction,
        p.path_distance,
        p.cannot_see_cluster_radius_m,
    ) == ((2.0, 1.0, 0.3, True, 1.5) if fbet else (0.0, 0.0, 0.0, False, 0.0))
    assert p.sphere_radius_m == (4.0 if strategy == "paper" else 1.5)  # the paper's R: the sensor range
    # Without bounds the same (path lengths run over the known space); given values win over defaults.
    del given["~bounds"]
    given.update({"~min_gain_fraction": 0.1, "~sphere_radius_m": 2.5})
    p = load_params(lambda n, default: given.get(n, default))
    assert (p.path_distance, p.min_gain_fraction, p.sphere_radius_m) == (fbet, 0.1, 2.5)


@pytest.mark.parametrize(
    "name, value",
    [("~path_distance", "yes"), ("~min_cluster_size", 2.5), ("~goal_timeout_s", "20"), ("~strategy", 3)],
)
def test_frontier_parameters_of_the_wrong_type_are_refused_by_name(name, value):
    from fbet.core.frontier_params import load as load_params

    with pytest.raises(ValueError, match=name[1:]):
        load_params(lambda n, default: value if n == name else default)


def test_neighbors_in_box_match_checking_every_neighbour():
    rng = np.random.default_rng(3)
    bounds = [-0.73, -0.5, 0.05, 0.61, 0.8, 0.4]  # faces on and between cell centres
    codes = grid.codes_of(rng.integers(-12, 13, size=(3000, 3)) + BASE)
    expected = frontier.in_box(frontier.neighbor_codes(codes).ravel(), RES, bounds).reshape(-1, 26)
    np.testing.assert_array_equal(frontier.neighbors_in_box(codes, RES, bounds), expected)
    assert not expected.all() and expected.any()


def test_blacklist_with_many_regions_and_radii_matches_brute_force():
    rng = np.random.default_rng(3)
    b = evaluation.Blacklist()
    centers, radii = rng.uniform(0, 10, (200, 3)), rng.choice([0.3, 0.5, 1.0], 200)
    for c, r in zip(centers, radii):
        b.add(c, r)
    points = rng.uniform(0, 10, (5000, 3))
    d2 = np.sum((points[:, None, :] - centers[None, :, :]) ** 2, axis=2)
    assert np.array_equal(b.allowed(points), np.all(d2 > radii**2, axis=1))


def test_a_goal_without_progress_fails_after_the_timeout():
    g = evaluation.GoalProgress(radius=0.5, timeout=10.0)
    assert not g.failed(1, [0, 0, 0], 3.0, 0.0)
    assert not g.failed(1, [0, 0, 0], 2.5, 8.0)  # closer: progress
    assert not g.failed(1, [0, 0, 0], 2.45, 17.0)
    assert g.failed(1, [0, 0, 0], 2.45, 18.5)
    assert not g.failed(1, [0, 0, 0], 2.45, 19.0)  # a failed region starts anew


def test_goals_that_alternate_without_progress_fail_together():
    g = evaluation.GoalProgress(radius=0.5, timeout=10.0)
    results = [g.failed(i % 2, [4.0 * (i % 2), 0, 0], 2.0, 0.2 * i) for i in range(60)]
    assert results.index(True) > 50 and sum(results) == 2


def test_a_retreating_frontier_is_progress_and_an_old_region_starts_anew():
    g = evaluation.GoalProgress(radius=0.5, timeout=10.0)
    assert not any(g.failed(code, [0.1 * (code % 3), 0, 0], 2.0, 3.0 * code) for code in range(10))
    assert not g.failed(99, [5, 0, 0], 2.0, 40.0)
    assert not g.failed(0, [0, 0, 0], 2.0, 41.0)  # not chosen since t = 27: a fresh record


@pytest.mark.parametrize("seed", range(4))
def test_big_clusters_answer_as_a_full_clustering_would(seed):
    rng = np.random.default_rng(seed)
    cells = np.unique(rng.integers(-8, 8, size=(300, 3)) * rng.integers(1, 3, size=(300, 1)), axis=0)
    codes = np.array([code(*c) for c in cells.tolist()])
    labels = clustering.clusters(codes)
    for min_size in (1, 3, 6):
        big = np.bincount(labels)[labels] >= min_size
        history = clustering.BigClusters(set(codes.tolist()), min_size)
        assert [history.holds(c) for c in codes] == big.tolist()
        assert not history.holds(code(100, 100, 100))  # not a member
        distances = rng.uniform(0, 5, len(codes))
        expected = codes[big][np.argmin(distances[big])] if big.any() else None
        assert history.nearest(codes, distances) == expected
        # Cells not allowed are answered no, but still count in their clusters: filtering after
        # clustering neither splits nor shrinks a cluster.
        keep = rng.random(len(codes)) < 0.7
        allowed = dict(zip(codes.tolist(), keep.tolist()))
        history = clustering.BigClusters(
            set(codes.tolist()), min_size, lambda cs: np.array([allowed[int(c)] for c in cs], dtype=bool)
        )
        assert [history.holds(c) for c in codes[keep]] == big[keep].tolist()
        assert not any(history.holds(c) for c in codes[~keep])


def test_blacklist_retries_lift_a_region_once_per_retry_and_a_refailed_one_keeps_its_count():
    b = evaluation.Blacklist()
    b.add([0, 0, 0], 1.0, retries=2)
    b.add([5, 0, 0], 1.0)  # for good
    assert b.retry() == 1 and b.allowed([[0, 0, 0]])[0] and not b.allowed([[5, 0, 0]])[0]
    b.add([0.3, 0, 0], 1.0, retries=2)  # the same region failed again: one retry left, not two
    assert b.retry() == 1 and b.allowed([[0, 0, 0]])[0]
    b.add([0, 0.2, 0], 1.0, retries=2)
    assert b.retry() == 0 and not b.allowed([[0, 0, 0]])[0]
    b.add([9, 9, 9], 1.0, retries=2)  # elsewhere: a count of its own
    assert b.retry() == 1


def _brute_force_frontiers(keys, sizes, states, bounds):
    """Every free cell inside bounds with an unknown neighbour inside bounds, by looking at all
    26 neighbours of every expanded cell: {code: mask}."""
    cell_keys, cell_states = grid.expand_leaves(keys, sizes, states)
    known = dict(zip(grid.codes_of(cell_keys).tolist(), cell_states.tolist()))
    free = grid.codes_of(cell_keys[cell_states == frontier.FREE])
    free = free[frontier.in_box(free, RES, bounds)]
    nb = frontier.neighbor_codes(free)
    unknown = np.vectorize(lambda c: c not in known)(nb) & frontier.in_box(nb.ravel(), RES, bounds).reshape(
        nb.shape
    )
    masks = (unknown.astype(np.int64) << np.arange(26, dtype=np.int64)).sum(axis=1)
    return {c: m for c, m in zip(free.tolist(), masks.tolist()) if m}


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("bounded", [False, True])
def test_the_sparse_rebuild_equals_looking_at_every_cell(seed, bounded):
    """Random octrees (leaves of 1 to 64 cells, so some fill whole blocks) in two cubes far apart:
    the rebuild's frontiers are exactly those found by looking at every cell's 26 neighbours."""
    rng = np.random.default_rng(seed)
    leaves = []
    for origin in (
        [grid.KEY_OFFSET - 64] * 3,
        [grid.KEY_OFFSET + 2048, grid.KEY_OFFSET, grid.KEY_OFFSET - 64],
    ):
        random_octree(
            rng,
            np.array(origin),
            64,
            (0.85, 0.55),
            [frontier.UNKNOWN, frontier.FREE, frontier.FREE, frontier.OCCUPIED],
            leaves,
        )
    keys = np.array([k for k, _, _ in leaves])
    sizes = np.array([s for _, s, _ in leaves])
    states = np.array([st for _, _, st in leaves], dtype=np.uint8)
    assert sizes.max() >= frontier.BLOCK
    bounds = [-4.1, -6.3, -3.05, 2.3, 5.3, 2.9] if bounded else None
    expected = _brute_force_frontiers(keys, sizes, states, bounds)
    found = frontier.full_frontiers(grid.codes_of(keys), states, RES, bounds, sizes=sizes)
    assert found == expected
    assert len(expected) > 100
    assert list(found) == sorted(found)  # ascending codes: rebuilds in the same order every time
