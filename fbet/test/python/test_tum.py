import os

import numpy as np
import pytest

from conftest import TUM_CABINET as CABINET
from fbet.sim import camera
from fbet.sim.tum import TumSequence, read_intrinsics


@pytest.fixture(scope="module")
def seq():
    return TumSequence(CABINET)


def test_reads_every_frame_with_a_pose(seq):
    assert len(seq) == 29
    stamp, t, q = seq.pose(0)
    assert stamp == pytest.approx(1341841278.8427)
    np.testing.assert_allclose(t, [-2.5508, 0.9872, 1.1019])
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-3)


def test_intrinsics_of_tum3():
    k = read_intrinsics(os.path.join(CABINET, "TUM3.yaml"))
    assert (k["fx"], k["fy"], k["cx"], k["cy"], k["depth_factor"]) == (535.4, 539.2, 320.1, 247.6, 5000.0)


def test_points_are_metric_with_nan_for_missing_depth(seq):
    points, (w, h) = seq.points(0)
    assert (w, h) == (640, 480)
    finite = np.isfinite(points[:, 2])
    assert 0.3 < finite.mean() < 1.0
    assert 0.3 < np.nanmedian(points[:, 2]) < 5.0
    half, (w2, h2) = seq.points(0, step=2)
    assert (w2, h2) == (320, 240)
    np.testing.assert_array_equal(half.reshape(240, 320, 3)[5, 7], points.reshape(480, 640, 3)[10, 14])


def test_world_floor_is_near_zero(seq):
    """With the ground-truth pose, the lowest returns lie on the floor at z = 0."""
    points, _ = seq.points(10, step=4)
    _, t, q = seq.pose(10)
    world = points[np.isfinite(points[:, 2])] @ camera.quaternion_matrix(q).T + t
    assert abs(np.percentile(world[:, 2], 5)) < 0.1


def test_a_folder_without_frames_is_refused(tmp_path):
    with pytest.raises((ValueError, OSError)):
        TumSequence(str(tmp_path))
