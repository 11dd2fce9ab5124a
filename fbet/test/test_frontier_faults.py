#!/usr/bin/python3
"""fbet_frontier on a clock this test owns: without a fresh robot pose it decides nothing and says
so, without waiting; goals time out while clouds stop; time jumping back is survived by both nodes."""
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray
from fbet.msg import ExplorationState, FrontierStats, MapUpdate
from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from fbet.nodes import conversions

OPTICAL = (-0.5, 0.5, -0.5, 0.5)  # z forward along the map's x


def scan(n=40):
    """Points on a wall 3 m ahead and on a floor, as an optical frame sees them."""
    s = np.linspace(-1.0, 1.0, n)
    u, v = np.meshgrid(s, s)
    return np.stack([u.ravel(), v.ravel() * 0.5, np.full(u.size, 3.0)], axis=1).astype(np.float32)


class SensorClock(unittest.TestCase):
    """A sensor and a robot on a clock the test owns: frame() publishes one cloud and returns the
    FrontierStats of the update that used it."""

    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_" + cls.__name__.lower())
        cls.clock_pub = rospy.Publisher("/clock", Clock, queue_size=1, latch=True)
        cls.cloud_pub = rospy.Publisher("/cloud", conversions.PointCloud2, queue_size=5)
        cls.tf = tf2_ros.TransformBroadcaster()
        cls.cond = threading.Condition()
        cls.stats, cls.updates, cls.goals = [], [], []
        rospy.Subscriber("/fbet_frontier/stats", FrontierStats, lambda m: cls.keep(cls.stats, m))
        rospy.Subscriber("/fbet_server/map_updates", MapUpdate, lambda m: cls.keep(cls.updates, m))
        rospy.Subscriber("/fbet_frontier/goal", PoseStamped, lambda m: cls.keep(cls.goals, m))
        cls.t = 100.0
        cls.x = 0.0
        cls.tick(0.0)
        while cls.cloud_pub.get_num_connections() == 0:
            time.sleep(0.05)
        for _ in range(5):
            cls.frame()

    @classmethod
    def keep(cls, store, msg):
        with cls.cond:
            store.append(msg)
            cls.cond.notify_all()

    @classmethod
    def tick(cls, dt, robot_tf=True):
        """Advances the clock by dt and publishes the robot's and the sensor's tf at the new time."""
        cls.t += dt
        stamp = rospy.Time.from_sec(cls.t)
        cls.clock_pub.publish(Clock(clock=stamp))
        transforms = [conversions.transform("map", "sensor", stamp, (cls.x, 0.0, 1.0), OPTICAL)]
        if robot_tf:
            transforms.append(
                conversions.transform("map", "base_link", stamp, (cls.x, 0.0, 1.0), (0, 0, 0, 1))
            )
        cls.tf.sendTransform(transforms)
        time.sleep(0.01)
        return stamp

    @classmethod
    def frame(cls, robot_tf=True, timeout=5.0):
        """One cloud from a sensor that moves 5 cm along x; returns (its FrontierStats, wall seconds)."""
        cls.x += 0.05
        stamp = cls.tick(0.1, robot_tf)
        start = time.time()
        cls.cloud_pub.publish(conversions.xyz_to_cloud(scan(), Header(stamp=stamp, frame_id="sensor")))
        with cls.cond:
            cls.cond.wait_for(lambda: any(s.header.stamp == stamp for s in cls.stats), timeout=timeout)
            found = [s for s in cls.stats if s.header.stamp == stamp]
        return (found[0] if found else None), time.time() - start


