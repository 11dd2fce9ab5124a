#!/usr/bin/python3
"""Exploration control in the closed loop, through the real launch file and nodes and the move_base
action: with ~autostart false no goal comes until ~resume; ~pause stops the goals and cancels the
one being flown; goals sim_mav aborts (it cannot see them from their view) are blacklisted and
exploration goes on to completion; with ~return_home the MAV ends back at its start; ~state
follows all of it."""
import json
import os
import subprocess
import tempfile
import threading
import time
import unittest

import numpy as np
import rospkg
import rospy
import rostest
import yaml
from actionlib_msgs.msg import GoalID, GoalStatus
from fbet.msg import ExplorationState
from move_base_msgs.msg import MoveBaseActionGoal, MoveBaseActionResult
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

WORLD = os.path.join(rospkg.RosPack().get_path("fbet"), "worlds", "small_room.yaml")


class ExploreControl(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_explore_control")
        cls.out = tempfile.mkdtemp(prefix="fbet_control_")
        cls.lock = threading.Lock()
        cls.clock, cls.states, cls.goals, cls.cancels, cls.results = 0.0, [], [], [], []
        rospy.Subscriber("/clock", Clock, lambda m: setattr(cls, "clock", m.clock.to_sec()))
        rospy.Subscriber("/fbet_frontier/state", ExplorationState, cls.record("states"))
        rospy.Subscriber("/move_base/goal", MoveBaseActionGoal, cls.record("goals"))
        rospy.Subscriber("/move_base/cancel", GoalID, cls.record("cancels"))
        rospy.Subscriber("/move_base/result", MoveBaseActionResult, cls.record("results"))
        cmd = [
            "roslaunch",
            "fbet",
            "explore_sim.launch",
            "world:=small_room",
            "output_dir:=" + cls.out,
            "time_limit_s:=250",
            "autostart:=false",
            "return_home:=true",
            "goal_retries:=0",
        ]  # aborted regions for good: none may hold a later goal
        cls.log = open(os.path.join(cls.out, "roslaunch.log"), "w")
        cls.launch = subprocess.Popen(cmd, stdout=cls.log, stderr=subprocess.STDOUT)
        cls.events = {}
        try:
            cls.control()
        finally:
            cls.launch.wait(timeout=500)
            cls.log.close()
        with open(os.path.join(cls.out, "report.json")) as f:
            cls.report = json.load(f)
        cls.rows = np.loadtxt(os.path.join(cls.out, "coverage.csv"), delimiter=",", skiprows=1)

    @classmethod
    def record(cls, name):
        def callback(msg):
            with cls.lock:
                getattr(cls, name).append((cls.clock, msg))

        return callback

    @classmethod
    def wait_clock(cls, t, timeout_s=120.0):
        deadline = time.monotonic() + timeout_s
        while cls.clock < t and time.monotonic() < deadline and cls.launch.poll() is None:
            time.sleep(0.02)

    @classmethod
    def call(cls, name):
        rospy.wait_for_service("/fbet_frontier/" + name, 60.0)
        answer = rospy.ServiceProxy("/fbet_frontier/" + name, Trigger)()
        cls.events[name] = (cls.clock, answer.success, answer.message)

    @classmethod
    def control(cls):
        """Paused at start until t = 8 s; exploring; paused again from 20 s to 30 s; then to the end."""
        cls.wait_clock(8.0)
        with cls.lock:
            cls.events["paused at start"] = (list(cls.states), list(cls.goals))
        cls.call("resume")
        cls.wait_clock(20.0)
        cls.call("pause")
        cls.wait_clock(30.0)
        with cls.lock:
            cls.events["while paused"] = (list(cls.states), list(cls.goals), list(cls.cancels))
        cls.call("resume")

    def test_no_goal_until_resume_with_autostart_false(self):
        states, goals = self.events["paused at start"]
        self.assertEqual(goals, [])
        self.assertEqual(states[-1][1].state, ExplorationState.PAUSED)
        self.assertIn("autostart", states[-1][1].reason)
        self.assertTrue(self.events["resume"][1])

    def test_pause_stops_the_goals_and_cancels_the_current_one(self):
        t_pause, ok, _ = self.events["pause"]
        self.assertTrue(ok)
        states, goals, cancels = self.events["while paused"]
        sent_before = [g for _, g in goals if g.header.stamp.to_sec() <= t_pause + 0.5]
        self.assertTrue(sent_before, "goals were sent before the pause")
        self.assertEqual([g for _, g in goals if g.header.stamp.to_sec() > t_pause + 0.5], [])
        self.assertEqual(states[-1][1].state, ExplorationState.PAUSED)
        # The goal being flown at the pause is cancelled.
        self.assertIn(sent_before[-1].goal_id.id, [c.id for t, c in cancels if t >= t_pause - 0.5])
        # And exploring goes on after ~resume.
        self.assertTrue(any(g.header.stamp.to_sec() > self.events["resume"][0] for _, g in self.goals))

    def test_aborted_goals_are_blacklisted_and_exploration_goes_on_to_completion(self):
        sent = {g.goal_id.id: g for _, g in self.goals}
        aborted = [
            sent[r.status.goal_id.id] for _, r in self.results if r.status.status == GoalStatus.ABORTED
        ]
        self.assertTrue(aborted, "sim_mav aborted no goal: nothing to check")
        home = self.goals[-1][1]  # the way back to the start
        for a in aborted:
            p = a.goal.target_pose.pose.position
            for _, g in self.goals:
                q = g.goal.target_pose.pose.position
                if g.header.stamp > a.header.stamp and g is not home:
                    self.assertGreater(
                        np.linalg.norm([q.x - p.x, q.y - p.y, q.z - p.z]),
                        0.5,
                        "a goal in the region of an aborted one",
                    )
        self.assertEqual(self.report["stop_reason"], "exploration complete")

    def test_the_mav_returns_to_its_start_and_state_follows(self):
        self.assertEqual(self.report["stop_reason"], "exploration complete")
        self.assertEqual(self.report["collisions"], 0)
        # goal_retries:=0: a region given up is never tried again, and a goal the camera cannot
        # see gives up its frontier cluster within 1.5 m (the default), so exploration may end
        # with some of the room unseen. Runs differ (the pause and the resumes land at slightly
        # different simulated times): 92.4 to 100 % in 18 runs here, 97 % or more in 17.
        self.assertGreaterEqual(self.report["final_coverage"], 0.90)
        with open(WORLD) as f:
            start = np.array(yaml.safe_load(f)["start"][:3])
        self.assertLess(np.linalg.norm(self.rows[-1, 2:5] - start), 0.5)
        # The MAV had left its start.
        self.assertGreater(np.linalg.norm(self.rows[:, 2:5] - start, axis=1).max(), 1.0)
        sequence = [m.state for _, m in self.states]
        self.assertEqual(
            sequence[:4],
            [
                ExplorationState.PAUSED,
                ExplorationState.EXPLORING,
                ExplorationState.PAUSED,
                ExplorationState.EXPLORING,
            ],
        )
        self.assertEqual(sequence[-2:], [ExplorationState.RETURNING, ExplorationState.COMPLETE])
        self.assertIn("back at the start", self.states[-1][1].reason)


if __name__ == "__main__":
    rostest.rosrun("fbet", "explore_control", ExploreControl)
