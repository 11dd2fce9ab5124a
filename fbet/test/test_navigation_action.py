#!/usr/bin/python3
"""fbet_frontier with ~move_base_action: each new goal reaches the MoveBase action server as the
pose published on ~goal, the goal before it is cancelled, a goal the server aborts is
blacklisted, so that the next goal lies elsewhere, and its result is acknowledged on ~goal_done
(cancelled goals are not)."""
import os
import sys
import threading
import time

import actionlib
import numpy as np
import rospy
import rostest
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseStamped
from move_base_msgs.msg import MoveBaseAction

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_frontier_faults import SensorClock  # noqa: E402


class MoveBase:
    """A minimal MoveBase server: accepts every goal and keeps it active, records cancels, and
    aborts the active goal when asked. actionlib calls back with its own lock held, so this
    server's lock is never held while calling actionlib (that deadlocked)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.goals, self.cancelled, self.active = [], [], None
        self.server = actionlib.ActionServer(
            "/move_base", MoveBaseAction, self.on_goal, self.on_cancel, auto_start=False
        )
        self.server.start()

    def on_goal(self, handle):
        handle.set_accepted()
        with self.lock:
            self.goals.append(handle.get_goal().target_pose)
            self.active = handle

    def on_cancel(self, handle):
        handle.set_canceled()
        with self.lock:
            self.cancelled.append(handle.get_goal().target_pose)
            if self.active is not None and self.active.get_goal_id().id == handle.get_goal_id().id:
                self.active = None

    def abort(self, step):
        """Aborts the active goal (calling step() until there is one); returns its pose. A goal
        whose cancel came in meanwhile stays cancelled (actionlib refuses the abort): the next
        one is aborted instead."""
        for _ in range(50):
            with self.lock:
                handle, self.active = self.active, None
            if handle is not None:
                handle.set_aborted(text="no path (the test's)")
                if handle.get_goal_status().status == GoalStatus.ABORTED:
                    return handle.get_goal().target_pose
            step()
        raise AssertionError("no active goal to abort")


def position(pose):
    p = pose.pose.position
    return np.array([p.x, p.y, p.z])


class NavigationAction(SensorClock):
    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.move_base = MoveBase()  # after fbet_frontier has goals: it sends once the server is there
        cls.done = []
        rospy.Subscriber("/fbet_frontier/goal_done", PoseStamped, lambda m: cls.keep(cls.done, m))

    def wait_for_goals(self, count, frames=60):
        for _ in range(frames):
            self.frame()
            with self.move_base.lock:
                if len(self.move_base.goals) >= count:
                    return True
        return False

    def test_goals_go_to_the_action_server_and_aborted_ones_are_blacklisted(self):
        self.assertTrue(self.wait_for_goals(1), "no goal reached the action server")
        with self.move_base.lock:
            first = self.move_base.goals[0]
        self.assertEqual(first.header.frame_id, "map")
        with self.cond:
            self.assertTrue(self.goals, "no ~goal")
        # The goal changes as the sensor moves on: the one before is cancelled (the cancel travels on
        # its own topic, so it may come after the new goal).
        self.assertTrue(self.wait_for_goals(2), "the goal never changed")
        deadline = time.time() + 5.0
        while time.time() < deadline and not self.move_base.cancelled:
            time.sleep(0.05)
        with self.move_base.lock:
            self.assertTrue(self.move_base.cancelled, "the goal before the new one was not cancelled")
        with self.cond:
            self.assertEqual(self.done, [], "a cancelled goal was acknowledged on ~goal_done")
        aborted = self.move_base.abort(self.frame)
        with self.cond:
            self.assertTrue(
                self.cond.wait_for(lambda: self.done, timeout=5.0), "the abort was not acknowledged"
            )
            self.assertEqual(self.done[0].header.stamp, aborted.header.stamp)
            np.testing.assert_allclose(position(self.done[0]), position(aborted))
        with self.move_base.lock:
            count = len(self.move_base.goals)
        self.assertTrue(self.wait_for_goals(count + 1), "no goal after the abort")
        with self.move_base.lock:
            later = self.move_base.goals[count:]
        for pose in later:
            self.assertGreater(
                np.linalg.norm(position(pose) - position(aborted)),
                0.5,
                "a goal inside the aborted goal's blacklisted region",
            )


if __name__ == "__main__":
    rostest.rosrun("fbet", "navigation_action", NavigationAction)
