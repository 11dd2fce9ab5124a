"""Scripted flights: waypoints with yaw, flown at a bounded speed and yaw rate."""
import math

import numpy as np
import yaml


def load_waypoints(path):
    with open(path) as f:
        data = yaml.safe_load(f)
    waypoints = np.array(data.get("waypoints", []) if isinstance(data, dict) else [], dtype=float)
    if waypoints.ndim != 2 or waypoints.shape[1] != 4 or len(waypoints) < 1:
        raise ValueError("%s: needs 'waypoints', a list of [x, y, z, yaw]" % path)
    return waypoints


def sample_path(waypoints, speed, yaw_rate, dt):
    """Poses (K x 4: x, y, z, yaw) every dt seconds along the waypoints; each leg takes as long as
    its translation at `speed` (m/s) or its turn at `yaw_rate` (rad/s) needs, whichever is longer."""
    if speed <= 0 or yaw_rate <= 0 or dt <= 0:
        raise ValueError("speed, yaw_rate and dt must be > 0")
    poses = [waypoints[0]]
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        turn = math.atan2(math.sin(b[3] - a[3]), math.cos(b[3] - a[3]))
        duration = max(np.linalg.norm(b[:3] - a[:3]) / speed, abs(turn) / yaw_rate)
        steps = max(1, int(math.ceil(duration / dt)))
        for s in range(1, steps + 1):
            f = s / steps
            p = a[:3] + f * (b[:3] - a[:3])
            poses.append(np.array([p[0], p[1], p[2], a[3] + f * turn]))
    return np.array(poses)
