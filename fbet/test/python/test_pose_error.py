import numpy as np
import pytest

from fbet.sim.pose_error import PoseError


def test_without_error_the_estimate_is_the_truth():
    e = PoseError()
    pose = np.array([1.0, 2.0, 1.2, 0.5])
    for _ in range(100):
        e.step(0.1)
    np.testing.assert_array_equal(e.true_pose(pose), pose)
    np.testing.assert_array_equal(e.published(pose), pose)


def test_the_offset_drifts_as_a_random_walk_and_the_jitter_is_white():
    runs = []
    for seed in range(200):
        e = PoseError(drift_m=0.01, drift_yaw_rad=0.002, noise_m=0.02, seed=seed)
        for _ in range(1000):  # 100 s
            e.step(0.1)
        runs.append(e.offset.copy())
    runs = np.array(runs)
    # After 100 s the offset's spread is drift * sqrt(100 s).
    assert np.std(runs[:, :3]) == pytest.approx(0.1, rel=0.15)
    assert np.std(runs[:, 3]) == pytest.approx(0.02, rel=0.15)
    e = PoseError(noise_m=0.02, seed=3)
    jitter = np.array([e.published(np.zeros(4)) for _ in range(2000)])
    assert np.std(jitter[:, :3]) == pytest.approx(0.02, rel=0.1)
    assert np.all(jitter[:, 3] == 0.0)
    np.testing.assert_array_equal(e.true_pose(np.ones(4)), np.ones(4))  # jitter only in what is published


def test_the_same_seed_gives_the_same_error_and_bad_values_are_refused():
    a, b = PoseError(drift_m=0.01, seed=5), PoseError(drift_m=0.01, seed=5)
    for _ in range(10):
        a.step(0.1)
        b.step(0.1)
    np.testing.assert_array_equal(a.offset, b.offset)
    with pytest.raises(ValueError):
        PoseError(drift_m=-1.0)
    with pytest.raises(ValueError):
        PoseError(noise_m=float("nan"))


def test_with_an_altitude_reference_the_height_does_not_drift_and_the_rest_drifts_as_before():
    level, free = PoseError(drift_m=0.01, drift_yaw_rad=0.002, seed=7, drift_z_m=0.0), PoseError(
        drift_m=0.01, drift_yaw_rad=0.002, seed=7
    )
    for _ in range(1000):
        level.step(0.1)
        free.step(0.1)
    assert level.offset[2] == 0.0 and free.offset[2] != 0.0
    np.testing.assert_array_equal(
        level.offset[[0, 1, 3]], free.offset[[0, 1, 3]]
    )  # the same seed, the same walk
    with pytest.raises(ValueError):
        PoseError(drift_m=0.01, drift_z_m=-0.01)


def test_sim_mav_s_height_does_not_drift_unless_set():
    from fbet.sim.mav_params import load as load_params

    params = {"~pose_drift_m": 0.005}
    assert load_params(lambda n, default: params.get(n, default))["pose_drift_z_m"] == 0.0
    params["~pose_drift_z_m"] = 0.005
    assert load_params(lambda n, default: params.get(n, default))["pose_drift_z_m"] == 0.005
