#!/usr/bin/python3
"""Two vehicles' fbet_frontier nodes on one map keep their goals claim_radius_m apart: from the
same pose and map, each would choose the other's goal; sharing goals on /team_goals, mav_b (whose
id sorts after mav_a's) takes another, and gives up its goal when a vehicle sorting first claims it."""
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from fbet.msg import TeamGoal
from geometry_msgs.msg import PoseStamped

from fbet.nodes import conversions


class TeamFrontier(unittest.TestCase):
    def test_goals_stay_apart_and_a_claimed_goal_is_given_up(self):
        rospy.init_node("test_team_frontier")
        static = tf2_ros.StaticTransformBroadcaster()
        static.sendTransform([conversions.transform("base_link", v, rospy.Time(0), (0, 0, 0), (0, 0, 0, 1))
                              for v in ("mav_a", "mav_b")])
        radius = rospy.get_param("/mav_a/fbet_frontier/claim_radius_m", 1.5)
        latest, lock, samples = {}, threading.Lock(), []

        def on_goal(vehicle, msg):
            with lock:
                p = msg.pose.position
                latest[vehicle] = np.array([p.x, p.y, p.z])
                if len(latest) == 2:
                    samples.append(float(np.linalg.norm(latest["mav_a"] - latest["mav_b"])))
        for v in ("mav_a", "mav_b"):
            rospy.Subscriber("/%s/fbet_frontier/goal" % v, PoseStamped, lambda msg, v=v: on_goal(v, msg))
        deadline = time.time() + 120.0
        while len(samples) < 30 and time.time() < deadline:
            time.sleep(0.2)
        self.assertGreaterEqual(len(samples), 30, "both vehicles had goals %d times" % len(samples))
        close = sum(d <= radius for d in samples) / len(samples)
        self.assertLess(close, 0.1, "goals within %.1f m of each other in %.0f %% of %d samples" % (
            radius, 100 * close, len(samples)))
        # A third vehicle (mav_0, sorting first) claims mav_b's goal: mav_b gives it up.
        pub = rospy.Publisher("/team_goals", TeamGoal, queue_size=10)
        with lock:
            claimed = latest["mav_b"]
        moved = False
        deadline = time.time() + 30.0
        while not moved and time.time() < deadline:
            msg = TeamGoal(vehicle="mav_0", has_goal=True)
            msg.header.frame_id = "map"
            msg.goal.x, msg.goal.y, msg.goal.z = claimed
            pub.publish(msg)
            time.sleep(0.5)
            with lock:
                moved = np.linalg.norm(latest["mav_b"] - claimed) > radius
        self.assertTrue(moved, "mav_b kept a goal that mav_0 claims")


if __name__ == "__main__":
    rostest.rosrun("fbet", "team_frontier", TeamFrontier)
