"""A robot (fbet.launch) and the simulation (explore_sim.launch) run fbet_frontier with the same
parameters: what the benchmarks measured is what a robot gets. Read by roslaunch's own loader, as
`roslaunch --dump-params` does, with no master and no build (the package from this checkout)."""
import json
import os
import subprocess

import pytest

from fbet.core import frontier_params

PACKAGE = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
OFFICE = os.path.join(PACKAGE, "worlds", "office.yaml")

LOAD = """
import json, sys
import roslaunch.config
sys.argv = [sys.argv[0]] + sys.argv[2:]  # roslaunch reads name:=value arguments from sys.argv
config = roslaunch.config.load_config_default([LAUNCH], None)
print(json.dumps({k: p.value for k, p in config.params.items()}))
"""


def params(launch, *args):
    """{name: value} of every parameter under /fbet_frontier/ that the launch file sets."""
    env = dict(
        os.environ,
        ROS_PACKAGE_PATH=os.pathsep.join(
            [PACKAGE] + [p for p in os.environ.get("ROS_PACKAGE_PATH", "/usr/share").split(os.pathsep) if p]
        ),
    )
    code = LOAD.replace("LAUNCH", repr(os.path.join(PACKAGE, "launch", launch)))
    result = subprocess.run(
        ["/usr/bin/python3", "-c", code, "-"] + list(args), env=env, capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    everything = json.loads(result.stdout.strip().splitlines()[-1])
    prefix = "/fbet_frontier/"
    return {k[len(prefix) :]: v for k, v in everything.items() if k.startswith(prefix)}


def effective(p, server_range_m):
    """What fbet_frontier makes of them (its defaults filled in)."""
    given = dict({"~" + k: v for k, v in p.items()}, **{"fbet_server/sensor_model/max_range": server_range_m})
    return frontier_params.load(lambda name, default: given.get(name, default))


@pytest.mark.parametrize("strategy", ["fbet", "paper", "nearest", "gain", "tour"])
def test_the_robot_and_the_simulation_give_fbet_frontier_the_same_parameters(strategy):
    sim = params("explore_sim.launch", "world:=office", "strategy:=" + strategy)
    robot = params(
        "fbet.launch", "bounds_file:=" + OFFICE, "move_base_action:=move_base", "strategy:=" + strategy
    )
    assert sim == robot
    assert {"bounds", "strategy", "move_base_action"} <= set(sim)
    # No tuning value set by either launch file: the node's defaults are the only source.
    assert not set(sim) & set(frontier_params.OFF)


def test_the_robot_with_a_bounds_argument_runs_the_same_configuration():
    sim = params("explore_sim.launch", "world:=office")
    robot = params("fbet.launch", "bounds:=[0.0, 0.0, 0.0, 7.0, 6.0, 3.0]", "move_base_action:=move_base")
    # The world file also holds the simulation's boxes and starts, which fbet_frontier does not read.
    assert set(sim) - set(robot) == {"boxes", "start", "starts"}
    a, b = effective(sim, 4.0), effective(robot, 4.0)
    assert a == b
    # The benchmarked fbet defaults (docs/benchmarks.md).
    assert (
        a.min_goal_hold_s,
        a.goal_shift_radius_m,
        a.min_gain_fraction,
        a.path_distance,
        a.cannot_see_cluster_radius_m,
        a.goal_timeout_s,
    ) == (2.0, 1.0, 0.3, True, 1.5, 20.0)


def test_a_tuning_argument_reaches_fbet_frontier_on_both_paths():
    for launch, extra in (("explore_sim.launch", []), ("fbet.launch", ["bounds_file:=" + OFFICE])):
        p = params(launch, "min_gain_fraction:=0.1", "path_distance:=false", *extra)
        assert (p["min_gain_fraction"], p["path_distance"]) == (0.1, False)
