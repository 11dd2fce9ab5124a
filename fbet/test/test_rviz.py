#!/usr/bin/python3
"""rviz with fbet.rviz under Xvfb during a short simulated exploration: the screenshots show
occupied cells coloured by height (blue to green), frontier cells (red), the goal cube (yellow) and
its pose (magenta). The simulation runs in real time, so that the screenshots catch the exploration
in progress however fast this machine runs a lockstep one."""
import os
import subprocess
import tempfile
import time
import unittest

import numpy as np
import rosnode
import rospy
import rostest
from PIL import Image
from geometry_msgs.msg import PoseStamped


def free_display():
    n = 90
    while os.path.exists("/tmp/.X11-unix/X%d" % n) or os.path.exists("/tmp/.X%d-lock" % n):
        n += 1
    return ":%d" % n


def colour_counts(path):
    rgb = np.asarray(Image.open(path).convert("RGB")).astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    # Occupied cells are coloured by height from blue (lowest) through cyan to green (highest).
    return {
        "blue": int(np.sum((b > 120) & (r < 60) & (g < 60))),
        "green": int(np.sum((g > 120) & (r < 60) & (b < 60))),
        "red": int(np.sum((r > 120) & (g < 60) & (b < 60))),
        "yellow": int(np.sum((r > 120) & (g > 120) & (b < 60))),
        "magenta": int(np.sum((r > 120) & (b > 120) & (g < 60))),
    }


# The least number of pixels of each colour: the floor, occupied (blue); the tops of the walls
# (green); frontier cells (red); the goal cube (yellow); the goal's pose, an arrow (magenta).
NEEDED = {"blue": 1000, "green": 200, "red": 50, "yellow": 4, "magenta": 20}


class Rviz(unittest.TestCase):
    def test_screenshot_shows_occupied_cells_by_height_frontiers_and_the_goal(self):
        rospy.init_node("test_rviz")
        out = os.environ.get("FBET_SCREENSHOT_DIR") or tempfile.mkdtemp(prefix="fbet_rviz_")
        shot = os.path.join(out, "rviz.png")
        display = free_display()
        env = dict(os.environ, DISPLAY=display)
        procs = [subprocess.Popen(["Xvfb", display, "-screen", "0", "1200x800x24", "-nolisten", "tcp"])]
        try:
            time.sleep(1.0)
            config = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "rviz", "fbet.rviz")
            procs.append(
                subprocess.Popen(
                    ["rviz", "-d", config], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
                )
            )
            deadline = time.time() + 120
            while not any(n.startswith("/rviz") for n in rosnode.get_node_names()):
                self.assertLess(time.time(), deadline, "rviz did not start")
                self.assertIsNone(procs[-1].poll(), "rviz exited")
                time.sleep(0.2)
            goals = []
            rospy.Subscriber("/fbet_frontier/goal", PoseStamped, goals.append)
            procs.append(
                subprocess.Popen(
                    [
                        "roslaunch",
                        "fbet",
                        "explore_sim.launch",
                        "world:=small_room",
                        "realtime:=true",
                        "time_limit_s:=300",
                        "marker_max_z:=2.3",
                        "output_dir:=" + tempfile.mkdtemp(prefix="fbet_rviz_run_"),
                    ],
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
            deadline = time.time() + 120
            while not goals and time.time() < deadline:
                time.sleep(0.1)
            self.assertTrue(goals, "no goal from fbet_frontier")
            # Each display may be hidden for a while from rviz's fixed view (the goal behind cells,
            # the floor not yet seen): every colour must show in some screenshot of the exploration.
            best = {}
            deadline = time.time() + 180
            while time.time() < deadline and not all(best.get(k, 0) > v for k, v in NEEDED.items()):
                time.sleep(3.0)
                subprocess.run(["import", "-window", "root", "-display", display, shot], check=True)
                counts = colour_counts(shot)
                rospy.loginfo("screenshot %s: %s", shot, counts)
                best = {k: max(best.get(k, 0), n) for k, n in counts.items()}
        finally:
            for p in reversed(procs):
                p.terminate()
                p.wait()
        for colour, least in NEEDED.items():
            self.assertGreater(
                best[colour],
                least,
                "too few %s pixels in every screenshot (most of each: %s)" % (colour, best),
            )


if __name__ == "__main__":
    rostest.rosrun("fbet", "rviz", Rviz)