class FrontierFaults(SensorClock):
    def test_a_robot_tf_gap_means_no_decision_without_slowing_updates(self):
        fresh, _ = self.frame()
        self.assertIsNotNone(fresh)
        self.assertLess(fresh.pose_age_s, 0.2)
        seen = []
        for _ in range(30):  # 3 s of clouds without the robot's tf
            msg, wall = self.frame(robot_tf=False)
            self.assertIsNotNone(msg, "no update for a cloud during the tf gap")
            seen.append((msg, wall))
        stale = [m for m, _ in seen if m.pose_age_s > 1.0]
        self.assertGreater(len(stale), 15)
        self.assertTrue(
            all(m.candidates == 0 for m in stale), "a decision on a pose older than ~max_pose_age_s"
        )
        # No update waited for the missing tf (an update used to wait 0.2 s for it).
        self.assertLess(np.median([w for _, w in seen]), 0.15)
        after, _ = self.frame()
        self.assertLess(after.pose_age_s, 0.2)

    def test_goal_times_out_while_clouds_stop(self):
        for _ in range(3):
            self.frame()
        with self.cond:
            self.assertTrue(self.cond.wait_for(lambda: self.goals, timeout=5.0))
            first = self.goals[-1].pose.position
        # The robot hovers, tf and clock go on, no cloud comes: after goal_timeout_s (3 s) of ROS
        # time without progress the goal's region is blacklisted and another goal chosen.
        deadline = time.time() + 30.0
        changed = False
        while time.time() < deadline and not changed:
            self.tick(0.1)
            time.sleep(0.02)
            with self.cond:
                g = self.goals[-1].pose.position
            changed = np.linalg.norm([g.x - first.x, g.y - first.y, g.z - first.z]) > 0.3
        self.assertTrue(changed, "the goal did not time out while the clouds stopped")

    def test_diagnostics_carry_both_nodes_status(self):
        seen, lock = {}, threading.Lock()

        def on_diagnostics(msg):
            with lock:
                for status in msg.status:
                    if status.hardware_id in ("fbet_server", "fbet_frontier"):
                        seen[status.hardware_id] = {v.key: v.value for v in status.values}

        def both_with_clouds():
            with lock:
                return len(seen) == 2 and int(seen["fbet_server"].get("clouds inserted", 0)) > 0

        # One subscriber for the whole wait: a new one per message tends to hear whichever node it
        # connects to first, the same one each time.
        sub = rospy.Subscriber("/diagnostics", DiagnosticArray, on_diagnostics, queue_size=10)
        deadline = time.time() + 20.0
        try:
            while time.time() < deadline and not both_with_clouds():
                self.frame()  # the clock moves, clouds come
                time.sleep(0.5)
        finally:
            sub.unregister()
        self.assertEqual(set(seen), {"fbet_server", "fbet_frontier"})
        self.assertGreater(int(seen["fbet_server"]["clouds inserted"]), 0)
        for key in (
            "cloud rate (Hz)",
            "insertion time, mean (ms)",
            "skipped: no transform",
            "octree memory (MiB)",
        ):
            self.assertIn(key, seen["fbet_server"])
        for key in ("state", "update rate (Hz)", "frontier cells", "goal age (s)", "blacklisted regions"):
            self.assertIn(key, seen["fbet_frontier"])
        self.assertGreater(int(seen["fbet_frontier"]["frontier cells"]), 0)

    def test_pause_and_resume(self):
        rospy.wait_for_service("/fbet_frontier/pause", 10.0)
        pause = rospy.ServiceProxy("/fbet_frontier/pause", Trigger)
        resume = rospy.ServiceProxy("/fbet_frontier/resume", Trigger)
        states = []
        sub = rospy.Subscriber("/fbet_frontier/state", ExplorationState, states.append)
        for _ in range(3):
            self.frame()
        self.assertTrue(self.frame()[0].has_goal)
        self.assertTrue(pause().success)
        self.assertFalse(pause().success)  # already paused
        for _ in range(5):
            msg, _ = self.frame()
            self.assertFalse(msg.has_goal, "a goal while paused")
            self.assertEqual(msg.candidates, 0)
        self.assertTrue(resume().success)
        self.assertFalse(resume().success)
        resumed = [self.frame()[0].has_goal for _ in range(10)]
        self.assertTrue(any(resumed), "no goal after ~resume")
        time.sleep(0.5)
        sub.unregister()
        paused = [s for s in states if s.state == ExplorationState.PAUSED]
        self.assertTrue(
            paused and paused[-1].reason == "~pause called", [(s.state, s.reason) for s in states]
        )
        self.assertEqual(states[-1].state, ExplorationState.EXPLORING)

    def test_zz_time_jumping_back_is_survived(self):
        before = self.frame()[0]
        self.assertIsNotNone(before)
        type(self).t = 10.0  # a restarted simulation or a looping bag: before every stamp so far
        with self.cond:
            del self.stats[:], self.updates[:]
        for _ in range(20):
            msg, _ = self.frame()
            if msg is not None:
                break
        self.assertIsNotNone(msg, "no decision after time went back")
        self.assertLess(msg.header.stamp.to_sec(), before.header.stamp.to_sec())
        for _ in range(3):
            msg, _ = self.frame()
            self.assertIsNotNone(msg)
        with self.cond:
            self.assertLess(self.updates[-1].header.stamp.to_sec(), before.header.stamp.to_sec())


if __name__ == "__main__":
    rostest.rosrun("fbet", "frontier_faults", FrontierFaults)
