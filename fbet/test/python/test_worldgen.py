import numpy as np
import pytest
from scipy import ndimage

from fbet.sim import world, worldgen

SEEDS = range(40)


def slice_at(w, z, res=0.1):
    """2D grid of the world at height z: True where a box crosses [z - 0.3, z + 0.3]."""
    sx, sy = w["bounds"][3], w["bounds"][4]
    xs, ys = np.arange(res / 2, sx, res), np.arange(res / 2, sy, res)
    blocked = np.zeros((len(xs), len(ys)), dtype=bool)
    for b in w["boxes"]:
        if b[2] < z + 0.3 and b[5] > z - 0.3:
            blocked[np.ix_((xs >= b[0]) & (xs <= b[3]), (ys >= b[1]) & (ys <= b[4]))] = True
    return blocked, xs, ys


@pytest.mark.parametrize("seed", SEEDS)
def test_generated_worlds_are_valid_and_within_the_family(seed, tmp_path):
    w = worldgen.generate(seed)
    path = tmp_path / "w.yaml"
    worldgen.write(str(path), w)
    loaded = world.load_world(str(path))  # the world-file format, checked by its loader
    sx, sy, h = loaded.bounds[3:]
    assert 6.0 <= min(sx, sy) and max(sx, sy) <= 40.0 and min(sx, sy) <= 20.0
    assert 2.5 <= h <= 5.0
    assert loaded.distance(loaded.start[:3]) >= 0.8
    assert 2 <= len(loaded.starts) <= worldgen.MAX_STARTS and np.array_equal(loaded.starts[0], loaded.start)
    assert all(loaded.distance(s[:3]) >= 0.7 for s in loaded.starts)
    assert path.read_text().startswith("# generated ")


@pytest.mark.parametrize("seed", SEEDS)
def test_every_free_place_is_reachable_by_the_mav(seed):
    """At flight height the MAV (radius 0.2 m, planned with 0.1 m more) reaches, from the start, a
    place within 1 m of every free cell: no room is closed, no door too narrow."""
    w = worldgen.generate(seed)
    blocked, xs, ys = slice_at(w, 1.2)
    inflated = ndimage.distance_transform_edt(~blocked) * 0.1 <= 0.3
    labels, _ = ndimage.label(~inflated, structure=np.ones((3, 3)))
    start = labels[np.searchsorted(xs, w["start"][0]), np.searchsorted(ys, w["start"][1])]
    assert start > 0
    reach = ndimage.distance_transform_edt(labels != start) * 0.1
    assert reach[~blocked].max() <= 1.0


def test_the_same_seed_gives_the_same_world_and_seeds_differ():
    assert worldgen.generate(7) == worldgen.generate(7)
    assert worldgen.generate(7)["boxes"] != worldgen.generate(8)["boxes"]


def test_every_kind_is_generated_and_asked_for_by_name():
    kinds = {worldgen.generate(seed)["description"].split()[1] for seed in SEEDS}
    assert kinds == set(worldgen.KINDS)
    for kind in worldgen.KINDS:
        assert worldgen.generate(3, kind)["description"].startswith("generated %s world" % kind)
    with pytest.raises(ValueError, match="kind must be one of"):
        worldgen.generate(3, "cave")
