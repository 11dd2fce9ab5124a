#!/usr/bin/python3
"""fbet_server with the simulated camera flying the office: the map, every service, bad input."""
import os
import sys
import tempfile
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
from fbet.msg import MapUpdate
from fbet.srv import GetChanges, GetNeighbors, GetSphereStats, SaveMap
from nav_msgs.msg import OccupancyGrid
from std_msgs.msg import Header
from std_srvs.srv import Empty
from visualization_msgs.msg import MarkerArray

from fbet.nodes import conversions
from fbet.sim import world as world_mod

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import map_checks  # noqa: E402

PKG = "fbet"


def box_distance(points, boxes):
    """Distance from each point to the nearest box (0 inside one), and depth inside the deepest."""
    nearest = np.clip(points[:, None, :], boxes[None, :, :3], boxes[None, :, 3:])
    outside = np.sqrt(np.min(np.sum((nearest - points[:, None, :]) ** 2, axis=2), axis=1))
    depth = np.min(
        np.minimum(points[:, None, :] - boxes[None, :, :3], boxes[None, :, 3:] - points[:, None, :]), axis=2
    )
    return outside, np.max(depth, axis=1)


def drawn_occupied(msg):
    """The cube lists of an occupied-cell MarkerArray that hold cells, each with a colour per cell."""
    return [m for m in msg.markers if m.points and len(m.colors) == len(m.points)]


