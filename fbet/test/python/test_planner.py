import numpy as np
import pytest

from fbet.core import frontier
from fbet.sim import planner

RES = 0.1


def room(obstacle_sightings=1, forget_detached=False):
    """A 2 m x 1 m x 1 m box, all known free, and the centres of its cells."""
    m = planner.LocalMap([0.0, 0.0, 0.0, 2.0, 1.0, 1.0], RES, obstacle_sightings, forget_detached)
    g = np.arange(RES / 2, 2.0, RES)
    centers = np.stack(np.meshgrid(g, g[g < 1.0], g[g < 1.0], indexing="ij"), axis=-1).reshape(-1, 3)
    m.apply(centers, np.full(len(centers), frontier.FREE, np.uint8), True)
    return m, centers


def plan(m):
    # To a view within 0.3 m of a goal behind the slab at x = 1.0.
    return planner.Planner(m, 0.15).plan([0.5, 0.5, 0.5], [1.6, 0.5, 0.5], 0.0, 0.3, 1.5, 0.05)


def test_the_path_goes_through_free_space_and_reaches_a_view():
    m, _ = room()
    path = plan(m)
    assert path is not None
    assert np.hypot(*(path[-1][:2] - [1.6, 0.5])) <= 0.3 + 1e-9
    assert np.all(np.linalg.norm(np.diff(path, axis=0), axis=1) <= np.sqrt(3) * RES + 1e-9)


def test_a_slab_once_seen_occupied_stays_an_obstacle():
    m, centers = room()
    slab = centers[np.abs(centers[:, 0] - 1.05) < 1e-6]
    m.apply(slab, np.full(len(slab), frontier.OCCUPIED, np.uint8), False)
    assert plan(m) is None
    # Rays that graze it later mark it free: the planner keeps out all the same...
    m.apply(slab, np.full(len(slab), frontier.FREE, np.uint8), False)
    assert plan(m) is None
    # ...unless the MAV's body has been there.
    for y in np.arange(0.1, 1.0, 0.1):
        for z in np.arange(0.1, 1.0, 0.1):
            m.sweep([1.05, y, z], 0.1)
    assert plan(m) is not None


def test_with_two_obstacle_sightings_a_slab_seen_occupied_once_is_passable_again():
    m, centers = room(obstacle_sightings=2)
    slab = centers[np.abs(centers[:, 0] - 1.05) < 1e-6]
    occupied, free = np.full(len(slab), frontier.OCCUPIED, np.uint8), np.full(
        len(slab), frontier.FREE, np.uint8
    )
    m.apply(slab, occupied, False)
    assert plan(m) is None
    # Cleared after one sighting: it may have been a speck of depth noise.
    m.apply(slab, free, False)
    assert plan(m) is not None
    # Seen occupied a second time, it stays an obstacle when rays clear it again.
    m.apply(slab, occupied, False)
    m.apply(slab, free, False)
    assert plan(m) is None


def seen_twice_then_cleared(m, cells):
    occupied, free = np.full(len(cells), frontier.OCCUPIED, np.uint8), np.full(
        len(cells), frontier.FREE, np.uint8
    )
    for states in (occupied, free, occupied, free):
        m.apply(cells, states, False)


def specks(centers):
    """Cells of the plane x = 1.05, every third one across: each alone, none touching another."""
    plane = centers[np.abs(centers[:, 0] - 1.05) < 1e-6]
    k = np.round(plane / RES - 0.5).astype(int)
    return plane[(k[:, 1] % 3 == 1) & (k[:, 2] % 3 == 1)]


@pytest.mark.parametrize("forget", [False, True])
def test_with_forget_detached_specks_no_occupied_cell_joins_are_passable_again(forget):
    m, centers = room(obstacle_sightings=2, forget_detached=forget)
    seen_twice_then_cleared(m, specks(centers))
    assert (plan(m) is not None) == forget


