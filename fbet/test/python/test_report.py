import json

import numpy as np
import pytest

from fbet.sim import report


def vehicle(name, path, goals, switches, idle=0.0, sent=0.0, drift=(0.0, 0.0, 0.0)):
    return {
        "name": name,
        "path_length_m": path,
        "goals": goals,
        "goal_switches": switches,
        "collisions": 0,
        "vehicle_collisions": 0,
        "idle_s": idle,
        "waited_s": 0.0,
        "sent_bytes_per_s": sent,
        "pose_drift_max_m": list(drift),
    }


def test_milestones_and_per_update_tenths(tmp_path):
    times = np.arange(100) * 0.1
    coverage = np.linspace(0.0, 0.96, 100)
    run = {
        "world": "office",
        "strategy": "fbet",
        "interface": "action",
        "times": times,
        "coverage": coverage,
        "trajectory": np.zeros((100, 4)),
        "path_length_m": 3.0,
        "goals": 4,
        "goal_switches": 2,
        "stop_reason": "time limit",
        "collisions": 0,
        "wall_s": 2.0,
        "map_file": None,
        "resolution": 0.1,
        "camera": "160 x 120 at 10 Hz",
        # fbet_frontier: two stages per update, the updates getting dearer; sim_mav: plans now and then
        "stages": {
            "fbet_frontier": {"a": np.linspace(1.0, 2.0, 100), "b": np.ones(100)},
            "sim_mav": {"render": np.ones(100), "plan": np.ones(7)},
        },
        "peak_memory_mib": {"fbet_frontier": 50.0},
        "robots": 1,
        "goals_within_claim_radius": 0.0,
        "vehicles": [vehicle("mav", 3.0, 4, 2)],
    }
    text = report.write(str(tmp_path), run)
    r = json.load(open(tmp_path / "report.json"))
    assert r["time_to"]["90%"] == pytest.approx(times[np.argmax(coverage >= 0.9)])
    assert r["time_to"]["99%"] is None
    tenth = r["per_update"]["fbet_frontier"]
    assert tenth["first_tenth_ms"] == pytest.approx(1.0 + np.median(np.linspace(1.0, 2.0, 100)[:10]))
    assert tenth["last_tenth_ms"] == pytest.approx(1.0 + np.median(np.linspace(1.0, 2.0, 100)[-10:]))
    assert tenth["first_tenth_by_stage_ms"] == {
        "a": pytest.approx(np.median(np.linspace(1.0, 2.0, 100)[:10])),
        "b": 1.0,
    }
    assert tenth["last_tenth_by_stage_ms"]["a"] == pytest.approx(np.median(np.linspace(1.0, 2.0, 100)[-10:]))
    assert r["per_update"]["sim_mav"] is None
    assert "first tenth" in text
    assert (r["goals"], r["goal_switches"], r["interface"]) == (4, 2, "action")
    assert "4 goals (2 moves of more than 1 m)" in text
    assert "pose drift" not in text
    assert (tmp_path / "coverage.png").stat().st_size > 0
    rows = np.loadtxt(tmp_path / "coverage.csv", delimiter=",", skiprows=1)
    assert rows.shape == (100, 6)


def test_a_team_report_has_each_vehicle_and_its_trajectory_columns(tmp_path):
    times = np.arange(10) * 0.1
    run = {
        "world": "office",
        "strategy": "fbet",
        "interface": "action",
        "times": times,
        "coverage": np.linspace(0.0, 1.0, 10),
        "trajectory": np.arange(10 * 2 * 4).reshape(10, 2, 4),
        "robots": 2,
        "vehicles": [
            vehicle("mav0", 2.0, 3, 1, 0.5, 120e3),
            vehicle("mav1", 1.0, 2, 0, 0.0, 121e3, drift=(0.1, 0.02, 0.305)),
        ],
        "goals_within_claim_radius": 0.02,
        "path_length_m": 3.0,
        "goals": 5,
        "goal_switches": 1,
        "stop_reason": "exploration complete",
        "collisions": 0,
        "wall_s": 2.0,
        "map_file": None,
        "resolution": 0.1,
        "camera": "160 x 120 at 10 Hz",
        "stages": {},
        "peak_memory_mib": {},
    }
    text = report.write(str(tmp_path), run)
    header = open(tmp_path / "coverage.csv").readline().strip().split(",")
    assert header[:3] == ["sim_time_s", "coverage", "mav0_x_m"] and header[-1] == "mav1_yaw_rad"
    rows = np.loadtxt(tmp_path / "coverage.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(rows[:, 2:], np.arange(80).reshape(10, 8))
    assert (
        "mav1               path 1.0 m, 2 goals" in text
        and "sends 121.0 kB/s (clouds; its clouds: 121 kB/s)" in text
        and "2.0 %" in text
    )
    # Only the vehicle whose pose drifted says by how much.
    assert "mav1               the pose estimate off the truth by up to 0.10 / 0.02 / 0.30 m" in text
    assert "mav0               the pose estimate" not in text
    assert json.load(open(tmp_path / "report.json"))["vehicles"][0]["idle_s"] == 0.5
