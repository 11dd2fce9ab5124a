"""Path lengths through the known free space (option path_distance) on hand-built maps: around a
wall through its door, into cells next to walls, to places no path reaches, and as the distance
term of the decision."""
import numpy as np
import pytest

from conftest import decision_params, random_octree
from fbet.core import decision, frontier, grid, paths

RES = 0.1
BOUNDS = [0.0, 0.0, 0.0, 8.0, 4.0, 1.2]


def room_with_wall(door=True):
    """Free space over the bounds split at x 4.0-4.2 m by a wall, with a door at y 0.4-1.2 m."""
    space = paths.FreeSpace(RES, BOUNDS, 0.4)
    lo, hi = frontier.box_keys(BOUNDS, RES)
    keys = np.argwhere(np.ones(tuple(hi - lo + 1), dtype=bool)) + lo
    x, y = grid.centers_of(keys, RES)[:, 0], grid.centers_of(keys, RES)[:, 1]
    wall = (x > 4.0) & (x < 4.2) & ~(door & (y > 0.4) & (y < 1.2))
    states = np.where(wall, frontier.OCCUPIED, frontier.FREE).astype(np.uint8)
    space.paint(keys, np.ones(len(keys), dtype=np.int64), states, full=True)
    return space, keys, states


def test_the_path_goes_round_the_wall_through_the_door():
    space, _, _ = room_with_wall()
    origin = [3.0, 3.0, 0.6]
    behind, beside = [5.2, 3.0, 0.6], [3.0, 1.0, 0.6]
    d = space.distances(origin, [behind, beside])
    # Behind the wall: down to the door (about 2.2 m), through it and back up: far more than 2.2 m.
    via_door = np.hypot(1.1, 2.2) + np.hypot(1.1, 2.2)
    assert d[0] == pytest.approx(via_door, abs=0.8)
    assert d[0] > 2.0 * np.linalg.norm(np.subtract(behind, origin))
    # In the same room, the straight line, to within the coarse step.
    assert d[1] == pytest.approx(2.0, abs=0.5)


def test_a_point_next_to_the_wall_is_reached_through_its_free_neighbours():
    space, _, _ = room_with_wall()
    d = space.distances([3.0, 3.0, 0.6], [[3.98, 3.0, 0.6]])  # its coarse cell holds wall cells
    assert np.isfinite(d[0]) and d[0] == pytest.approx(1.0, abs=0.5)


def test_without_the_door_the_other_side_ranks_behind_every_reachable_point():
    space, _, _ = room_with_wall(door=False)
    origin = [3.0, 3.0, 0.6]
    d = space.distances(origin, [[5.2, 3.0, 0.6], [0.2, 0.2, 0.2]])
    assert d[1] < d[0]  # the far corner of its own room comes first
    assert d[0] >= np.linalg.norm(np.subtract([5.2, 3.0, 0.6], origin)) + d[1] - 1e-9


def test_path_lengths_are_computed_again_only_when_passability_changes():
    space, keys, states = room_with_wall()
    origin, points = [3.0, 3.0, 0.6], [[5.2, 3.0, 0.6], [1.0, 1.0, 0.2]]
    space.distances(origin, points)
    field = space.field[2]

    def one(point):
        return grid.keys_of(np.array([point]), RES)

    # A free cell unknown again, its coarse cell still passable: the same path lengths, kept.
    space.paint(
        one([2.05, 2.05, 0.65]), np.ones(1, dtype=np.int64), np.array([frontier.UNKNOWN], np.uint8), False
    )
    space.distances(origin, points)
    assert space.field[2] is field
    # An obstacle in the only door: computed again, as a whole map with it gives.
    door = (
        (grid.centers_of(keys, RES)[:, 0] > 4.0)
        & (grid.centers_of(keys, RES)[:, 0] < 4.2)
        & (states == frontier.FREE)
    )
    space.paint(
        keys[door],
        np.ones(int(door.sum()), dtype=np.int64),
        np.full(int(door.sum()), frontier.OCCUPIED, dtype=np.uint8),
        False,
    )
    d = space.distances(origin, points)
    assert space.field[2] is not field
    whole, _, _ = room_with_wall(door=False)
    np.testing.assert_allclose(d, whole.distances(origin, points))