def test_with_forget_detached_only_remembered_cells_next_to_an_occupied_one_stay_obstacles():
    m, centers = room(obstacle_sightings=2, forget_detached=True)
    slab = centers[np.abs(centers[:, 0] - 1.05) < 1e-6]
    seen_twice_then_cleared(m, slab)
    top = slab[np.abs(slab[:, 2] - 0.95) < 1e-6]
    m.apply(top, np.full(len(top), frontier.OCCUPIED, np.uint8), False)
    passable = m.passable(tuple(slice(0, n) for n in m.shape))
    idx = m.index(slab)[0]
    slab_passable = passable[idx[:, 0], idx[:, 1], idx[:, 2]]
    # The row under the occupied one stays; the rest of the slab, chained to it through
    # remembered cells but not touching it (a curtain of depth noise), is passable again.
    assert not slab_passable[np.abs(slab[:, 2] - 0.85) < 1e-6].any()
    assert slab_passable[slab[:, 2] < 0.8].all()
    assert plan(m) is not None
    m.apply(top, np.full(len(top), frontier.FREE, np.uint8), False)
    assert m.passable(tuple(slice(0, n) for n in m.shape))[idx[:, 0], idx[:, 1], idx[:, 2]][
        slab[:, 2] < 0.9
    ].all()


@pytest.mark.parametrize("name", ("forget_detached_obstacles", "keep_way_in_view"))
def test_the_obstacle_and_view_options_must_be_bools(name):
    from fbet.sim.mav_params import load as load_params

    with pytest.raises(ValueError, match=name):
        load_params(lambda n, default: 1 if n == "~" + name else default)


def test_obstacle_sightings_must_be_an_integer_from_1():
    from fbet.sim.mav_params import load as load_params

    for value in (0, -1, 1.5, "2", True, 256):
        with pytest.raises(ValueError, match="obstacle_sightings"):
            load_params(lambda n, default: value if n == "~obstacle_sightings" else default)


NOISE = (
    "~noise_stddev_m",
    "~pose_drift_m",
    "~pose_drift_z_m",
    "~pose_drift_yaw_rad",
    "~pose_noise_m",
    "~pose_noise_yaw_rad",
)


@pytest.mark.parametrize("noise", NOISE)
def test_with_noise_the_planner_forgets_what_was_seen_occupied_once_and_with_depth_noise_detached_cells(
    noise,
):
    from fbet.sim.mav_params import load as load_params

    clean = load_params(lambda n, default: default)
    assert (clean["obstacle_sightings"], clean["forget_detached_obstacles"]) == (1, False)
    noisy = load_params(lambda n, default: 0.01 if n == noise else default)
    assert (noisy["obstacle_sightings"], noisy["forget_detached_obstacles"]) == (
        2,
        noise == "~noise_stddev_m",
    )
    chosen = {"~obstacle_sightings": 3, "~forget_detached_obstacles": False}
    both = load_params(lambda n, default: chosen.get(n, 0.01 if n == noise else default))
    assert (both["obstacle_sightings"], both["forget_detached_obstacles"]) == (3, False)


@pytest.mark.parametrize("noise", NOISE)
def test_with_pose_noise_the_mav_keeps_the_way_in_view(noise):
    from fbet.sim.mav_params import load as load_params

    assert not load_params(lambda n, default: default)["keep_way_in_view"]
    assert load_params(lambda n, default: 0.01 if n == noise else default)["keep_way_in_view"] == (
        noise != "~noise_stddev_m"
    )
    chosen = load_params(
        lambda n, default: False if n == "~keep_way_in_view" else 0.01 if n == noise else default
    )
    assert chosen["keep_way_in_view"] is False


def test_the_margins_and_the_noise_must_be_finite_and_not_negative():
    from fbet.sim.mav_params import load as load_params

    for name in ("~clearance_margin_m", "~vertical_margin_m") + NOISE:
        assert load_params(lambda n, default: 0.3 if n == name else default)[name[1:]] == 0.3
        for value in (-0.1, float("nan"), float("inf"), "a lot"):
            with pytest.raises(ValueError, match=name[1:]):
                load_params(lambda n, default: value if n == name else default)


def test_view_max_m_must_not_be_below_view_min_m():
    from fbet.sim.mav_params import load as load_params

    assert load_params(lambda n, default: 0.8 if n == "~view_max_m" else default)["view_max_m"] == 0.8
    with pytest.raises(ValueError, match="view_max_m"):
        load_params(lambda n, default: 0.5 if n == "~view_max_m" else default)


