"""fbet_frontier's parameters: read through a get(name, default) function (rospy.get_param in the
node, a dict in tests), given their defaults and checked in one place, without ROS.

The defaults are the ones the benchmarks ran, for a robot (fbet.launch) and the simulation
(explore_sim.launch) alike; some depend on the strategy (STRATEGY_DEFAULTS). ValueError names a bad
parameter."""
import math

import numpy as np

from fbet.core import frontier, strategies

# Goal-selection options whose default depends on the strategy: fbet's Eq. (1) with the rules its
# benchmarks chose; the other strategies as they are defined (docs/design.md says why).
STRATEGY_DEFAULTS = {
    "fbet": {
        "min_goal_hold_s": 2.0,
        "goal_shift_radius_m": 1.0,
        "min_gain_fraction": 0.3,
        "path_distance": True,
        "cannot_see_cluster_radius_m": 1.5,
    },
}
OFF = {
    "min_goal_hold_s": 0.0,
    "goal_shift_radius_m": 0.0,
    "min_gain_fraction": 0.0,
    "path_distance": False,
    "cannot_see_cluster_radius_m": 0.0,
}

# The parameters read, with their defaults (None: from the strategy, or as documented below;
# vehicle_id: robot_frame).
DEFAULTS = {
    "w1": 1.0,
    "w2": 0.1,
    "sphere_radius_m": None,
    "min_cluster_size": 5,
    "strategy": "fbet",
    "bounds": None,
    "frame_id": "map",
    "robot_frame": "base_link",
    "vehicle_id": None,
    "require_free_neighbor": False,
    "goal_timeout_s": 20.0,
    "blacklist_radius_m": 0.5,
    "min_goal_distance_m": 0.5,
    "keep_goal": False,
    "min_goal_hold_s": None,
    "goal_shift_radius_m": None,
    "min_gain_fraction": None,
    "goal_retries": 1,
    "marker_rate_hz": 2.0,
    "idle_update_period_s": 1.0,
    "max_pose_age_s": 1.0,
    "goal_republish_period_s": 5.0,
    "max_blacklist_radius_m": 5.0,
    "max_map_cells": frontier.MAX_MAP_CELLS,
    "autostart": True,
    "return_home": False,
    "home_tolerance_m": 0.3,
    "move_base_action": "",
    "server": "fbet_server",
    "team_goals_topic": "",
    "claim_radius_m": 1.5,
    "claim_timeout_s": 5.0,
    "team_blacklist_topic": "",
    "path_distance": None,
    "path_resolution_m": 0.4,
    "visible_gain": False,
    "cannot_see_cluster_radius_m": None,
}
FLOATS = (
    "w1",
    "w2",
    "sphere_radius_m",
    "goal_timeout_s",
    "blacklist_radius_m",
    "min_goal_distance_m",
    "min_goal_hold_s",
    "goal_shift_radius_m",
    "min_gain_fraction",
    "marker_rate_hz",
    "idle_update_period_s",
    "max_pose_age_s",
    "goal_republish_period_s",
    "max_blacklist_radius_m",
    "home_tolerance_m",
    "claim_radius_m",
    "claim_timeout_s",
    "path_resolution_m",
    "cannot_see_cluster_radius_m",
)
INTS = ("min_cluster_size", "goal_retries", "max_map_cells")
BOOLS = ("require_free_neighbor", "keep_goal", "autostart", "return_home", "path_distance", "visible_gain")
STRINGS = (
    "strategy",
    "frame_id",
    "robot_frame",
    "vehicle_id",
    "move_base_action",
    "server",
    "team_goals_topic",
    "team_blacklist_topic",
)
# The paper's R is the sensor range: fbet_server's, unless ~sphere_radius_m is given.
SERVER_MAX_RANGE_DEFAULT_M = 5.0
SPHERE_RADIUS_DEFAULT_M = 1.5


def _typed(name, value):
    try:
        if name in FLOATS:
            if isinstance(value, (bool, str)):
                raise TypeError
            return float(value)
        if name in INTS:
            if isinstance(value, (bool, str)) or (isinstance(value, float) and not value.is_integer()):
                raise TypeError
            return int(value)
        if name in BOOLS:
            if not isinstance(value, (bool, np.bool_)):
                raise TypeError
            return bool(value)
        if name in STRINGS:
            if not isinstance(value, str):
                raise TypeError
            return value
    except (TypeError, ValueError):
        kind = "a number" if name in FLOATS + INTS else "a bool" if name in BOOLS else "a string"
        raise ValueError("~%s must be %s, not %r" % (name, kind, value))
    return value


