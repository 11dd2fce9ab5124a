"""fbet_frontier's parameters: read through a get(name, default) function (rospy.get_param in the
node, a dict in tests) into FrontierParams, given their defaults and checked in one place,
without ROS.

The defaults are the ones the benchmarks ran, for a robot (fbet.launch) and the simulation
(explore_sim.launch) alike; some depend on the strategy (STRATEGY_DEFAULTS). ValueError names a bad
parameter."""
import dataclasses
import math

import numpy as np

from fbet.core import strategies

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
# A tour has fbet's infrastructure (path lengths, the cannot-see cluster rule), none of its rules.
STRATEGY_DEFAULTS["tour"] = {
    "min_goal_hold_s": 0.0,
    "goal_shift_radius_m": 0.0,
    "min_gain_fraction": 0.0,
    "path_distance": True,
    "cannot_see_cluster_radius_m": 1.5,
}
OFF = {
    "min_goal_hold_s": 0.0,
    "goal_shift_radius_m": 0.0,
    "min_gain_fraction": 0.0,
    "path_distance": False,
    "cannot_see_cluster_radius_m": 0.0,
}

# The paper's R is the sensor range: fbet_server's, unless ~sphere_radius_m is given.
SERVER_MAX_RANGE_DEFAULT_M = 5.0
SPHERE_RADIUS_DEFAULT_M = 1.5
POSITIVE = (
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
    "max_speed_mps",
    "yaw_rate_radps",
)
NON_NEGATIVE = (
    "min_goal_distance_m",
    "min_goal_hold_s",
    "goal_shift_radius_m",
    "claim_radius_m",
    "cannot_see_cluster_radius_m",
)


@dataclasses.dataclass(frozen=True)
class FrontierParams:
    """fbet_frontier's parameters (docs/fbet_frontier.md), typed and checked when made: a field
    left None takes its strategy's default (STRATEGY_DEFAULTS), vehicle_id robot_frame's, and
    sphere_radius_m SPHERE_RADIUS_DEFAULT_M; ValueError names a bad one. bounds is
    (xmin, ymin, zmin, xmax, ymax, zmax) in m or None."""

    w1: float = 1.0
    w2: float = 0.1
    sphere_radius_m: float = None
    min_cluster_size: int = 5
    strategy: str = "fbet"
    bounds: tuple = None
    frame_id: str = "map"
    robot_frame: str = "base_link"
    vehicle_id: str = None
    require_free_neighbor: bool = False
    goal_timeout_s: float = 20.0
    blacklist_radius_m: float = 0.5
    min_goal_distance_m: float = 0.5
    keep_goal: bool = False
    min_goal_hold_s: float = None
    goal_shift_radius_m: float = None
    min_gain_fraction: float = None
    goal_retries: int = 1
    marker_rate_hz: float = 2.0
    idle_update_period_s: float = 1.0
    max_pose_age_s: float = 1.0
    goal_republish_period_s: float = 5.0
    max_blacklist_radius_m: float = 5.0
    autostart: bool = True
    return_home: bool = False
    home_tolerance_m: float = 0.3
    move_base_action: str = ""
    server: str = "fbet_server"
    team_goals_topic: str = ""
    claim_radius_m: float = 1.5
    claim_timeout_s: float = 5.0
    team_blacklist_topic: str = ""
    path_distance: bool = None
    path_resolution_m: float = 0.4
    visible_gain: bool = False
    cannot_see_cluster_radius_m: float = None
    max_speed_mps: float = 0.5
    yaw_rate_radps: float = 0.75

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        if not isinstance(self.strategy, str) or self.strategy not in strategies.NAMES:
            raise ValueError(
                "~strategy must be one of %s, not %r" % (", ".join(strategies.NAMES), self.strategy)
            )
        if self.bounds is not None:
            put("bounds", _bounds(self.bounds))
        for name, default in STRATEGY_DEFAULTS.get(self.strategy, OFF).items():
            if getattr(self, name) is None:
                put(name, default)
        if self.sphere_radius_m is None:
            put("sphere_radius_m", SPHERE_RADIUS_DEFAULT_M)
        for field in dataclasses.fields(self):
            if field.name not in ("bounds", "vehicle_id"):
                put(field.name, _typed(field.name, field.type, getattr(self, field.name)))
        for name in ("frame_id", "robot_frame"):
            if not getattr(self, name).lstrip("/"):
                raise ValueError("~%s must not be empty" % name)
            put(name, getattr(self, name).lstrip("/"))
        if self.vehicle_id is None:  # this vehicle's name among others (team topics, claims)
            put("vehicle_id", self.robot_frame)
        if not isinstance(self.vehicle_id, str) or not self.vehicle_id:
            raise ValueError("~vehicle_id must be a string, not empty")
        check_weights(self)
        for name in POSITIVE:
            if not 0.0 < getattr(self, name) < math.inf:
                raise ValueError("~%s must be > 0 and finite" % name)
        for name in NON_NEGATIVE:
            if not 0.0 <= getattr(self, name) < math.inf:
                raise ValueError("~%s must be >= 0 and finite" % name)
        if self.blacklist_radius_m > self.max_blacklist_radius_m:
            raise ValueError("~blacklist_radius_m must be <= ~max_blacklist_radius_m")
        if self.visible_gain and self.bounds is None:
            raise ValueError("~visible_gain needs ~bounds: only the unknown inside them is counted")
        if self.goal_retries < 0:
            raise ValueError("~goal_retries must be >= 0")
        if not 0.0 <= self.min_gain_fraction <= 1.0:
            raise ValueError("~min_gain_fraction must be in [0, 1]")

    def replace(self, **changes):
        """A copy with changes, checked as a new one is."""
        return dataclasses.replace(self, **changes)

    def bounds_array(self):
        """The bounds as a float array (None without bounds)."""
        return None if self.bounds is None else np.array(self.bounds)


