"""Parameters renamed in this release: the new name wins, the old one is still taken with a warning."""
from fbet.sim.params import RENAMED, get_renamed


def test_the_new_name_wins_and_the_old_one_is_taken_with_a_warning():
    warned = []
    given = {"~map_frame": "world", "~frame_id": "odom"}
    assert get_renamed(lambda n, d: given.get(n, d), "frame_id", "map", "sim_mav", warned.append) == "odom"
    assert warned == []
    given = {"~map_frame": "world"}
    assert get_renamed(lambda n, d: given.get(n, d), "frame_id", "map", "sim_mav", warned.append) == "world"
    assert warned == [
        "sim_mav: ~map_frame is now ~frame_id; taking its value (the old name goes in the next release)"
    ]
    assert get_renamed(lambda n, d: d, "frame_id", "map", "sim_mav", warned.append) == "map"
    assert get_renamed(lambda n, d: d, "width", 160, "sim_mav", warned.append) == 160  # never renamed
    assert len(warned) == 1


def test_sim_mav_reads_the_old_names():
    from fbet.sim import mav_params

    warned = []
    given = {"~max_range_m": 6.0, "~base_frame": "body"}
    p = mav_params.load(lambda n, d: given.get(n, d), warn=warned.append)
    assert (p["camera_max_range_m"], p["robot_frame"], p["frame_id"]) == (6.0, "body", "map")
    assert len(warned) == 2 and set(RENAMED.values()) >= {"camera_max_range_m", "robot_frame"}