def test_changes_give_what_a_whole_map_gives():
    space, keys, states = room_with_wall()
    whole, _, _ = room_with_wall(door=False)
    door = states != whole.states_at(keys - whole.lo)
    # The door opens in one batch that has each of its cells twice: the last state counts.
    batch = np.concatenate([keys[door], keys[door]])
    twice = np.concatenate([np.full(int(door.sum()), frontier.UNKNOWN, dtype=np.uint8), states[door]])
    whole.paint(batch, np.ones(len(batch), dtype=np.int64), twice, full=False)
    points = [[5.2, 3.0, 0.6], [7.5, 0.3, 1.0], [1.0, 1.0, 0.2]]
    np.testing.assert_allclose(
        whole.distances([3.0, 3.0, 0.6], points), space.distances([3.0, 3.0, 0.6], points)
    )


def test_an_origin_far_from_the_free_space_gives_straight_lines():
    space = paths.FreeSpace(RES, BOUNDS, 0.4)  # nothing known
    points = np.array([[1.0, 1.0, 0.5], [6.0, 3.0, 0.5]])
    np.testing.assert_allclose(space.distances([0.5, 0.5, 0.5], points), np.linalg.norm(points - 0.5, axis=1))


def _dense_reference(space_keys, states, bounds, origin, points, step=0.4):
    """Path lengths as a dense grid over the bounds gives them (the 26-neighbour graph of the
    passable coarse cells, Dijkstra, impassable cells through their best neighbour)."""
    from scipy.sparse.csgraph import dijkstra

    from fbet.core.neighbor_graph import neighbor_graph

    f = int(round(step / RES))
    lo, hi = frontier.box_keys(bounds, RES)
    shape = -(-(hi - lo + 1) // f) * f
    cells = np.zeros(tuple(shape), np.uint8)
    k = space_keys - lo
    ok = np.all((k >= 0) & (k < shape), axis=1)
    cells[tuple(k[ok].T)] = states[ok]
    blocks = cells.reshape(shape[0] // f, f, shape[1] // f, f, shape[2] // f, f)
    passable = ((blocks == frontier.FREE).sum(axis=(1, 3, 5)) > 0) & (
        (blocks == frontier.OCCUPIED).sum(axis=(1, 3, 5)) == 0
    )
    graph, index, _ = neighbor_graph(passable, f * RES)
    start = (grid.keys_of(np.array([origin]), RES)[0] - lo) // f
    lengths = dijkstra(
        graph, directed=False, indices=index[np.ravel_multi_index(tuple(start), passable.shape)]
    )
    field = np.full(passable.shape, np.inf)
    field[passable] = lengths
    c = np.clip((grid.keys_of(np.asarray(points), RES) - lo) // f, 0, np.array(passable.shape) - 1)
    out = []
    for cell in c:
        if passable[tuple(cell)]:
            out.append(field[tuple(cell)])
            continue
        best = np.inf
        for off in frontier.OFFSETS:
            n = cell + off
            if np.all((n >= 0) & (n < passable.shape)):
                best = min(best, field[tuple(n)] + f * RES * np.linalg.norm(off))
        out.append(best)
    return np.array(out)


@pytest.mark.parametrize("seed", range(3))
def test_path_lengths_equal_a_dense_grid_over_the_bounds(seed):
    """Random free and occupied cells (and unknown ones) in the bounds and beyond them: the same
    path lengths as a dense grid over the bounds, for points reached."""
    rng = np.random.default_rng(seed)
    lo, hi = frontier.box_keys(BOUNDS, RES)
    keys = np.argwhere(np.ones(tuple(hi - lo + 7), dtype=bool)) + lo - 3
    centres = grid.centers_of(keys, RES)
    states = np.full(len(keys), frontier.FREE, np.uint8)
    for _ in range(8):  # walls and blocks, and a region never seen
        a = rng.uniform([0, 0, 0], [7.0, 3.5, 1.0])
        b = a + rng.uniform([0.1, 0.1, 0.1], [1.5, 1.5, 1.0])
        inside = np.all((centres > a) & (centres < b), axis=1)
        states[inside] = rng.choice([frontier.OCCUPIED, frontier.OCCUPIED, frontier.UNKNOWN])
    states[np.linalg.norm(centres - [2.05, 2.05, 0.65], axis=1) < 0.5] = frontier.FREE  # the origin
    known = states != frontier.UNKNOWN
    keys, states = keys[known], states[known]
    space = paths.FreeSpace(RES, BOUNDS, 0.4)
    space.paint(keys, np.ones(len(keys), dtype=np.int64), states, full=True)
    origin = [2.05, 2.05, 0.65]
    points = rng.uniform([0, 0, 0], [8.0, 4.0, 1.2], size=(200, 3))
    expected = _dense_reference(keys, states, BOUNDS, origin, points)
    got = space.distances(origin, points)
    reached = np.isfinite(expected)
    assert reached.sum() > 100
    np.testing.assert_allclose(got[reached], expected[reached])


def test_without_bounds_paths_run_over_the_known_space_far_from_the_origin():
    """No bounds: the two rooms of room_with_wall moved 300 m away, joined by their door."""
    far = (
        grid.keys_of(np.array([[300.0, 300.0, 0.0]]), RES)[0]
        - grid.keys_of(np.array([[0.0, 0.0, 0.0]]), RES)[0]
    )
    _, keys, states = room_with_wall()
    space = paths.FreeSpace(RES, None, 0.4)
    space.paint(keys + far, np.ones(len(keys), dtype=np.int64), states, full=True)
    bounded, _, _ = room_with_wall()
    shift = np.array([300.0, 300.0, 0.0])
    origin, points = np.array([3.0, 3.0, 0.6]), np.array([[5.2, 3.0, 0.6], [3.0, 1.0, 0.6]])
    d = space.distances(origin + shift, points + shift)
    np.testing.assert_allclose(d, bounded.distances(origin, points), atol=0.4 * np.sqrt(3))
    assert d[0] > 2.0 * np.linalg.norm(points[0] - origin)


def test_the_nearest_history_frontier_is_the_nearest_by_path():
    space, _, _ = room_with_wall()
    position = np.array([3.0, 3.0, 0.6])
    through_wall = grid.codes_of(grid.keys_of([[4.55 + 0.1 * i, 3.05, 0.65] for i in range(3)], RES))
    same_room = grid.codes_of(grid.keys_of([[0.55, 0.55 + 0.1 * i, 0.65] for i in range(3)], RES))
    cells = {int(c): 1 for c in np.concatenate([through_wall, same_room])}
    p = decision_params(robot_frame="a", vehicle_id="a")

    def no_gain(codes):
        return None

    straight = decision.GoalSelector(p).decide(cells, [], RES, position, 0.0, no_gain)
    assert straight.goal in through_wall.tolist() and straight.reason == "nearest history frontier"
    by_path = decision.GoalSelector(p).decide(
        cells, [], RES, position, 0.0, no_gain, distances=lambda points: space.distances(position, points)
    )
    assert by_path.goal in same_room.tolist()


@pytest.mark.parametrize("bounds", [None, [-3.05, -2.95, -1.0, 2.55, 3.05, 1.55]])
def test_pruned_leaves_give_what_their_cells_give(bounds):
    """Large free leaves fill whole coarse cells at once: the same states and path lengths as the
    same map cell by cell."""
    rng = np.random.default_rng(4)
    leaves = []
    for d in np.ndindex(2, 2, 2):  # the 64-cell cube's eight children
        random_octree(
            rng,
            grid.KEY_OFFSET - 32 + 32 * np.array(d),
            32,
            (0.7, 0.4),
            [frontier.FREE] * 6 + [frontier.OCCUPIED, frontier.UNKNOWN],
            leaves,
        )
    keys = np.array([k for k, _, _ in leaves])
    sizes = np.array([s for _, s, _ in leaves])
    states = np.array([st for _, _, st in leaves], dtype=np.uint8)
    assert sizes.max() >= 8
    by_leaves, by_cells = paths.FreeSpace(RES, bounds, 0.4), paths.FreeSpace(RES, bounds, 0.4)
    by_leaves.paint(keys, sizes, states, full=True)
    cell_keys, cell_states = grid.expand_leaves(keys, sizes, states)
    by_cells.paint(cell_keys, np.ones(len(cell_keys), dtype=np.int64), cell_states, full=True)
    probe = rng.integers(-40, 40, size=(2000, 3)) + grid.KEY_OFFSET - by_leaves.lo
    np.testing.assert_array_equal(by_leaves.states_at(probe), by_cells.states_at(probe))
    origin = [0.05, 0.05, 0.05]
    points = rng.uniform(-3, 3, size=(300, 3))
    np.testing.assert_array_equal(by_leaves.distances(origin, points), by_cells.distances(origin, points))
