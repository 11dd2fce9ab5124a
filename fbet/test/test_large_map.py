#!/usr/bin/python3
"""fbet_frontier started, without bounds, against an fbet_server holding a map whose known space
spans 300 x 300 m at 0.05 m (two small scanned rooms far apart): it rebuilds its frontiers from the
whole map and publishes ~stats with the frontier cells of both rooms and a goal, within 30 s."""
import os
import subprocess
import tempfile
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from fbet.msg import FrontierStats
from geometry_msgs.msg import TransformStamped

from fbet.bench.rebuild_benchmark import write_grids
from fbet.core import frontier, grid
from fbet.nodes import conversions

RES = 0.05
ROOMS_M = [(0.0, 0.0, 0.0), (300.0, 300.0, 0.0)]  # the lowest corner of each scanned room


def room():
    """A scan's known space: 2 x 2 x 1 m, occupied floor, free above it, unknown around."""
    states = np.full((40, 40, 20), frontier.FREE, dtype=np.uint8)
    states[:, :, 0] = frontier.OCCUPIED
    return states


class LargeMap(unittest.TestCase):
    def test_a_restarted_client_of_a_300_m_map_decides_within_30_s(self):
        out = tempfile.mkdtemp(prefix="fbet_large_map_")
        path = os.path.join(out, "two_rooms.bt")
        write_grids([(grid.keys_of(corner, RES)[0], room()) for corner in ROOMS_M], RES, path)
        stats, cells = [], []
        rospy.Subscriber("/fbet_frontier/stats", FrontierStats, stats.append)
        rospy.Subscriber("/fbet_frontier/frontier_cells", conversions.PointCloud2, cells.append)
        tf = TransformStamped()
        tf.header.stamp, tf.header.frame_id, tf.child_frame_id = rospy.Time.now(), "map", "base_link"
        tf.transform.translation.x = tf.transform.translation.y = tf.transform.translation.z = 0.5
        tf.transform.rotation.w = 1.0
        broadcaster = tf2_ros.StaticTransformBroadcaster()
        broadcaster.sendTransform(tf)
        log = open(os.path.join(out, "roslaunch.log"), "w")
        launch = subprocess.Popen(
            ["roslaunch", "fbet", "fbet.launch", "map_file:=" + path, "resolution:=%g" % RES],
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        try:
            start = time.monotonic()
            while time.monotonic() - start < 30.0 and not (stats and cells and stats[-1].has_goal):
                time.sleep(0.1)
            elapsed = time.monotonic() - start
            self.assertTrue(stats, "no ~stats within 30 s of the launch")
            self.assertTrue(stats[-1].has_goal, "no goal within 30 s")
            print("large map: ~stats with a goal %.1f s after the launch" % elapsed)
        finally:
            launch.terminate()
            launch.wait()
        found = conversions.cloud_to_xyz(cells[-1])
        # The rooms cell by cell, as scanned (fbet_frontier rebuilt from the pruned leaves).
        expected = frontier.full_frontiers(*self.cells(), RES)
        self.assertEqual(stats[-1].frontier_cells, len(found))
        self.assertEqual(len(found), len(expected))
        for corner in ROOMS_M:
            near = np.all((found >= np.array(corner) - RES) & (found <= np.array(corner) + [2, 2, 1]), axis=1)
            self.assertGreater(near.sum(), 1000, "no frontier cells found at the room at %s" % (corner,))

    @staticmethod
    def cells():
        """The known cells of the two rooms (codes, states)."""
        codes, states = [], []
        for corner in ROOMS_M:
            s = room()
            keys = np.argwhere(s > 0) + grid.keys_of(corner, RES)[0]
            codes.append(grid.codes_of(keys))
            states.append(s[s > 0])
        return np.concatenate(codes), np.concatenate(states)


if __name__ == "__main__":
    rospy.init_node("test_large_map")
    rostest.rosrun("fbet", "large_map", LargeMap)
