#!/usr/bin/python3
"""The diagnostics' rules on the real nodes, in the order a run meets them: fbet_server WARNs when
no cloud came for 5 s, ERRORs when clouds arrive and none is inserted, WARNs when some are skipped,
says OK when all are inserted; fbet_frontier WARNs without a fresh robot pose and when an update
fails. A reset of the server's map clears fbet_frontier's blacklist, and a server started again
with ~map_file answers the saved map at once (and its new epoch clears the blacklist too)."""
import os
import sys
import subprocess
import tempfile
import time
import unittest

import numpy as np
import rosnode
import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fbet.srv import BlacklistRegion, GetChanges, SaveMap
from geometry_msgs.msg import Point
from std_msgs.msg import Header
from std_srvs.srv import Empty

from fbet.nodes import conversions

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from map_checks import wall_points  # noqa: E402

SENSOR = "sensor"


class Claims(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_claims")
        cls.status = {}  # name -> latest DiagnosticStatus
        rospy.Subscriber(
            "/diagnostics", DiagnosticArray, lambda m: cls.status.update({s.name: s for s in m.status})
        )
        cls.tf = tf2_ros.TransformBroadcaster()
        cls.pub = rospy.Publisher("/cloud", conversions.PointCloud2, queue_size=10)
        rospy.wait_for_service("/fbet_server/get_changes", 30.0)
        rospy.wait_for_service("/fbet_frontier/blacklist", 30.0)
        cls.x = 0.0

    def wait_for(self, name, level, text, timeout=20.0, act=None):
        """Waits until the latest status whose name contains `name` has `level` and `text` in its
        message, calling act() meanwhile; returns that status."""
        deadline = time.time() + timeout
        while time.time() < deadline:
            if act:
                act()
            s = next((s for n, s in list(self.status.items()) if name in n), None)
            if s is not None and s.level == level and text in s.message:
                return s
            time.sleep(0.2)
        self.fail(
            "no %s status with level %d saying %r: %s" % (name, level, text, s and (s.level, s.message))
        )

    def cloud(self, with_tf=True):
        self.x += 0.1
        stamp = rospy.Time.now()
        if with_tf:
            self.tf.sendTransform(
                conversions.transform("map", SENSOR, stamp, (self.x, 0.0, 1.0), (-0.5, 0.5, -0.5, 0.5))
            )
            time.sleep(0.02)
        self.pub.publish(conversions.xyz_to_cloud(wall_points(3.0), Header(stamp=stamp, frame_id=SENSOR)))

    def value(self, status, key):
        return next(v.value for v in status.values if v.key == key)

    def test_the_rules_in_the_order_a_run_meets_them(self):
        self.wait_for("fbet_server", DiagnosticStatus.WARN, "no cloud on /cloud for", timeout=30.0)
        self.wait_for(
            "fbet_server",
            DiagnosticStatus.ERROR,
            "clouds arrive but none is inserted",
            act=lambda: self.cloud(with_tf=False),
        )
        flip = [False]

        def mixed():
            flip[0] = not flip[0]
            self.cloud(with_tf=flip[0])

        self.wait_for("fbet_server", DiagnosticStatus.WARN, "clouds skipped in the last", act=mixed)
        self.wait_for("fbet_server", DiagnosticStatus.OK, "mapping", act=self.cloud)
        # fbet_frontier has a map but no tf for base_link: no decisions, said as a WARN.
        self.wait_for("fbet_frontier", DiagnosticStatus.WARN, "no fresh robot pose (base_link in map)")

        # A blacklisted region; the server's reset (a new epoch) clears it.
        blacklist = rospy.ServiceProxy("/fbet_frontier/blacklist", BlacklistRegion)
        self.assertTrue(blacklist(center=Point(1.0, 0.0, 1.0), radius=0.5, reason="").success)
        s = self.wait_for("fbet_frontier", DiagnosticStatus.WARN, "")
        deadline = time.time() + 10.0
        while self.value(s, "blacklisted regions") != "1" and time.time() < deadline:
            s = self.wait_for("fbet_frontier", DiagnosticStatus.WARN, "")
        self.assertEqual(self.value(s, "blacklisted regions"), "1")
        rospy.ServiceProxy("/fbet_server/reset", Empty)()
        self.cloud()
        deadline = time.time() + 15.0
        while self.value(s, "blacklisted regions") != "0" and time.time() < deadline:
            self.cloud()
            time.sleep(0.3)
            s = next(s for n, s in self.status.items() if "fbet_frontier" in n)
        self.assertEqual(self.value(s, "blacklisted regions"), "0", "the reset did not clear the blacklist")

        # The saved map, and the server killed: fbet_frontier's updates fail, said as a WARN.
        for _ in range(3):
            self.cloud()
        time.sleep(1.0)
        path = os.path.join(tempfile.mkdtemp(prefix="fbet_claims_"), "map.bt")
        self.assertTrue(
            rospy.ServiceProxy("/fbet_server/save_map", SaveMap)(path=path, overwrite=False).success
        )
        get_changes = rospy.ServiceProxy("/fbet_server/get_changes", conversions.numpy_service(GetChanges))
        saved = get_changes(all_known=True)
        self.assertTrue(
            rospy.ServiceProxy("/fbet_frontier/blacklist", BlacklistRegion)(
                center=Point(2.0, 0.0, 1.0), radius=0.5, reason=""
            ).success
        )
        rosnode.kill_nodes(["/fbet_server"])
        self.wait_for("fbet_frontier", DiagnosticStatus.WARN, "get_changes failed")

        # Started again with ~map_file: the same map at once, a new epoch, the blacklist cleared.
        server = subprocess.Popen(
            [
                "rosrun",
                "fbet",
                "fbet_server",
                "__name:=fbet_server",
                "_resolution:=0.1",
                "_map_file:=" + path,
                "cloud_in:=/cloud",
            ]
        )
        self.addCleanup(server.terminate)
        rospy.wait_for_service("/fbet_server/get_changes", 30.0)
        loaded = get_changes(all_known=True)
        self.assertNotEqual(loaded.epoch, saved.epoch)
        self.assertEqual(bytes(loaded.states), bytes(saved.states))
        np.testing.assert_array_equal(np.asarray(loaded.points), np.asarray(saved.points))
        self.assertGreater(len(loaded.states), 1000)
        deadline = time.time() + 20.0
        while time.time() < deadline:
            s = next(s for n, s in self.status.items() if "fbet_frontier" in n)
            if self.value(s, "blacklisted regions") == "0" and "get_changes failed" not in s.message:
                break
            time.sleep(0.3)
        self.assertEqual(self.value(s, "blacklisted regions"), "0", "the restart did not clear the blacklist")


if __name__ == "__main__":
    rostest.rosrun("fbet", "claims", Claims)