class SimMapping(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_sim_mapping")
        cls.world = world_mod.load_world(rospy.get_param("~world", "office"))
        assert map_checks.wait_until_done("/sim_camera/done", 600.0), "the flight did not finish"
        # The test node's first call: every known cell, as for any new client.
        first = map_checks.service("get_changes", GetChanges)(all_known=False)
        cls.first_full, cls.first_count = first.full, int(
            np.sum(np.asarray(first.sizes, dtype=np.int64) ** 3)
        )
        cls.resolution, cls.cells, cls.keys, cls.states = map_checks.full_map()

    def test_first_call_of_a_client_is_the_whole_map(self):
        self.assertTrue(self.first_full)
        self.assertEqual(self.first_count, len(self.states))
        self.assertGreater(len(self.states), 10000)
        self.assertEqual(set(np.unique(self.states)), {MapUpdate.FREE, MapUpdate.OCCUPIED})

    def test_map_agrees_with_the_world(self):
        centers = map_checks.grid.centers_of(self.keys, self.resolution)
        occupied = centers[self.states == MapUpdate.OCCUPIED]
        free = centers[self.states == MapUpdate.FREE]
        distance, _ = box_distance(occupied, self.world.boxes)
        # A hit marks the cell holding a surface point: its centre is within half a diagonal.
        self.assertLessEqual(distance.max(), 0.87 * self.resolution + 1e-6)
        _, depth = box_distance(free, self.world.boxes)
        self.assertLess(np.mean(depth > self.resolution), 0.001)
        floor = np.mean(np.abs(occupied[:, 2]) < self.resolution)
        self.assertGreater(floor, 0.1)

    def test_neighbors_match_the_map(self):
        map_checks.check_neighbors(self, self.resolution, self.cells, self.keys)

    def test_sphere_counts_match_brute_force(self):
        rng = np.random.default_rng(4)
        free = self.keys[self.states == MapUpdate.FREE]
        centers = map_checks.grid.centers_of(free[rng.choice(len(free), 5, replace=False)], self.resolution)
        map_checks.check_spheres(self, self.resolution, self.cells, centers, 0.55)
        # Clipped to a box that cuts every sphere (the centres' cells lie in it).
        low = centers.min(axis=0) - 0.27
        map_checks.check_spheres(
            self,
            self.resolution,
            self.cells,
            centers,
            0.55,
            np.concatenate([low, centers.max(axis=0) + 0.13]),
        )

    def test_malformed_requests_get_an_error_answer(self):
        neighbors = map_checks.service("get_neighbors", GetNeighbors)
        spheres = map_checks.service("get_sphere_stats", GetSphereStats)
        answer = neighbors(points=np.array([1.0, 2.0, 3.0, 4.0], np.float32))
        self.assertFalse(answer.success)
        self.assertIn("multiple of 3", answer.message)
        self.assertFalse(neighbors(points=np.array([np.nan, 1.0, 1.0], np.float32)).success)
        unclipped = np.zeros(0, np.float32)
        self.assertFalse(spheres(centers=np.ones(3, np.float32), radius=0.0, bounds=unclipped).success)
        self.assertFalse(spheres(centers=np.ones(3, np.float32), radius=-1.0, bounds=unclipped).success)
        for bounds in ([0.0, 0.0, 0.0, 1.0, 1.0], [1.0, 1.0, 1.0, 0.0, 0.0, 0.0], [np.nan, 0, 0, 1, 1, 1]):
            answer = spheres(centers=np.ones(3, np.float32), radius=0.5, bounds=np.array(bounds, np.float32))
            self.assertFalse(answer.success, bounds)
            self.assertIn("bounds", answer.message)
        self.assertFalse(map_checks.service("save_map", SaveMap)(path="/tmp/map.txt").success)
        self.assertEqual(len(map_checks.full_map()[3]), len(self.states))  # nothing lost

    def test_markers_draw_every_known_cell_in_octomap_server_colours(self):
        for topic, rgb, state in (
            ("/occupied_cells_vis_array", (0, 0, 1), MapUpdate.OCCUPIED),
            ("/free_cells_vis_array", (0, 1, 0), MapUpdate.FREE),
        ):
            msg = rospy.wait_for_message(topic, MarkerArray, timeout=30.0)
            drawn = [m for m in msg.markers if m.points]
            self.assertTrue(drawn, topic)
            cells = 0
            for m in drawn:
                self.assertEqual((m.color.r, m.color.g, m.color.b), rgb)
                self.assertEqual(m.header.frame_id, "map")
                cells += len(m.points) * int(round(m.scale.x / self.resolution)) ** 3
            self.assertEqual(cells, int(np.sum(self.states == state)), topic)
        # Occupied cells by height (height_map): blue at the lowest, green at the highest, no red.
        msg = rospy.wait_for_message("/occupied_cells_vis_array", MarkerArray, timeout=30.0)
        points = [(p.z, c) for m in drawn_occupied(msg) for p, c in zip(m.points, m.colors)]
        self.assertEqual(len(points), sum(len(m.points) for m in msg.markers))  # a colour for every cell
        lowest, highest = min(points, key=lambda zc: zc[0])[1], max(points, key=lambda zc: zc[0])[1]
        self.assertEqual((lowest.r, lowest.g, lowest.b), (0.0, 0.0, 1.0))
        self.assertEqual((highest.r, highest.g, highest.b), (0.0, 1.0, 0.0))
        self.assertTrue(all(c.r == 0.0 for _, c in points))

    def test_projected_map_and_occupied_centres_follow_the_map(self):
        """projected_map: a 2D cell is occupied where an occupied cell lies above it, free where
        only free ones do, unknown elsewhere; octomap_point_cloud_centers: the occupied leaves."""
        grid_msg = rospy.wait_for_message("/projected_map", OccupancyGrid, timeout=30.0)
        res = self.resolution
        self.assertEqual(grid_msg.header.frame_id, "map")
        self.assertAlmostEqual(grid_msg.info.resolution, res, places=6)
        columns = {}
        for (kx, ky, _), state in zip(self.keys.tolist(), self.states.tolist()):
            columns[(kx, ky)] = max(columns.get((kx, ky), 0), 100 if state == MapUpdate.OCCUPIED else 1)
        lo = self.keys[:, :2].min(axis=0)
        width, height = self.keys[:, 0].max() - lo[0] + 1, self.keys[:, 1].max() - lo[1] + 1
        self.assertEqual((grid_msg.info.width, grid_msg.info.height), (width, height))
        self.assertAlmostEqual(
            grid_msg.info.origin.position.x, (lo[0] - map_checks.grid.KEY_OFFSET) * res, places=4
        )
        expected = np.full((height, width), -1, dtype=np.int8)
        for (kx, ky), value in columns.items():
            expected[ky - lo[1], kx - lo[0]] = 100 if value == 100 else 0
        got = np.array(grid_msg.data, dtype=np.int8).reshape(height, width)
        np.testing.assert_array_equal(got, expected)
        self.assertGreater(np.sum(got == 100), 100)
        self.assertGreater(np.sum(got == -1), 0)

        cloud = rospy.wait_for_message("/octomap_point_cloud_centers", conversions.PointCloud2, timeout=30.0)
        answer = map_checks.service("get_changes", GetChanges)(all_known=True)
        occupied = np.frombuffer(answer.states, np.uint8) == MapUpdate.OCCUPIED
        expected_centres = answer.points.reshape(-1, 3)[occupied]
        self.assertEqual(
            sorted(map(tuple, np.round(conversions.cloud_to_xyz(cloud) / res * 2).tolist())),
            sorted(map(tuple, np.round(expected_centres / res * 2).tolist())),
        )

    def test_save_map(self):
        path = os.path.join(tempfile.mkdtemp(), "office.bt")
        answer = map_checks.service("save_map", SaveMap)(path=path)
        self.assertTrue(answer.success, answer.message)
        self.assertGreater(os.path.getsize(path), 1000)

    def test_zz_bad_clouds_then_reset(self):
        """Runs last (names sort): it changes the map."""
        pub = rospy.Publisher("/camera/depth/points", conversions.PointCloud2, queue_size=5)
        updates = []
        got = threading.Event()
        sub = rospy.Subscriber(
            "/fbet_server/map_updates", MapUpdate, lambda m: (updates.append(m), got.set())
        )
        while pub.get_num_connections() == 0:
            time.sleep(0.05)  # wall time: the simulated clock stopped with the flight
        before = len(map_checks.full_map()[3])
        nan, inf = float("nan"), float("inf")
        # No transform from this frame: the cloud is dropped, the map stays.
        pub.publish(conversions.xyz_to_cloud([[1.0, 1.0, 1.0]], Header(frame_id="no_such_frame")))
        points = [[nan, nan, nan], [inf, 0.0, 0.0], [1.05, 1.05, 1.05]]
        pub.publish(conversions.xyz_to_cloud(points, Header(frame_id="map")))
        self.assertTrue(got.wait(10.0))
        self.assertEqual((updates[0].points_inserted, updates[0].points_dropped), (1, 2))
        got.clear()
        pub.publish(conversions.xyz_to_cloud(np.zeros((0, 3)), Header(frame_id="map")))
        self.assertTrue(got.wait(10.0))
        self.assertEqual(updates[1].points_inserted, 0)
        sub.unregister()
        self.assertGreaterEqual(len(map_checks.full_map()[3]), before)

        map_checks.service("reset", Empty)()
        after = map_checks.service("get_changes", GetChanges)(all_known=False)
        self.assertTrue(after.full)
        self.assertEqual(len(after.states), 0)


if __name__ == "__main__":
    # Results under the test's own name (rostest passes it as the node name): two variants run.
    rostest.rosrun(
        PKG,
        next((a.split(":=", 1)[1] for a in sys.argv if a.startswith("__name:=")), "sim_mapping"),
        SimMapping,
    )