def shaft(ceiling):
    """A 1 m x 1 m x 2 m shaft, known free but for a layer of floor (z < 0.1 m) and the layer
    above 1.9 m, occupied with ceiling, else unknown; outside the shaft the map is unknown."""
    m = planner.LocalMap([0.0, 0.0, 0.0, 1.0, 1.0, 2.0], RES)
    g = np.arange(RES / 2, 2.0, RES)
    centers = np.stack(np.meshgrid(g[g < 1.0], g[g < 1.0], g, indexing="ij"), axis=-1).reshape(-1, 3)
    states = np.where(centers[:, 2] < 0.1, frontier.OCCUPIED, frontier.FREE)
    states[centers[:, 2] > 1.9] = frontier.OCCUPIED if ceiling else frontier.UNKNOWN
    m.apply(centers, states.astype(np.uint8), True)
    return m


def safe_column_and_row(m, radius, margin):
    """The heights of the safe cells above the shaft's middle, and the safe cells across it at 1 m."""
    p = planner.Planner(m, radius, vertical_margin_m=margin)
    safe = p.safe_cells(np.zeros(3, dtype=int), np.array(p.grid_shape()))
    i, j, k = m.index(np.array([[0.55, 0.55, 1.05]]))[0][0]
    return m.center(np.argwhere(safe[i, j, :]) * [0, 0, 1] + [i, j, 0])[:, 2], np.flatnonzero(safe[i, :, k])


@pytest.mark.parametrize("ceiling", [True, False])
def test_a_vertical_margin_keeps_the_mav_that_much_further_above_and_below_obstacles_only(ceiling):
    radius, margin = 0.2, 0.3
    z0, row0 = safe_column_and_row(shaft(ceiling), radius, 0.0)
    z, row = safe_column_and_row(shaft(ceiling), radius, margin)
    for heights, keep in ((z0, radius), (z, radius + margin)):
        # Within a cell of the clearance from the floor's top...
        assert keep - 1e-9 <= heights.min() - 0.1 < keep + RES
    # ...and from the ceiling's underside; from unknown space, the radius whatever the margin.
    top = radius + margin if ceiling else radius
    assert top - 1e-9 <= 1.9 - z.max() < top + RES
    assert radius - 1e-9 <= 1.9 - z0.max() < radius + RES
    # Sideways, as without the margin.
    assert np.array_equal(row, row0) and len(row)


def hall():
    """A 6 m x 1 m x 1 m hall, known free, with a wall along its middle from x = 0 to 5.5 m: from
    one side to the other at x = 0.5 the way goes round the wall's end, far outside a box around
    start and goal."""
    m = planner.LocalMap([0.0, 0.0, 0.0, 6.0, 1.0, 1.0], RES)
    g = np.arange(RES / 2, 6.0, RES)
    centers = np.stack(np.meshgrid(g, g[g < 1.0], g[g < 1.0], indexing="ij"), axis=-1).reshape(-1, 3)
    wall = (np.abs(centers[:, 1] - 0.55) < 1e-6) & (centers[:, 0] < 5.5)
    states = np.where(wall, frontier.OCCUPIED, frontier.FREE).astype(np.uint8)
    m.apply(centers, states, True)
    return m


def test_a_window_sees_the_blocked_cells_around_it():
    m = hall()
    p = planner.Planner(m, 0.15)
    whole = p.safe_cells(np.zeros(3, int), np.array(p.grid_shape()))
    lo, hi = np.array([10, 2, 2]), np.array([30, 9, 8])
    assert np.array_equal(p.safe_cells(lo, hi), whole[10:30, 2:9, 2:8])


