import math

import numpy as np
import pytest

from fbet.core import grid
from fbet.sim import camera, trajectory, world as world_mod


def one_box_world():
    return world_mod.World([0, 0, 0, 10, 10, 3], [1, 5, 1, 0], [[5, 4, 0, 6, 6, 2]])


def test_builtin_office_is_valid_and_cluttered():
    w = world_mod.load_world("office")
    assert list(w.bounds) == [0, 0, 0, 7, 6, 3]
    assert len(w.boxes) >= 20
    assert not w.collides(w.start[:3], 0.2)


def test_distance_to_the_nearest_box():
    w = one_box_world()
    assert w.distance([5.5, 2.0, 1.0]) == pytest.approx(2.0)  # to the face at y = 4
    assert w.distance([7.0, 7.0, 3.0]) == pytest.approx(math.sqrt(3.0))  # to the corner (6, 6, 2)
    assert w.distance([5.5, 5.0, 1.0]) == 0.0


@pytest.mark.parametrize(
    "bad, message",
    [
        ({"bounds": [0, 0, 0, 1, 1], "start": [0, 0, 0, 0]}, "bounds"),
        ({"bounds": [0, 0, 0, -1, 1, 1], "start": [0, 0, 0, 0]}, "bounds"),
        ({"bounds": [0, 0, 0, 5, 5, 5], "start": [9, 0, 0, 0]}, "outside"),
        (
            {"bounds": [0, 0, 0, 5, 5, 5], "start": [1, 1, 1, 0], "boxes": [[0, 0, 0, 2, 2, 2]]},
            "inside a box",
        ),
        ({"bounds": [0, 0, 0, 5, 5, 5], "start": [1, 1, 1, 0], "boxes": [[3, 3, 3, 2, 4, 4]]}, r"boxes\[0\]"),
        (
            {"bounds": [0, 0, 0, 5, 5, 5], "start": [1, 1, 1, 0], "starts": [[2, 2, 1, 0]]},
            r"starts\[0\].*must be start",
        ),
        (
            {"bounds": [0, 0, 0, 5, 5, 5], "starts": [[1, 1, 1, 0], [1.5, 1, 1, 0]]},
            r"starts\[1\].*0.50 m from another",
        ),
        (
            {
                "bounds": [0, 0, 0, 5, 5, 5],
                "starts": [[1, 1, 1, 0], [3, 3, 3, 0]],
                "boxes": [[2.5, 2.5, 2.5, 4, 4, 4]],
            },
            r"starts\[1\].*inside a box",
        ),
        ({"bounds": [0, 0, 0, 5, 5, 5], "starts": [[1, 1, 1, 0], [3, 3, 3]]}, r"starts\[1\]: expected 4"),
        ({"bounds": [0, 0, 0, 5, 5, 5], "start": [1, 1, 1, 0], "starts": 3}, "must be a list"),
    ],
)
def test_bad_worlds_are_refused_with_the_reason(tmp_path, bad, message):
    import yaml

    path = tmp_path / "w.yaml"
    path.write_text(yaml.safe_dump(bad))
    with pytest.raises(ValueError, match=message):
        world_mod.load_world(str(path))


def test_builtin_worlds_have_starts_for_several_mavs():
    for name, n in (("small_room", 2), ("office", 4), ("meeting_room", 4), ("floor", 4)):
        w = world_mod.load_world(name)
        assert len(w.starts) == n and np.array_equal(w.starts[0], w.start)
        assert all(w.distance(s[:3]) >= 0.6 for s in w.starts)


def test_missing_world_file_is_a_clear_error():
    with pytest.raises(ValueError, match="cannot read world"):
        world_mod.load_world("/nonexistent/world.yaml")


def test_raycast_hits_the_near_face():
    w = one_box_world()
    t = w.raycast([1, 5, 1], np.array([[1.0, 0, 0], [-1.0, 0, 0], [1.0, 0, 0.2]]), 20.0)
    assert t[0] == pytest.approx(4.0)
    assert math.isinf(t[1])
    assert t[2] == pytest.approx(4.0)  # z = 1.8 there, below the box top


