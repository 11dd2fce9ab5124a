#!/usr/bin/python3
"""fbet_server on a real recording (TUM RGB-D fr3/cabinet): the floor is mapped, queries are exact."""
import os
import sys
import time
import unittest

import numpy as np
import rospy
import rostest
from fbet.msg import FrontierStats, MapUpdate

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import map_checks  # noqa: E402


class TumMapping(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_tum_mapping")
        cls.stats = []
        rospy.Subscriber("/fbet_frontier/stats", FrontierStats, cls.stats.append, queue_size=100)
        assert map_checks.wait_until_done("/tum_player/done", 600.0), "the player did not finish"
        cls.resolution, cls.cells, cls.keys, cls.states = map_checks.full_map()
        count, deadline = -1, time.time() + 30.0
        while count != len(cls.stats) and time.time() < deadline:  # fbet_frontier's last update
            count = len(cls.stats)
            time.sleep(2.0)
        cls.centers = map_checks.grid.centers_of(cls.keys, cls.resolution)

    def test_floor_plane_holds_a_large_share_of_the_occupied_cells(self):
        occupied = self.centers[self.states == MapUpdate.OCCUPIED]
        self.assertGreater(len(occupied), 5000)
        on_floor = np.abs(occupied[:, 2]) <= 2 * self.resolution
        rospy.loginfo("occupied cells %d, on the floor plane %.1f %%", len(occupied), 100 * on_floor.mean())
        self.assertGreater(on_floor.mean(), float(rospy.get_param("~min_floor_share")))
        # Nothing solid far below the floor: the poses and the depth scale are right.
        self.assertLess(np.mean(occupied[:, 2] < -0.3), 0.01)

    def test_free_space_lies_above_the_floor(self):
        free = self.centers[self.states == MapUpdate.FREE]
        self.assertGreater(
            len(free), 2 * np.sum(self.states == MapUpdate.OCCUPIED)
        )  # rays clear more than they hit
        self.assertLess(np.mean(free[:, 2] < -0.2), 0.01)

    def test_queries_are_exact_on_real_data(self):
        map_checks.check_neighbors(self, self.resolution, self.cells, self.keys)
        rng = np.random.default_rng(2)
        centers = self.centers[rng.choice(len(self.centers), 4, replace=False)]
        map_checks.check_spheres(self, self.resolution, self.cells, centers, 0.4)

    def test_fbet_frontier_chooses_frontier_goals_without_bounds(self):
        self.assertTrue(self.stats, "no stats from fbet_frontier")
        last = self.stats[-1]
        self.assertTrue(last.has_goal)
        self.assertGreater(last.frontier_cells, 100)
        goal = np.array([[last.goal.position.x, last.goal.position.y, last.goal.position.z]])
        key = map_checks.grid.keys_of(goal, self.resolution)
        self.assertEqual(self.cells.get(int(map_checks.grid.codes_of(key)[0])), MapUpdate.FREE)
        neighbors = map_checks.grid.codes_of(key + np.array(map_checks.neighbor_offsets()))
        self.assertIn(MapUpdate.UNKNOWN, [self.cells.get(int(c), MapUpdate.UNKNOWN) for c in neighbors])


if __name__ == "__main__":
    rostest.rosrun("fbet", "tum_mapping", TumMapping)
