#!/usr/bin/python3
"""Two simulated MAVs explore the small room together through the real launch file and nodes
(explore_sim.launch robots:=2): the team covers it with no collision, between the vehicles
neither, both fly and share their goals on /team_goals and the regions they blacklist on
/team_blacklist, their goals are rarely within the claim radius of each other; and when one
vehicle's fbet_frontier dies, the other explores the room on its own."""
import collections
import os
import sys
import tempfile
import threading
import time
import unittest

import numpy as np
import rosnode
import rospy
import rostest
from fbet.msg import TeamBlacklist, TeamGoal
from rosgraph_msgs.msg import Clock

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_explore_sim import explore  # noqa: E402

RADIUS_M = 0.2  # explore_sim.launch's radius_m


class TeamSim(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_team_sim")
        cls.heard = collections.Counter()  # messages on /team_goals per vehicle (its robot_frame)
        cls.blacklisted = collections.Counter()  # regions shared on /team_blacklist per vehicle
        subs = [
            rospy.Subscriber("/team_goals", TeamGoal, lambda m: cls.heard.update([m.vehicle])),
            rospy.Subscriber("/team_blacklist", TeamBlacklist, lambda m: cls.blacklisted.update([m.vehicle])),
        ]
        cls.dirs = [tempfile.mkdtemp(prefix="fbet_team_") for _ in range(2)]
        cls.team = explore(cls.dirs[0], "robots:=2", "time_limit_s:=150")
        for sub in subs:
            sub.unregister()
        clock, cls.killed = {"t": 0.0}, {}
        clock_sub = rospy.Subscriber("/clock", Clock, lambda m: clock.update(t=m.clock.to_sec()))

        def kill_one():
            while clock["t"] < 10.0:
                time.sleep(0.05)
            cls.killed["t"] = clock["t"]
            rosnode.kill_nodes(["/mav1/fbet_frontier"])

        threading.Thread(target=kill_one, daemon=True).start()
        cls.dropout = explore(cls.dirs[1], "robots:=2", "time_limit_s:=250")
        clock_sub.unregister()

    def test_the_team_covers_the_room_without_collisions(self):
        report, rows = self.team
        self.assertEqual(report["robots"], 2)
        self.assertEqual(report["stop_reason"], "exploration complete")
        self.assertGreaterEqual(report["final_coverage"], 0.99)
        self.assertEqual(report["collisions"], 0)
        self.assertEqual([v["vehicle_collisions"] for v in report["vehicles"]], [0, 0])
        # From the trajectories themselves: never closer than two radii, always inside the room.
        a, b = rows[:, 2:5], rows[:, 6:9]
        self.assertGreaterEqual(np.linalg.norm(a - b, axis=1).min(), 2 * RADIUS_M)
        for p in (a, b):
            self.assertTrue(np.all((p >= [0, 0, 0]) & (p <= [4.0, 3.0, 2.4])))

    def test_both_vehicles_fly_decide_and_share_their_goals(self):
        report, _ = self.team
        self.assertEqual([v["name"] for v in report["vehicles"]], ["mav0", "mav1"])
        for v in report["vehicles"]:
            self.assertGreater(v["path_length_m"], 3.0, v["name"])
            self.assertGreater(v["goals"], 3, v["name"])
            self.assertGreater(v["sent_bytes_per_s"], 1e5, v["name"])  # a 160 x 120 cloud at 10 Hz: 2.3 MB/s
        for node in ("mav0/fbet_frontier", "mav1/fbet_frontier"):
            self.assertIsNotNone(report["per_update"][node], node)
        self.assertEqual(sorted(self.heard), ["mav0/base_link", "mav1/base_link"])
        self.assertTrue(all(n > 3 for n in self.heard.values()), self.heard)
        # The goals sim_mav aborts (it cannot see them) are shared: the small room has some.
        self.assertGreater(sum(self.blacklisted.values()), 0)
        self.assertLessEqual(set(self.blacklisted), {"mav0/base_link", "mav1/base_link"})

    def test_goals_are_rarely_within_the_claim_radius_of_each_other(self):
        report, _ = self.team
        self.assertLess(report["goals_within_claim_radius"], 0.05)

    def test_when_one_vehicle_drops_out_the_other_explores_on(self):
        report, rows = self.dropout
        self.assertIn("t", self.killed)
        self.assertEqual(report["stop_reason"], "exploration complete")
        self.assertGreaterEqual(report["final_coverage"], 0.99)
        self.assertEqual(report["collisions"], 0)
        # mav1 stops once its last goal is done; mav0 flies on.
        later = rows[rows[:, 0] >= self.killed["t"] + 30.0]
        self.assertGreater(len(later), 50)
        self.assertEqual(np.ptp(later[:, 6:9], axis=0).max(), 0.0)
        self.assertGreater(np.ptp(later[:, 2:5], axis=0).max(), 1.0)


if __name__ == "__main__":
    rostest.rosrun("fbet", "team_sim", TeamSim)
