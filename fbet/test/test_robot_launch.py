#!/usr/bin/python3
"""fbet.launch as a robot runs it (robot_launch.test): fbet_frontier explores the small room with
the node's own defaults, sends its goals through the move_base action, and the MAV maps 95 % of
it with no collision; fbet_frontier reports its state and its diagnostics say OK."""
import json
import os
import shutil
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fbet.msg import ExplorationState


class RobotLaunch(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_robot_launch")
        output_dir = rospy.get_param("~output_dir")
        shutil.rmtree(output_dir, ignore_errors=True)  # a report only counts from this run
        cls.states, cls.diagnostics = [], []
        rospy.Subscriber("/fbet_frontier/state", ExplorationState, cls.states.append)
        rospy.Subscriber(
            "/diagnostics",
            DiagnosticArray,
            lambda m: cls.diagnostics.extend(s for s in m.status if "fbet_frontier" in s.name),
        )
        path, deadline = os.path.join(output_dir, "report.json"), time.time() + 540.0
        while not os.path.isfile(path) and time.time() < deadline:
            time.sleep(1.0)
        time.sleep(1.0)  # the file is written at once, but let it close
        assert os.path.isfile(path), "sim_mav wrote no report in 540 s"
        with open(path) as f:
            cls.report = json.load(f)
        cls.params = rospy.get_param("/fbet_frontier")

    def test_the_room_is_explored_without_collision(self):
        self.assertGreaterEqual(self.report["final_coverage"], 0.95)
        self.assertIsNotNone(self.report["time_to"]["95%"])
        self.assertEqual(self.report["collisions"], 0)
        self.assertEqual(self.report["interface"], "action")
        self.assertGreater(self.report["goals"], 2)

    def test_fbet_frontier_runs_on_its_own_defaults(self):
        # Nothing but the robot's wiring was set; what the node put on the server is its R.
        self.assertNotIn("min_gain_fraction", self.params)
        self.assertEqual(self.params["move_base_action"], "move_base")
        self.assertEqual(self.params["sphere_radius_m"], 1.5)

    def test_state_and_diagnostics_are_published(self):
        self.assertTrue(self.states, "no ~state")
        self.assertIn(ExplorationState.EXPLORING, [s.state for s in self.states])
        self.assertTrue(self.diagnostics, "no diagnostics of fbet_frontier")
        levels = [s.level for s in self.diagnostics]
        self.assertIn(DiagnosticStatus.OK, levels)
        self.assertNotIn(DiagnosticStatus.ERROR, levels, [s.message for s in self.diagnostics if s.level])


if __name__ == "__main__":
    rostest.rosrun("fbet", "robot_launch", RobotLaunch)
