#!/usr/bin/python3
"""Two vehicles' fbet_frontier nodes on one map (with keep_goal, as docs/fbet_frontier.md advises for several
vehicles): from the same pose and map each would choose the other's goal; sharing goals on
/team_goals, mav_b (whose id sorts after mav_a's) gives up a goal within claim_radius_m of mav_a's
at its next update, and one that a vehicle sorting first claims; a region another vehicle
blacklisted on /team_blacklist is left too, and a bad one is refused."""
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray
from fbet.msg import TeamBlacklist, TeamGoal
from geometry_msgs.msg import PoseStamped

from fbet.nodes import conversions


class TeamFrontier(unittest.TestCase):
    def test_goals_stay_apart_and_a_claimed_goal_is_given_up(self):
        rospy.init_node("test_team_frontier")
        static = tf2_ros.StaticTransformBroadcaster()
        static.sendTransform(
            [
                conversions.transform("base_link", v, rospy.Time(0), (0, 0, 0), (0, 0, 0, 1))
                for v in ("mav_a", "mav_b")
            ]
        )
        radius = rospy.get_param("/mav_a/fbet_frontier/claim_radius_m", 1.5)
        latest, lock, samples = {}, threading.Lock(), []

        def on_goal(vehicle, msg):
            with lock:
                p = msg.pose.position
                latest[vehicle] = np.array([p.x, p.y, p.z])

        for v in ("mav_a", "mav_b"):
            rospy.Subscriber("/%s/fbet_frontier/goal" % v, PoseStamped, lambda msg, v=v: on_goal(v, msg))
        # Sampled every 0.2 s while both have goals: (a's goal, b's goal).
        deadline = time.time() + 120.0
        while len(samples) < 150 and time.time() < deadline:
            time.sleep(0.2)
            with lock:
                if len(latest) == 2:
                    samples.append((latest["mav_a"].copy(), latest["mav_b"].copy()))
        self.assertGreaterEqual(
            len(samples), 150, "both vehicles had goals for %.1f s" % (0.2 * len(samples))
        )
        # From one pose both may choose the same new goal at once; mav_b, sorting later, gives it
        # up at its next update, having heard mav_a's. So while mav_a keeps a goal, mav_b holds
        # one within claim_radius_m of it for a moment at most (without sharing: all along).
        longest = run = 0
        for i, (a, b) in enumerate(samples):
            same_a = i > 0 and np.array_equal(a, samples[i - 1][0])
            close = np.linalg.norm(a - b) <= radius
            run = (run + 1 if same_a else 1) if close else 0
            longest = max(longest, run)
        self.assertLessEqual(
            0.2 * longest,
            2.0,
            "mav_b held a goal within %.1f m of mav_a's, which stood, for "
            "%.1f s" % (radius, 0.2 * longest),
        )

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
        status = {}  # one subscriber all along: three nodes publish on /diagnostics

        def on_diagnostics(msg):
            status.update(
                {
                    v.key: v.value
                    for st in msg.status
                    if st.name.startswith("mav_b/fbet_frontier")
                    for v in st.values
                }
            )

        sub = rospy.Subscriber("/diagnostics", DiagnosticArray, on_diagnostics)
        deadline = time.time() + 10.0
        while "mav_0" not in status.get("other vehicles' claims", "") and time.time() < deadline:
            pub.publish(msg)  # mav_0's claim stands
            time.sleep(0.5)
        self.assertIn("mav_0", status.get("other vehicles' claims", ""), status)

        # mav_0 blacklists the region around mav_b's goal: mav_b leaves it. Regions that cannot be
        # (not finite, too large, another frame) are refused and not counted.
        blacklist_pub = rospy.Publisher("/team_blacklist", TeamBlacklist, queue_size=10)
        while blacklist_pub.get_num_connections() < 2 and time.time() < deadline + 10.0:
            time.sleep(0.1)
        heard = "blacklisted regions heard from other vehicles"

        def region(centre, radius, frame="map"):
            m = TeamBlacklist(vehicle="mav_0", radius=radius, retries=0)
            m.header.frame_id = frame
            m.center.x, m.center.y, m.center.z = centre
            return m

        for bad in (region((np.nan, 0, 0), 1.0), region((1, 1, 1), 1e9), region((1, 1, 1), 0.5, "odom")):
            blacklist_pub.publish(bad)
        with lock:
            blacklisted = latest["mav_b"]
        blacklist_pub.publish(region(blacklisted, 1.0))
        left = False
        deadline = time.time() + 30.0
        while not left and time.time() < deadline:
            time.sleep(0.2)
            with lock:
                left = np.linalg.norm(latest["mav_b"] - blacklisted) > 1.0
        self.assertTrue(left, "mav_b kept a goal in a region that mav_0 blacklisted")
        status.clear()
        deadline = time.time() + 10.0
        while heard not in status and time.time() < deadline:
            time.sleep(0.2)
        sub.unregister()
        self.assertEqual(status.get(heard), "1", status)


if __name__ == "__main__":
    rostest.rosrun("fbet", "team_frontier", TeamFrontier)
