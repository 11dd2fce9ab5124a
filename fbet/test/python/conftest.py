import importlib.util
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
# The TUM RGB-D excerpt that ships with the tests (see its SOURCE.txt).
TUM_CABINET = os.path.join(HERE, "..", "data", "tum_fr3_cabinet")

# With the catkin workspace sourced, `fbet` is its devel package (with the generated messages);
# without it (or with only the repository's fbet/ folder on the path, a namespace package), the
# pure modules still import from src/.
_spec = importlib.util.find_spec("fbet")
if _spec is None or _spec.origin is None:
    sys.path.insert(0, os.path.join(HERE, "..", "..", "src"))


def decision_params(**changes):
    from fbet.core import frontier_params

    """A GoalSelector's parameters for tests on small hand-built maps (clusters of 3 cells, a
    10 s goal timeout, no retries, none of strategy fbet's rules), with changes."""
    p = {
        "strategy": "fbet",
        "w1": 1.0,
        "w2": 0.1,
        "min_cluster_size": 3,
        "min_goal_distance_m": 0.5,
        "blacklist_radius_m": 0.5,
        "goal_timeout_s": 10.0,
        "max_blacklist_radius_m": 5.0,
        "keep_goal": False,
        "goal_retries": 0,
        "min_goal_hold_s": 0.0,
        "goal_shift_radius_m": 0.0,
        "min_gain_fraction": 0.0,
        "robot_frame": "mav_b",
        "vehicle_id": "mav_b",
        "claim_radius_m": 1.0,
        "sphere_radius_m": 1.5,
    }
    p.update(changes)
    return frontier_params.FrontierParams(**p)


def random_octree(rng, origin, size, split, states, leaves):
    """Appends the leaves (key, edge in cells, state) of a random octree cube at origin to leaves:
    a node splits with probability split[0] above 8 cells, split[1] at 8 or fewer; a leaf's state
    is drawn from states, and unknown leaves are left out."""
    import numpy as np

    if size > 1 and rng.random() < (split[0] if size > 8 else split[1]):
        half = size // 2
        for d in np.ndindex(2, 2, 2):
            random_octree(rng, origin + half * np.array(d), half, split, states, leaves)
        return
    state = rng.choice(states)
    if state != 0:  # unknown
        leaves.append((origin, size, state))
