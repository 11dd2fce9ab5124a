"""Eq. (1)'s unknown cells seen from the candidate (option visible_gain) on hand-built maps: open
space, a wall, a sealed box and a box with a hole, the bounds, batches."""
import numpy as np
import pytest

from conftest import decision_params
from fbet.core import frontier, visibility

R = 15.0  # cells: 1.5 m at 0.1 m, the default
SHAPE = (60, 60, 40)
CENTRE = np.array([[30, 30, 20]])


def grid_of(state):
    return np.full(SHAPE, state, dtype=np.uint8)


def cells_within(radius):
    g = np.mgrid[
        -int(radius) : int(radius) + 1, -int(radius) : int(radius) + 1, -int(radius) : int(radius) + 1
    ]
    return int(np.sum(np.sum(g.reshape(3, -1) ** 2, axis=0) <= radius**2))


@pytest.mark.parametrize("radius", [0.0, 1.0, 1.5, 4.0, R])
def test_in_open_unknown_space_every_cell_is_seen(radius):
    sphere = visibility.Sphere(radius)
    unknown, total = visibility.visible_counts(grid_of(frontier.UNKNOWN), SHAPE, CENTRE, sphere)
    assert unknown[0] == total[0] == cells_within(radius) == len(sphere.offsets)


def test_each_cell_looks_through_a_nearer_cell_of_an_earlier_ring():
    sphere = visibility.Sphere(R)
    d = np.linalg.norm(sphere.offsets, axis=1)
    ring = np.zeros(len(d), dtype=int)
    for k, cells in enumerate(sphere.rings, start=1):
        ring[cells] = k
    child = np.arange(1, len(d))
    assert np.all(d[sphere.parent[child]] < d[child])
    assert np.all(ring[sphere.parent[child]] == ring[child] - 1)
    # One step back: a parent is a 26-neighbour of its cell.
    assert np.abs(sphere.offsets[child] - sphere.offsets[sphere.parent[child]]).max() <= 1


def test_a_wall_hides_what_is_behind_it():
    cells = grid_of(frontier.UNKNOWN)
    cells[33, :, :] = frontier.OCCUPIED  # a wall 3 cells in front, in +x
    sphere = visibility.Sphere(R)
    unknown, total = visibility.visible_counts(cells, SHAPE, CENTRE, sphere)
    x = sphere.offsets[:, 0]
    assert total[0] == len(x)
    # Every cell this side of the wall is seen; of the far side, at most what grazes its edge.
    assert unknown[0] >= np.sum(x < 3)
    assert unknown[0] - np.sum(x < 3) < 0.02 * np.sum(x > 3)


def test_the_inside_of_a_sealed_box_is_not_counted_and_a_hole_lets_the_camera_in():
    cells = grid_of(frontier.FREE)
    cells[34:41, 25:36, 15:26] = frontier.OCCUPIED
    cells[35:40, 26:35, 16:25] = frontier.UNKNOWN  # its inside, never seen
    sphere = visibility.Sphere(R)
    everything = int(np.sum(cells == frontier.UNKNOWN))
    assert visibility.visible_counts(cells, SHAPE, CENTRE, sphere)[0][0] == 0
    cells[34, 29:32, 19:22] = frontier.FREE  # a hole in the near face, on the line of sight
    seen = visibility.visible_counts(cells, SHAPE, CENTRE, sphere)[0][0]
    assert 0 < seen < everything


def test_cells_outside_the_bounds_are_neither_counted_nor_seen_through():
    cells = grid_of(frontier.UNKNOWN)
    sphere = visibility.Sphere(R)
    corner = np.array([[0, 0, 0]])
    unknown, total = visibility.visible_counts(cells, SHAPE, corner, sphere)
    assert unknown[0] == total[0] == np.sum(np.all(sphere.offsets >= 0, axis=1))
    # A box smaller than the grid: its inside only.
    unknown, total = visibility.visible_counts(cells, (31, 60, 40), CENTRE, sphere)
    assert unknown[0] == total[0] == np.sum(sphere.offsets[:, 0] <= 0)


def test_many_centres_in_batches_count_as_one_at_a_time():
    rng = np.random.default_rng(5)
    cells = rng.choice(
        np.array([frontier.UNKNOWN, frontier.FREE, frontier.OCCUPIED], dtype=np.uint8),
        size=SHAPE,
        p=[0.3, 0.6, 0.1],
    )
    sphere = visibility.Sphere(R)
    keys = rng.integers(0, 60, size=(3 * sphere.batch + 1, 3)) % np.array(SHAPE)
    together = visibility.visible_counts(cells, SHAPE, keys, sphere)
    alone = np.array([visibility.visible_counts(cells, SHAPE, k[None], sphere) for k in keys])[:, :, 0]
    np.testing.assert_array_equal(np.transpose(together), alone)


def test_a_sphere_too_large_is_refused():
    with pytest.raises(ValueError, match="at most"):
        visibility.Sphere(visibility.MAX_RADIUS_CELLS + 1)


def test_the_decision_no_longer_goes_for_the_inside_of_a_box():
    """A frontier next to a sealed box and one facing an open pocket of unknown space, as far from
    the robot: counting the whole sphere, the box's never-seen inside wins; counting what can be
    seen from the candidate, the pocket does."""
    from fbet.core import decision, grid

    res, base = 0.1, np.array([32768, 32768, 32768])
    cells = np.full((60, 30, 20), frontier.FREE, dtype=np.uint8)
    cells[10:20, 10:20, 0:10] = frontier.OCCUPIED
    cells[11:19, 11:19, 1:9] = frontier.UNKNOWN  # 512 cells, never seen
    cells[48:52, 13:18, 3:8] = frontier.UNKNOWN  # 100 cells in the open
    by_box = [int(c) for c in grid.codes_of(np.array([[8, y, 5] for y in (14, 15, 16)]) + base)]
    by_pocket = [int(c) for c in grid.codes_of(np.array([[45, y, 5] for y in (14, 15, 16)]) + base)]
    robot = grid.centers_of(np.array([[26, 15, 5]]) + base, res)[0] + [0.05, 0.0, 0.0]
    sphere = visibility.Sphere(R)

    def whole_sphere(codes):
        keys = frontier.keys_from_codes(np.asarray(codes)) - base
        return visibility.visible_counts(
            np.where(cells == frontier.OCCUPIED, frontier.FREE, cells), cells.shape, keys, sphere
        )

    def seen(codes):
        return visibility.visible_counts(
            cells, cells.shape, frontier.keys_from_codes(np.asarray(codes)) - base, sphere
        )

    params = decision_params(robot_frame="mav", vehicle_id="mav", sphere_radius_m=R * res)
    cells_of = {c: 1 for c in by_box + by_pocket}
    for gain, winner in ((whole_sphere, by_box[1]), (seen, by_pocket[1])):
        d = decision.GoalSelector(params).decide(cells_of, by_box + by_pocket, res, robot, 0.0, gain)
        assert d.goal == winner, gain.__name__
