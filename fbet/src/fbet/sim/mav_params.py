"""sim_mav's parameters: read through a get(name, default) function (rospy.get_param in the node,
a dict in tests), given their defaults and checked in one place, without ROS."""
import math

from fbet.sim.params import get_renamed

MAX_ROBOTS = 4


def load(get, warn=lambda message: None):
    """Every parameter, read through get(name, default) ('~name'), given its default and checked;
    ValueError names a bad one."""
    p = {
        name: get_renamed(get, name, default, "sim_mav", warn)
        for name, default in (
            ("world", "office"),
            ("width", 160),
            ("height", 120),
            ("hfov_deg", 58.0),
            ("vfov_deg", 45.0),
            ("min_range_m", 0.5),
            ("camera_max_range_m", 4.0),
            ("noise_stddev_m", 0.0),
            ("seed", 0),
            ("rate_hz", 10.0),
            ("pose_drift_m", 0.0),
            ("pose_drift_z_m", 0.0),
            ("pose_drift_yaw_rad", 0.0),
            ("pose_noise_m", 0.0),
            ("pose_noise_yaw_rad", 0.0),
            ("max_speed_mps", 0.5),
            ("yaw_rate_radps", 0.75),
            ("radius_m", 0.2),
            ("clearance_margin_m", 0.1),
            ("vertical_margin_m", 0.0),
            ("time_limit_s", 300.0),
            ("goal_tolerance_m", 1.0),
            ("replan_distance_m", 0.5),
            ("no_goal_timeout_s", 10.0),
            ("blacklist_radius_m", 0.5),
            ("view_dwell_s", 1.0),
            ("view_min_m", 0.8),
            ("view_max_m", 2.0),
            ("plan_resolution_m", 0.1),
            ("obstacle_sightings", None),
            ("forget_detached_obstacles", None),
            ("keep_way_in_view", None),
            ("output_dir", "fbet_output"),
            ("lockstep", True),
            ("robots", 1),
            ("claim_radius_m", 1.5),
            ("strategy", "fbet"),
            ("interface", "action"),
            ("move_base_action", "move_base"),
            ("frame_id", "map"),
            ("robot_frame", "base_link"),
            ("optical_frame", "camera_depth_optical_frame"),
            ("server", "fbet_server"),
            ("frontier", "fbet_frontier"),
            ("map_sharing", "central"),
            ("link_faults", False),
        )
    }
    noise = (
        "noise_stddev_m",
        "pose_drift_m",
        "pose_drift_z_m",
        "pose_drift_yaw_rad",
        "pose_noise_m",
        "pose_noise_yaw_rad",
    )
    for name in noise + ("clearance_margin_m", "vertical_margin_m"):
        try:
            p[name] = float(p[name])
        except (TypeError, ValueError):
            raise ValueError("~%s must be a number, not %r" % (name, p[name])) from None
        if not (math.isfinite(p[name]) and p[name] >= 0.0):
            raise ValueError("~%s must be finite and >= 0, not %r" % (name, p[name]))
    # Without noise every cell once seen occupied stays an obstacle: grazing rays clear thin shelves
    # and desk tops. With noise that memory keeps what the noise leaves (depth: specks; a drifting
    # pose: a face's image under an older offset), and it closes doorways. Forgetting detached
    # cells clears the specks, but forgets thin tops and shelves too, so only for depth noise.
    if p["obstacle_sightings"] is None:
        p["obstacle_sightings"] = 2 if any(p[name] > 0.0 for name in noise) else 1
    if p["forget_detached_obstacles"] is None:
        p["forget_detached_obstacles"] = p["noise_stddev_m"] > 0.0
    # Where the pose estimate drifts, faces the map holds under an older offset are safe only once
    # seen again; with an exact pose the map is, and turning on the way saves time.
    if p["keep_way_in_view"] is None:
        p["keep_way_in_view"] = any(p[name] > 0.0 for name in noise[1:])
    if p["map_sharing"] not in ("central", "scans"):
        raise ValueError("~map_sharing must be central or scans, not %r" % p["map_sharing"])
    if p["map_sharing"] == "scans" and p["robots"] < 2:
        raise ValueError("~map_sharing scans needs ~robots >= 2: one vehicle has nobody to share with")
    # A link that loses and delays scans would stall a lockstep run on every frame it lost.
    if p["link_faults"] and p["lockstep"]:
        raise ValueError("~link_faults needs wall-clock time (~lockstep false, realtime:=true)")
    if p["interface"] not in ("action", "topic"):
        raise ValueError("~interface must be action or topic, not %r" % p["interface"])
    if not (type(p["robots"]) is int and 1 <= p["robots"] <= MAX_ROBOTS):
        raise ValueError("~robots must be an integer from 1 to %d, not %r" % (MAX_ROBOTS, p["robots"]))
    if not (type(p["obstacle_sightings"]) is int and 1 <= p["obstacle_sightings"] <= 255):
        raise ValueError(
            "~obstacle_sightings must be an integer from 1 to 255, not %r" % p["obstacle_sightings"]
        )
    for name in ("forget_detached_obstacles", "keep_way_in_view"):
        if type(p[name]) is not bool:
            raise ValueError("~%s must be true or false, not %r" % (name, p[name]))
    for name in (
        "rate_hz",
        "max_speed_mps",
        "yaw_rate_radps",
        "radius_m",
        "time_limit_s",
        "goal_tolerance_m",
        "replan_distance_m",
        "no_goal_timeout_s",
        "blacklist_radius_m",
        "view_dwell_s",
        "view_min_m",
        "view_max_m",
        "plan_resolution_m",
        "claim_radius_m",
    ):
        p[name] = float(p[name])
        if not p[name] > 0.0:
            raise ValueError("~%s must be > 0" % name)
    if p["view_max_m"] < p["view_min_m"]:
        raise ValueError(
            "~view_max_m (%g) must be >= ~view_min_m (%g): no view lies between them"
            % (p["view_max_m"], p["view_min_m"])
        )
    return p