def test_camera_sees_the_box_in_its_optical_frame():
    w = one_box_world()
    cam = camera.DepthCamera(width=64, height=48, max_range=8.0)
    points = cam.render(w, [1, 5, 1], 0.0)
    assert points.shape == (64 * 48, 3)
    centre = points.reshape(48, 64, 3)[24, 32]
    # REP-103 optical frame: z forward (the box face 4 m ahead), x right, y down.
    assert centre[2] == pytest.approx(4.0, abs=1e-4)
    assert abs(centre[0]) < 0.1 and abs(centre[1]) < 0.1
    # Pixels above the box look at nothing within range: NaN, as a driver reports.
    assert np.isnan(points.reshape(48, 64, 3)[0, 32]).all()
    # Rotated into the world, every return lies on the box surface.
    r = camera.yaw_matrix(0.0) @ camera.R_BODY_OPTICAL
    world_points = points[np.isfinite(points[:, 0])] @ r.T + [1, 5, 1]
    assert np.all(world_points[:, 0] == pytest.approx(5.0, abs=1e-4))


def test_camera_fov_and_range_limits():
    cam = camera.DepthCamera()
    assert (cam.width, cam.height) == (640, 480)
    half = math.degrees(math.atan((cam.width / 2) / cam.fx))
    assert half == pytest.approx(29.0)
    w = one_box_world()
    points = camera.DepthCamera(width=32, height=24).render(w, [2, 5, 1], 0.0)  # box 3 m away, range 4 m
    assert np.isfinite(points[:, 0]).any()
    ranges = np.linalg.norm(points[np.isfinite(points[:, 0])], axis=1)
    assert ranges.max() <= 4.0 + 1e-5
    with pytest.raises(ValueError):
        camera.DepthCamera(min_range=5.0, max_range=4.0)


def test_depth_noise_is_seeded():
    w = one_box_world()
    a = camera.DepthCamera(width=32, height=24, max_range=8, noise_stddev=0.01, seed=3).render(
        w, [1, 5, 1], 0.0
    )
    b = camera.DepthCamera(width=32, height=24, max_range=8, noise_stddev=0.01, seed=3).render(
        w, [1, 5, 1], 0.0
    )
    clean = camera.DepthCamera(width=32, height=24, max_range=8).render(w, [1, 5, 1], 0.0)
    np.testing.assert_array_equal(a, b)
    assert np.nanmax(np.abs(a - clean)) > 0.0


def test_body_optical_quaternion_matches_the_matrix():
    np.testing.assert_allclose(
        camera.quaternion_matrix(camera.Q_BODY_OPTICAL), camera.R_BODY_OPTICAL, atol=1e-12
    )
    np.testing.assert_allclose(
        camera.quaternion_matrix((0, 0, np.sin(0.3), np.cos(0.3))), camera.yaw_matrix(0.6), atol=1e-12
    )


def test_sampled_path_respects_speed_and_yaw_rate():
    wp = np.array([[0, 0, 1, 0], [2, 0, 1, 0], [2, 0, 1, math.pi / 2]])
    poses = trajectory.sample_path(wp, 0.5, 0.75, 0.1)
    steps = np.diff(poses, axis=0)
    assert np.linalg.norm(steps[:, :3], axis=1).max() <= 0.05 + 1e-9
    assert np.abs(steps[:, 3]).max() <= 0.075 + 1e-9
    np.testing.assert_allclose(poses[-1], wp[-1])


@pytest.mark.parametrize(
    "world, path", [("office", "office_path"), ("floor", "floor_path"), ("floor", "floor_scan_tour")]
)
def test_scripted_paths_are_collision_free(world, path):
    w = world_mod.load_world(world)
    wp = trajectory.load_waypoints(world_mod.world_path(path))
    for pose in trajectory.sample_path(wp, 0.5, 0.75, 0.05):
        assert not w.collides(pose[:3], 0.2), pose


def test_free_cells_and_coverage():
    w = one_box_world()
    free = w.free_cell_centers(0.5)
    assert len(free) == 20 * 20 * 6 - 2 * 4 * 4
    assert grid.coverage(free[: len(free) // 2], free, 0.5) == pytest.approx(0.5, abs=1e-3)


def test_keys_round_trip_like_octomap():
    keys = grid.keys_of([[0.01, -0.01, 1.0], [-3.2, 0.0, 0.049]], 0.05)
    np.testing.assert_array_equal(keys, [[32768, 32767, 32788], [32704, 32768, 32768]])
    np.testing.assert_allclose(grid.centers_of(keys, 0.05)[0], [0.025, -0.025, 1.025])