def test_a_mav_that_the_map_shows_too_near_an_obstacle_can_still_leave():
    m = hall()
    start = np.array([2.05, 0.25, 0.45])
    # Specks just above and below it: every neighbouring cell is nearer one than the radius.
    m.apply(
        np.array([start + [0, 0, RES], start - [0, 0, RES]]), np.full(2, frontier.OCCUPIED, np.uint8), False
    )
    p = planner.Planner(m, 0.15)
    path = p.plan_to(start, [1.0, 0.25, 0.45], 0.05)
    assert path is not None and np.linalg.norm(path[-1] - [1.0, 0.25, 0.45]) <= 0.05 + 1e-9
    # Only the way out of there is nearer an obstacle than the radius; the rest keeps it.
    away = np.linalg.norm(path - start, axis=1) > 0.15 + RES
    safe = p.safe_cells(np.zeros(3, int), np.array(p.grid_shape()))
    assert away.any() and safe[tuple(np.floor(path[away] / RES).astype(int).T)].all()


def test_a_mav_whose_cell_centre_lies_nearer_an_edge_than_itself_does_not_fly_along_the_edge():
    # A block's top edge (x >= 1.5 m, z <= 1.1 m) on the planning cells' boundaries; the MAV
    # (planning radius 0.3 m, 0.2 m cells) is 0.27 m from it, its cell's centre 0.14 m: it must
    # not take the centres along the edge, nearer than itself, to a view farther along it.
    m = planner.LocalMap([0.0, 0.0, 0.0, 3.0, 3.0, 2.0], RES)
    g = np.arange(RES / 2, 3.0, RES)
    centers = np.stack(np.meshgrid(g, g, g[g < 2.0], indexing="ij"), axis=-1).reshape(-1, 3)
    block = (centers[:, 0] > 1.5) & (centers[:, 2] < 1.1)
    m.apply(centers, np.where(block, frontier.OCCUPIED, frontier.FREE).astype(np.uint8), True)

    def to_edge(points):
        return np.hypot(np.maximum(1.5 - points[:, 0], 0.0), np.maximum(points[:, 2] - 1.1, 0.0))

    start = np.array([1.31, 0.5, 1.29])
    p = planner.Planner(m, 0.3, stride=2)
    path = p.plan(start, [1.3, 2.5, 1.1], 0.0, 0.3, 1.5, 0.05)
    assert path is not None and path[-1][1] > 2.0
    # The first waypoint is the centre of the MAV's own cell, which it does not fly to.
    assert to_edge(path[:1])[0] < 0.15
    assert to_edge(path[1:]).min() >= to_edge(start[None])[0]


def test_the_search_grows_until_it_finds_the_way_round():
    m = hall()
    path = planner.Planner(m, 0.15).plan([0.5, 0.25, 0.5], [0.5, 0.85, 0.5], 0.0, 0.2, 1.5, 0.05)
    assert path is not None
    assert path[:, 0].max() > 5.5  # round the wall's end
    assert np.hypot(*(path[-1][:2] - [0.5, 0.85])) <= 0.2 + 1e-9


def test_coverage_is_kept_count_of_the_tracked_cells_known():
    m = planner.LocalMap([0.0, 0.0, 0.0, 1.0, 1.0, 1.0], RES)
    rng = np.random.default_rng(1)
    tracked = rng.integers(0, m.shape[0], size=(300, 3))
    m.track(tracked)
    mask = np.zeros(m.shape, dtype=bool)
    mask[tuple(tracked.T)] = True
    for full in (False, False, True, False):
        cells = rng.integers(0, m.shape[0], size=(200, 3))
        cells = cells[np.unique(cells, axis=0, return_index=True)[1]]
        states = rng.choice([frontier.UNKNOWN, frontier.FREE, frontier.OCCUPIED], size=len(cells)).astype(
            np.uint8
        )
        m.apply(m.center(cells), states, full)
        assert m.coverage() == np.count_nonzero(mask & (m.states != frontier.UNKNOWN)) / mask.sum()


def test_the_view_looks_through_the_goal_into_the_unknown_beside_it():
    m, centers = room()
    patch = centers[
        (np.abs(centers[:, 0] - 1.65) < 1e-6)
        & (np.abs(centers[:, 1] - 0.55) < 0.11)
        & (np.abs(centers[:, 2] - 0.55) < 0.11)
    ]
    m.apply(patch, np.full(len(patch), frontier.UNKNOWN, np.uint8), False)
    goal = np.array([1.55, 0.55, 0.55])
    np.testing.assert_allclose(m.unknown_direction(goal), [1.0, 0.0], atol=1e-9)
    # From the start beyond the patch, the nearest views are on its side; the chosen one is not.
    path = planner.Planner(m, 0.15).plan([1.85, 0.2, 0.55], goal, 0.2, 0.4, 1.5, 0.05)
    assert path is not None
    offset = goal[:2] - path[-1][:2]
    assert offset[0] >= 0.5 * np.linalg.norm(offset)


