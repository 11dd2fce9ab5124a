"""Parameters renamed in this release, for the simulation's nodes: the new name wins; the old one
is still taken, with one warning, so that a user's launch file goes on working. No ROS in here."""

# old name -> new name: one name per meaning across fbet's nodes (frame_id, robot_frame as in
# fbet_server and fbet_frontier; the camera's range apart from fbet_server's max_range; the same
# speed name in sim_camera and sim_mav).
RENAMED = {
    "map_frame": "frame_id",
    "base_frame": "robot_frame",
    "max_range_m": "camera_max_range_m",
    "speed_mps": "max_speed_mps",
}


def get_renamed(get, name, default, node, warn):
    """~name, or its old name's value (warned about), or default; get(name, default) reads one."""
    value = get("~" + name, None)
    if value is not None:
        return value
    old = next((o for o, n in RENAMED.items() if n == name), None)
    value = get("~" + old, None) if old else None
    if value is None:
        return default
    warn("%s: ~%s is now ~%s; taking its value (the old name goes in the next release)" % (node, old, name))
    return value