def load(get, warn=lambda message: None):
    """Every parameter, as a dict; `get(name, default)` reads '~name' and returns default when
    unset; `warn` takes a message for a value taken with a correction."""
    p = {}
    for name, default in DEFAULTS.items():
        value = get("~" + name, default)
        p[name] = value if value is None else _typed(name, value)
    if p["strategy"] not in strategies.NAMES:
        raise ValueError("~strategy must be one of %s, not %r" % (", ".join(strategies.NAMES), p["strategy"]))
    for name, default in STRATEGY_DEFAULTS.get(p["strategy"], OFF).items():
        if p[name] is None:
            # Path lengths are kept on a grid over the bounds: without bounds the straight line.
            p[name] = default and p["bounds"] is not None if name == "path_distance" else default
    if p["sphere_radius_m"] is None:
        p["sphere_radius_m"] = SPHERE_RADIUS_DEFAULT_M
        if p["strategy"] == "paper":
            server_range = get(
                p["server"].rstrip("/") + "/sensor_model/max_range", SERVER_MAX_RANGE_DEFAULT_M
            )
            p["sphere_radius_m"] = _typed("sphere_radius_m", server_range)
    for name in ("frame_id", "robot_frame"):
        if not p[name].lstrip("/"):
            raise ValueError("~%s must not be empty" % name)
        if p[name].startswith("/"):
            warn(
                "fbet_frontier: ~%s '%s' has a leading slash, which tf2 does not use: taking '%s'"
                % (name, p[name], p[name].lstrip("/"))
            )
            p[name] = p[name].lstrip("/")
    if p["vehicle_id"] is None:  # this vehicle's name among others (team topics, claims)
        p["vehicle_id"] = p["robot_frame"]
    if not p["vehicle_id"]:
        raise ValueError("~vehicle_id must not be empty")
    check_weights(p)
    if p["bounds"] is not None:
        try:
            b = np.asarray(p["bounds"], dtype=float).reshape(-1)
        except (TypeError, ValueError):
            b = np.zeros(0)
        if b.size != 6 or not np.all(np.isfinite(b)) or np.any(b[:3] >= b[3:]):
            raise ValueError("~bounds must be [xmin, ymin, zmin, xmax, ymax, zmax] with each min < max")
        p["bounds"] = b
    for name in (
        "goal_timeout_s",
        "blacklist_radius_m",
        "marker_rate_hz",
        "idle_update_period_s",
        "max_pose_age_s",
        "goal_republish_period_s",
        "max_blacklist_radius_m",
        "home_tolerance_m",
        "claim_timeout_s",
        "path_resolution_m",
    ):
        if not 0.0 < p[name] < math.inf:
            raise ValueError("~%s must be > 0 and finite" % name)
    if p["blacklist_radius_m"] > p["max_blacklist_radius_m"]:
        raise ValueError("~blacklist_radius_m must be <= ~max_blacklist_radius_m")
    for name in ("path_distance", "visible_gain"):
        if p[name] and p["bounds"] is None:
            raise ValueError("~%s needs ~bounds: the map is kept on a grid over them" % name)
    if p["max_map_cells"] < 1:
        raise ValueError("~max_map_cells must be >= 1")
    for name in (
        "min_goal_distance_m",
        "min_goal_hold_s",
        "goal_shift_radius_m",
        "claim_radius_m",
        "cannot_see_cluster_radius_m",
    ):
        if not 0.0 <= p[name] < math.inf:
            raise ValueError("~%s must be >= 0 and finite" % name)
    if p["goal_retries"] < 0:
        raise ValueError("~goal_retries must be >= 0")
    if not 0.0 <= p["min_gain_fraction"] <= 1.0:
        raise ValueError("~min_gain_fraction must be in [0, 1]")
    return p


def check_weights(p):
    """The parameters that dynamic_reconfigure may change."""
    for name in ("w1", "w2"):
        if not 0.0 <= p[name] < math.inf:
            raise ValueError("~%s must be >= 0 and finite" % name)
    if not 0.0 < p["sphere_radius_m"] < math.inf:
        raise ValueError("~sphere_radius_m must be > 0 and finite")
    if p["min_cluster_size"] < 1:
        raise ValueError("~min_cluster_size must be >= 1")