def test_plan_to_ends_at_the_point_itself_and_goes_around_walls():
    m, centers = room()
    # A wall at x = 1.0 with a gap at y > 0.7: the way to the point must pass through it.
    wall = centers[(np.abs(centers[:, 0] - 1.05) < 1e-6) & (centers[:, 1] < 0.7)]
    m.apply(wall, np.full(len(wall), frontier.OCCUPIED, np.uint8), False)
    path = planner.Planner(m, 0.1).plan_to([0.5, 0.3, 0.5], [1.63, 0.31, 0.47], 0.05)
    assert path is not None
    np.testing.assert_allclose(path[-1], [1.63, 0.31, 0.47])
    crossing = path[np.abs(path[:, 0] - 1.05) < 0.06]
    assert len(crossing) and np.all(crossing[:, 1] > 0.7)
    assert np.all(np.linalg.norm(np.diff(path, axis=0), axis=1) <= np.sqrt(3) * RES + 1e-9)


def test_plan_to_a_point_behind_a_closed_wall_is_none():
    m, centers = room()
    wall = centers[np.abs(centers[:, 0] - 1.05) < 1e-6]
    m.apply(wall, np.full(len(wall), frontier.OCCUPIED, np.uint8), False)
    assert planner.Planner(m, 0.1).plan_to([0.5, 0.3, 0.5], [1.6, 0.3, 0.5], 0.3) is None


def shut_in_hall():
    """hall() with a wall across it at x = 1.05 m: the west end, 1 m long, is shut off."""
    m = hall()
    g = np.arange(RES / 2, 1.0, RES)
    cross = np.stack(np.meshgrid([1.05], g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    m.apply(cross, np.full(len(cross), frontier.OCCUPIED, np.uint8), False)
    return m


def test_a_mav_shut_in_searches_only_the_first_window_and_finds_no_way_out(monkeypatch):
    p = planner.Planner(shut_in_hall(), 0.15)
    windows = []
    search = p.search
    monkeypatch.setattr(p, "search", lambda lo, hi, *a: windows.append(hi - lo) or search(lo, hi, *a))
    # The first window, 1 m around start and goal, does not span the hall; the space the MAV can
    # reach lies inside it, so no larger window could reach more.
    assert p.plan([0.5, 0.25, 0.5], [3.0, 0.25, 0.5], 0.0, 0.2, 1.5, 0.05) is None
    assert len(windows) == 1 and windows[0][0] < p.grid_shape()[0]
    # Not shut in, the same goal is found through the windows the search grows to.
    windows.clear()
    assert (
        planner.Planner(hall(), 0.15).plan([0.5, 0.25, 0.5], [3.0, 0.25, 0.5], 0.0, 0.2, 1.5, 0.05)
        is not None
    )


def test_shut_in_the_fallback_is_the_reachable_cell_nearest_the_goal_as_over_the_whole_map(monkeypatch):
    p = planner.Planner(shut_in_hall(), 0.15)
    path = p.plan_to([0.5, 0.5, 0.5], [1.5, 0.5, 0.5], 0.8)
    assert path is not None
    # The nearest cell the MAV may reach: its radius (0.15 m) off the wall's face at x = 1.0 m.
    assert 0.8 < path[-1][0] < 0.9 and np.linalg.norm(path[-1] - [1.5, 0.5, 0.5]) <= 0.8
    # A first window as large as the map: the search over the whole map.
    monkeypatch.setattr(
        p,
        "_plan",
        lambda start, goal, targets, margin_m, tolerance: planner.Planner._plan(
            p, start, goal, targets, 100.0, tolerance
        ),
    )
    np.testing.assert_array_equal(p.plan_to([0.5, 0.5, 0.5], [1.5, 0.5, 0.5], 0.8), path)
