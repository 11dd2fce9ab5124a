#!/usr/bin/python3
"""Closed-loop exploration, through the real launch file and nodes: the small room is explored to
95 % with no collision within a bounded simulated time, the same seed gives the same run, the
move_base action interface (the default) explores as the ~goal topic does, a generated world is
explored to the end (with the defaults, path lengths and min_gain_fraction among them; with
straight-line distances, no hold and no min_gain_fraction; with the gain seen from the
candidate), goals that the camera cannot see blacklist their frontier cluster (the small room, by
default, on either interface), the small room is explored with a drifting pose estimate too, and
on the topic the MAV holds its position when fbet_frontier's goals stop."""
import json
import os
import subprocess
import tempfile
import threading
import time
import unittest

import numpy as np
import rosnode
import rospy
import rostest
from fbet.sim import worldgen
from rosgraph_msgs.msg import Clock

GENERATED_SEED = 214  # the smallest of the first 300 generated worlds: one 6 x 6 x 3.6 m room


def explore(output_dir, *args):
    """Runs explore_sim.launch on the small room to its end; returns (report, coverage.csv rows)."""
    # The runs share this test's master: a value of an earlier run (its interface, an option)
    # must not carry over (fbet_frontier.launch clears the node's parameters).
    cmd = [
        "roslaunch",
        "fbet",
        "explore_sim.launch",
        "world:=small_room",
        "output_dir:=" + output_dir,
    ] + list(args)
    with open(os.path.join(output_dir, "roslaunch.log"), "w") as log:
        subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, timeout=600, check=False)
    with open(os.path.join(output_dir, "report.json")) as f:
        report = json.load(f)
    return report, np.loadtxt(os.path.join(output_dir, "coverage.csv"), delimiter=",", skiprows=1)


