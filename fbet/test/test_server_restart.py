#!/usr/bin/python3
"""fbet_server killed (SIGKILL) and started anew in the middle of a simulated exploration: sim_mav
and fbet_frontier go on, fbet_frontier's frontier set equals a recomputation from the new server's
map, and the small room is explored all the same."""
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest
import xmlrpc.client

import rosgraph
import rosnode
import rospy
import rostest
from rosgraph_msgs.msg import Clock

from fbet.core import frontier, grid
from fbet.nodes import conversions
from fbet.sim import world as world_mod

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import map_checks  # noqa: E402
from test_sim_frontier import Latest, node_frontiers  # noqa: E402


def pid_of(node):
    uri = rosnode.get_api_uri(rosgraph.Master("/test_server_restart"), node)
    return xmlrpc.client.ServerProxy(uri).getPid("/test_server_restart")[2]


class ServerRestart(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_server_restart")
        cls.out = tempfile.mkdtemp(prefix="fbet_restart_")
        cls.clock = Latest("/clock", Clock)
        cls.cells = Latest("/fbet_frontier/frontier_cells", conversions.PointCloud2)
        cmd = [
            "roslaunch",
            "fbet",
            "explore_sim.launch",
            "world:=small_room",
            "time_limit_s:=200",
            "output_dir:=" + cls.out,
        ]
        cls.log = open(os.path.join(cls.out, "roslaunch.log"), "w")
        cls.launch = subprocess.Popen(cmd, stdout=cls.log, stderr=subprocess.STDOUT)
        cls.wait_for_sim_time(20.0)
        os.kill(pid_of("/fbet_server"), signal.SIGKILL)
        cls.killed_at = cls.clock.msg.clock.to_sec()
        while rosnode.rosnode_ping("/fbet_server", max_count=1):
            time.sleep(0.1)
        # The same node anew: its parameters are still on the parameter server.
        cls.server = subprocess.Popen(
            ["rosrun", "fbet", "fbet_server", "__name:=fbet_server", "cloud_in:=camera/depth/points"],
            stdout=cls.log,
            stderr=subprocess.STDOUT,
        )
        cls.wait_for_sim_time(cls.killed_at + 15.0)
        cls.compared = cls.compare_frontiers()
        cls.launch.wait(timeout=600)
        with open(os.path.join(cls.out, "report.json")) as f:
            cls.report = json.load(f)

    @classmethod
    def tearDownClass(cls):
        cls.server.terminate()
        cls.server.wait()

    @classmethod
    def wait_for_sim_time(cls, t, timeout_s=300.0):
        deadline = time.time() + timeout_s
        while (cls.clock.msg is None or cls.clock.msg.clock.to_sec() < t) and time.time() < deadline:
            assert cls.launch.poll() is None, "the exploration ended early"
            time.sleep(0.05)
        assert cls.clock.msg.clock.to_sec() >= t, "the simulation stalled"

    @classmethod
    def compare_frontiers(cls, timeout_s=60.0):
        """(fbet_frontier's frontier cells, a recomputation) from one map: the server's full answer
        and the node's last frontier cloud with the same stamp (the newest cloud in the map)."""
        bounds = world_mod.load_world("small_room").bounds
        get_changes = map_checks.service("get_changes", map_checks.GetChanges)
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            answer = get_changes(all_known=True)
            msg = cls.cells.msg
            if msg is not None and msg.header.stamp == answer.stamp:
                keys, states = grid.expand_leaves(
                    *grid.leaves_of(answer.points, answer.sizes, answer.resolution),
                    map_checks.states_of(answer)
                )
                expected = frontier.full_frontiers(grid.codes_of(keys), states, answer.resolution, bounds)
                return node_frontiers(msg, answer.resolution), set(expected), answer.stamp.to_sec()
            time.sleep(0.01)
        return None

    def test_frontiers_equal_a_recomputation_from_the_new_map(self):
        self.assertIsNotNone(self.compared, "no frontier set and map of one stamp")
        got, expected, stamp = self.compared
        self.assertGreater(stamp, self.killed_at)
        self.assertGreater(len(expected), 10)
        self.assertEqual(got, expected)

    def test_the_exploration_goes_on_to_the_end(self):
        self.assertEqual(self.launch.returncode, 0)
        self.assertEqual(self.report["collisions"], 0)
        self.assertGreaterEqual(self.report["final_coverage"], 0.95)
        self.assertGreater(self.report["sim_time_s"], self.killed_at + 30.0)


if __name__ == "__main__":
    rostest.rosrun("fbet", "server_restart", ServerRestart)
