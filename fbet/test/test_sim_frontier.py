#!/usr/bin/python3
"""fbet_server + fbet_frontier with the simulated camera: goals, markers, the incremental frontier
set against a full recomputation, and a restart of fbet_frontier mid-flight."""
import os
import sys
import threading
import time
import unittest

import numpy as np
import rosnode
import rospy
import rostest
from fbet.msg import MapUpdate
from fbet.srv import BlacklistRegion
from geometry_msgs.msg import Point, PoseStamped
from std_msgs.msg import Bool, Header
from std_srvs.srv import Empty
from visualization_msgs.msg import Marker, MarkerArray

from fbet.core import frontier, grid
from fbet.nodes import conversions
from fbet.sim import world as world_mod

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import map_checks  # noqa: E402


class Latest:
    """The latest message of a topic."""

    def __init__(self, topic, msg_type):
        self.msg = None
        self.count = 0
        self.event = threading.Event()
        rospy.Subscriber(topic, msg_type, self._on)

    def _on(self, msg):
        self.msg = msg
        self.count += 1
        self.event.set()


def reference_frontiers(bounds):
    """The frontiers of the whole map, recomputed with fbet_frontier's rule."""
    resolution, cells, keys, states = map_checks.full_map()
    rule = rospy.get_param("/fbet_frontier/require_free_neighbor", False)
    return resolution, frontier.full_frontiers(grid.codes_of(keys), states, resolution, bounds, rule)


def node_frontiers(cloud_msg, resolution):
    return set(grid.codes_of(grid.keys_of(conversions.cloud_to_xyz(cloud_msg), resolution)).tolist())


class SimFrontier(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_sim_frontier")
        cls.world = world_mod.load_world("office")
        cls.goal = Latest("/fbet_frontier/goal", PoseStamped)
        cls.cells = Latest("/fbet_frontier/frontier_cells", conversions.PointCloud2)
        cls.cell_markers = Latest("/frontier_cells_vis_array", MarkerArray)
        cls.goal_marker = Latest("/frontier_goal_marker", Marker)
        cls.complete = Latest("/fbet_frontier/exploration_complete", Bool)
        updates = Latest("/fbet_server/map_updates", MapUpdate)
        # Restart fbet_frontier a third of the way through the flight (163 frames at 5 Hz).
        while updates.count < 50 and not rospy.is_shutdown():
            time.sleep(0.01)
        cls.goals_before_restart = cls.goal.count
        rosnode.kill_nodes(["/fbet_frontier"])
        assert map_checks.wait_until_done("/sim_camera/done", 600.0), "the flight did not finish"
        cls.resolution, cls.expected = cls.settle()

    @classmethod
    def settle(cls, timeout_s=60.0):
        """Waits until fbet_frontier has caught up with the map: its frontier cloud equals the full
        recomputation (or the timeout passes); returns (resolution, reference)."""
        deadline = time.time() + timeout_s
        while True:
            resolution, expected = reference_frontiers(cls.world.bounds)
            if cls.cells.msg is not None and node_frontiers(cls.cells.msg, resolution) == set(expected):
                return resolution, expected
            if time.time() > deadline:
                return resolution, expected
            time.sleep(0.5)

    def test_incremental_frontiers_equal_a_full_recomputation_after_a_restart(self):
        self.assertGreater(self.goals_before_restart, 0)
        got = node_frontiers(self.cells.msg, self.resolution)
        self.assertGreater(len(self.expected), 100)
        self.assertEqual(got, set(self.expected))

    def test_goal_is_a_frontier_cell_inside_the_bounds(self):
        pose = self.goal.msg
        self.assertEqual(pose.header.frame_id, "map")
        p = np.array([pose.pose.position.x, pose.pose.position.y, pose.pose.position.z])
        self.assertTrue(self.world.inside_bounds(p), p)
        code = int(grid.codes_of(grid.keys_of(p, self.resolution))[0])
        self.assertIn(code, self.expected)  # a free cell with an unknown neighbour
        q = pose.pose.orientation
        self.assertAlmostEqual(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0, places=5)

    def test_markers_have_the_documented_colours(self):
        cells = [m for m in self.cell_markers.msg.markers if m.points]
        self.assertTrue(cells)
        for m in cells:
            self.assertEqual((m.color.r, m.color.g, m.color.b), (1.0, 0.0, 0.0))
        goal = self.goal_marker.msg
        self.assertEqual((goal.color.r, goal.color.g, goal.color.b), (1.0, 1.0, 0.0))
        self.assertEqual(goal.type, Marker.CUBE)
        self.assertAlmostEqual(goal.pose.position.x, self.goal.msg.pose.position.x, places=5)

    def test_exploration_is_not_complete_after_a_partial_flight(self):
        self.assertFalse(self.complete.msg.data)

    def test_zz_blacklisting_everything_completes_exploration(self):
        rospy.wait_for_service("/fbet_frontier/blacklist", 10.0)
        blacklist = rospy.ServiceProxy("/fbet_frontier/blacklist", BlacklistRegion)
        for center, radius in (
            (Point(1, 1, 1), 0.0),
            (Point(3.5, 3.0, 1.5), 20.0),
            (Point(1, 1, 1), float("inf")),
            (Point(float("nan"), 1, 1), 0.5),
            (Point(1, 1, 1), float("nan")),
        ):
            answer = blacklist(center=center, radius=radius)
            self.assertFalse(answer.success, (center, radius))
            self.assertTrue(answer.message)
        self.assertFalse(self.complete.msg.data)  # nothing refused took effect
        for x, y in (
            (2.0, 2.0),
            (5.5, 2.0),
            (2.0, 5.0),
            (5.5, 5.0),
        ):  # the office, within ~max_blacklist_radius_m
            self.assertTrue(blacklist(center=Point(x, y, 1.5), radius=5.0).success)
        # The next map update makes the node re-select; nudge it with one more (tiny) cloud.
        map_checks.service("get_changes", map_checks.GetChanges)(all_known=False)
        deadline = time.time() + 20.0
        pub = rospy.Publisher("/camera/depth/points", conversions.PointCloud2, queue_size=1)
        while not (self.complete.msg is not None and self.complete.msg.data) and time.time() < deadline:
            pub.publish(conversions.xyz_to_cloud([[1.0, 1.0, 1.0]], Header(frame_id="map")))
            time.sleep(0.5)
        self.assertTrue(self.complete.msg.data)
        # Cleared, the frontiers are goals again.
        rospy.ServiceProxy("/fbet_frontier/clear_blacklist", Empty)()
        deadline = time.time() + 20.0
        while self.complete.msg.data and time.time() < deadline:
            pub.publish(conversions.xyz_to_cloud([[1.0, 1.0, 1.0]], Header(frame_id="map")))
            time.sleep(0.5)
        self.assertFalse(self.complete.msg.data)


if __name__ == "__main__":
    # Results under the test's own name (rostest passes it as the node name): two variants run.
    rostest.rosrun(
        "fbet",
        next((a.split(":=", 1)[1] for a in sys.argv if a.startswith("__name:=")), "sim_frontier"),
        SimFrontier,
    )