def _bounds(value):
    try:
        b = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        b = np.zeros(0)
    if b.size != 6 or not np.all(np.isfinite(b)) or np.any(b[:3] >= b[3:]):
        raise ValueError("~bounds must be [xmin, ymin, zmin, xmax, ymax, zmax] with each min < max")
    return tuple(float(v) for v in b)


def _typed(name, kind, value):
    try:
        if kind is float:
            if isinstance(value, (bool, str)):
                raise TypeError
            return float(value)
        if kind is int:
            if isinstance(value, (bool, str)) or (isinstance(value, float) and not value.is_integer()):
                raise TypeError
            return int(value)
        if kind is bool:
            if not isinstance(value, (bool, np.bool_)):
                raise TypeError
            return bool(value)
        if not isinstance(value, str):
            raise TypeError
        return value
    except (TypeError, ValueError):
        what = {float: "a number", int: "a number", bool: "a bool"}.get(kind, "a string")
        raise ValueError("~%s must be %s, not %r" % (name, what, value))


def load(get, warn=lambda message: None):
    """FrontierParams from `get(name, default)`, which reads '~name' and returns default when
    unset; `warn` takes a message for a value taken with a correction."""
    given = {f.name: get("~" + f.name, None) for f in dataclasses.fields(FrontierParams)}
    given = {name: value for name, value in given.items() if value is not None}
    if given.get("sphere_radius_m") is None and given.get("strategy") == "paper":
        server = given.get("server", FrontierParams.server)
        given["sphere_radius_m"] = get(
            str(server).rstrip("/") + "/sensor_model/max_range", SERVER_MAX_RANGE_DEFAULT_M
        )
    for name in ("frame_id", "robot_frame"):
        value = given.get(name)
        if isinstance(value, str) and value.startswith("/") and value.lstrip("/"):
            warn(
                "fbet_frontier: ~%s '%s' has a leading slash, which tf2 does not use: taking '%s'"
                % (name, value, value.lstrip("/"))
            )
    return FrontierParams(**given)


def options_in_force(p):
    """What the goal selection does beyond Eq. (1), as lines for the log."""
    lines = []
    if p.path_distance:
        lines.append(
            "distances are path lengths through the known free space (%g m cells)" % p.path_resolution_m
        )
    if p.visible_gain:
        lines.append("Eq. (1) counts the unknown cells seen from the candidate")
    if p.min_gain_fraction > 0.0:
        lines.append(
            "frontiers whose Eq. (1) sphere is less than %g %% unknown wait while a richer one is left"
            % (100.0 * p.min_gain_fraction)
        )
    return lines


def check_weights(p):
    """The parameters that dynamic_reconfigure may change."""
    for name in ("w1", "w2"):
        if not 0.0 <= getattr(p, name) < math.inf:
            raise ValueError("~%s must be >= 0 and finite" % name)
    if not 0.0 < p.sphere_radius_m < math.inf:
        raise ValueError("~sphere_radius_m must be > 0 and finite")
    if p.min_cluster_size < 1:
        raise ValueError("~min_cluster_size must be >= 1")