class ExploreSim(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_explore_sim")
        cls.dirs = [tempfile.mkdtemp(prefix="fbet_explore_") for _ in range(8)]
        cls.runs = [
            explore(d, "time_limit_s:=150", *args)
            for d, args in zip(cls.dirs, ([], [], ["interface:=topic"]))
        ]
        cls.generated = worldgen.generate(GENERATED_SEED)
        world_file = os.path.join(cls.dirs[3], "world.yaml")
        worldgen.write(world_file, cls.generated)
        cls.runs.append(explore(cls.dirs[3], "world_file:=" + world_file, "time_limit_s:=300"))
        cls.runs.append(
            explore(
                cls.dirs[4],
                "world_file:=" + world_file,
                "time_limit_s:=300",
                "path_distance:=false",
                "min_goal_hold_s:=0",
                "cannot_see_cluster_radius_m:=0",
                "min_gain_fraction:=0",
            )
        )
        cls.runs.append(
            explore(cls.dirs[5], "world_file:=" + world_file, "time_limit_s:=300", "visible_gain:=true")
        )
        cls.runs.append(
            explore(
                cls.dirs[6],
                "time_limit_s:=150",
                "pose_drift_m:=0.005",
                "pose_drift_yaw_rad:=0.001",
                "pose_noise_m:=0.01",
                "pose_noise_yaw_rad:=0.005",
            )
        )
        cls.runs.append(explore(cls.dirs[7], "time_limit_s:=150", "camera_output:=depth"))

    def test_small_room_is_explored_to_95_percent_without_collisions(self):
        report, rows = self.runs[0]
        self.assertEqual(report["collisions"], 0)
        self.assertGreaterEqual(report["final_coverage"], 0.95)
        self.assertIsNotNone(report["time_to"]["95%"])
        self.assertLessEqual(report["time_to"]["95%"], 150.0)
        self.assertGreater(report["path_length_m"], 1.0)
        for name in ("map.bt", "coverage.png", "summary.txt"):
            self.assertGreater(os.path.getsize(os.path.join(self.dirs[0], name)), 100, name)
        # Coverage never decreases: cells once known stay known.
        self.assertTrue(np.all(np.diff(rows[:, 1]) >= -1e-9))
        # The MAV stayed inside the room's bounds.
        self.assertTrue(np.all((rows[:, 2:5] >= [0, 0, 0]) & (rows[:, 2:5] <= [4.0, 3.0, 2.4])))
        self.assertEqual(report["vehicles"][0]["pose_drift_max_m"], [0.0, 0.0, 0.0])

    def test_a_run_where_nothing_goes_wrong_logs_no_warning(self):
        """Goals given up because the camera cannot see them, and the regions blacklisted for them,
        are expected: INFO lines, counted in /diagnostics, never WARN or ERROR."""
        for i in (0, 2, 3):  # the defaults on the action and the topic interface, a generated world
            with open(os.path.join(self.dirs[i], "roslaunch.log")) as f:
                noisy = [line for line in f if "[WARN]" in line or "[ERROR]" in line]
            self.assertEqual(noisy, [], "run %d" % i)

    def test_with_a_drifting_pose_the_small_room_is_explored_all_the_same(self):
        report, rows = self.runs[6]
        drift = np.asarray(report["vehicles"][0]["pose_drift_max_m"])
        # The estimate drifted in x and y, by about what 0.005 m per square root of a second gives
        # over the run (one sigma 0.06 m at 150 s), and not in z: an altitude reference by default.
        self.assertTrue(np.all(drift[:2] > 0.0) and np.all(drift[:2] < 0.3), drift)
        self.assertEqual(drift[2], 0.0)
        with open(os.path.join(self.dirs[6], "summary.txt")) as f:
            self.assertIn("the pose estimate off the truth by up to", f.read())
        self.assertEqual(report["collisions"], 0)
        self.assertGreaterEqual(report["final_coverage"], 0.95)
        self.assertTrue(np.all((rows[:, 2:5] >= [0, 0, 0]) & (rows[:, 2:5] <= [4.0, 3.0, 2.4])))

    def test_depth_images_through_depth_image_proc_explore_the_small_room(self):
        """The standard pipeline: sim_mav's depth images and camera_info, point_cloud_xyz, and
        fbet_server as a nodelet in the same manager."""
        report, _ = self.runs[7]
        self.assertEqual(report["collisions"], 0)
        self.assertGreaterEqual(report["final_coverage"], 0.95)
        with open(os.path.join(self.dirs[7], "roslaunch.log")) as f:
            log = f.read()
        self.assertIn("point_cloud_xyz", log)
        self.assertEqual([line for line in log.splitlines() if "[WARN]" in line or "[ERROR]" in line], [])

    def test_the_same_seed_gives_the_same_run(self):
        (a, rows_a), (b, rows_b) = self.runs[:2]
        np.testing.assert_array_equal(rows_a, rows_b)
        self.assertEqual(a["goals"], b["goals"])

    def test_the_action_interface_explores_as_the_topic_does(self):
        (action, _), _, (topic, _) = self.runs[:3]
        self.assertEqual((action["interface"], topic["interface"]), ("action", "topic"))
        self.assertEqual(topic["collisions"], 0)
        self.assertGreaterEqual(topic["final_coverage"], 0.95)
        self.assertLessEqual(abs(action["final_coverage"] - topic["final_coverage"]), 0.01)
        self.assertLessEqual(abs(action["time_to"]["95%"] / topic["time_to"]["95%"] - 1.0), 0.1)

    def test_a_generated_world_is_explored_to_the_end(self):
        for i, name in ((3, "defaults"), (4, "straight line"), (5, "visible gain")):
            report, rows = self.runs[i]
            self.assertEqual(report["world"], "world", name)
            self.assertEqual(report["stop_reason"], "exploration complete", name)
            self.assertGreaterEqual(report["final_coverage"], 0.99, name)
            self.assertEqual(report["collisions"], 0, name)
            b = np.asarray(self.generated["bounds"])
            self.assertTrue(np.all((rows[:, 2:5] >= b[:3]) & (rows[:, 2:5] <= b[3:])), name)
        with open(os.path.join(self.dirs[3], "roslaunch.log")) as f:
            log = f.read()
            self.assertIn("distances are path lengths", log)
            self.assertIn("less than 30 % unknown wait", log)
        with open(os.path.join(self.dirs[4], "roslaunch.log")) as f:
            log = f.read()
            self.assertNotIn("distances are path lengths", log)
            self.assertNotIn("unknown wait", log)
        with open(os.path.join(self.dirs[5], "roslaunch.log")) as f:
            self.assertIn("Eq. (1) counts the unknown cells seen from the candidate", f.read())

    def test_goals_the_camera_cannot_see_blacklist_their_cluster(self):
        for i, interface in ((1, "action"), (2, "topic")):  # dirs[0] is run again below
            with open(os.path.join(self.dirs[i], "roslaunch.log")) as f:
                log = f.read()
            self.assertIn("cannot see", log, interface)
            self.assertIn("regions over its frontier cluster within 1.50 m", log, interface)

    def test_the_mav_holds_its_position_when_goals_stop(self):
        out = self.dirs[0]  # the first run's folder again: its map is saved over the old one
        clock = {"t": 0.0}
        sub = rospy.Subscriber("/clock", Clock, lambda m: clock.update(t=m.clock.to_sec()))
        killed = {}

        def kill_frontier():
            while clock["t"] < 15.0:
                time.sleep(0.05)
            killed["t"] = clock["t"]
            rosnode.kill_nodes(["/fbet_frontier"])

        killer = threading.Thread(target=kill_frontier, daemon=True)
        killer.start()
        report, rows = explore(out, "time_limit_s:=45", "interface:=topic")
        sub.unregister()
        self.assertIn("t", killed)
        self.assertEqual(report["map_file"], os.path.join(out, "map.bt"))
        self.assertEqual(report["collisions"], 0)
        # Clock starts at 1 s; the MAV holds once no goal came for no_goal_timeout_s (10 s).
        after = rows[rows[:, 0] >= killed["t"] - 1.0 + 10.5]
        self.assertGreater(len(after), 50)
        self.assertEqual(np.ptp(after[:, 2:5], axis=0).max(), 0.0)


if __name__ == "__main__":
    rostest.rosrun("fbet", "explore_sim", ExploreSim)
