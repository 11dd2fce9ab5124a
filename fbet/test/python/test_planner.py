import numpy as np

from fbet import frontier, planner

RES = 0.1


def room():
    """A 2 m x 1 m x 1 m box, all known free, and the centres of its cells."""
    m = planner.LocalMap([0.0, 0.0, 0.0, 2.0, 1.0, 1.0], RES)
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
