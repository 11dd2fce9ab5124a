#!/usr/bin/python3
"""tum_mapping.launch on the TUM RGB-D excerpt and sim_mapping.launch on the office, each run by
roslaunch to its end as a user would: the launch ends by itself, the summary and the map are
written, and the map holds what the recording and the flight saw."""
import os
import re
import subprocess
import tempfile
import unittest

import rospkg
import rospy
import rostest

TUM = os.path.join(rospkg.RosPack().get_path("fbet"), "test", "data", "tum_fr3_cabinet")


def run(launch, output_dir, *args):
    """(exit code, summary text) of roslaunch fbet launch, which must end by itself."""
    cmd = ["roslaunch", "fbet", launch, "output_dir:=" + output_dir] + list(args)
    with open(os.path.join(output_dir, "roslaunch.log"), "w") as log:
        code = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, timeout=400, check=False).returncode
    path = os.path.join(output_dir, "summary.txt")
    return code, open(path).read() if os.path.isfile(path) else ""


def number(summary, label):
    return float(re.search(label + r"\s+([0-9.]+)", summary).group(1))


class LaunchFiles(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_launch_files")
        cls.tum_dir, cls.sim_dir = tempfile.mkdtemp(prefix="fbet_tum_"), tempfile.mkdtemp(prefix="fbet_sim_")
        # Faster than the recording's pace: the player waits for each frame's insertion (lockstep).
        cls.tum = run("tum_mapping.launch", cls.tum_dir, "directory:=" + TUM, "rate_hz:=5.0", "step:=2")
        cls.sim = run("sim_mapping.launch", cls.sim_dir, "resolution:=0.1", "width:=160", "height:=120")

    def test_tum_mapping_maps_every_frame_of_the_excerpt(self):
        code, summary = self.tum
        self.assertEqual(code, 0, summary)
        self.assertEqual(number(summary, "frames inserted"), 29, summary)
        self.assertGreater(number(summary, r"known cells"), 50000, summary)
        self.assertTrue(os.path.getsize(os.path.join(self.tum_dir, "map.bt")) > 10000)

    def test_sim_mapping_maps_the_office_flight(self):
        code, summary = self.sim
        self.assertEqual(code, 0, summary)
        # The scripted flight at 160 x 120 sees about half of the office (49.3 % in lockstep).
        self.assertGreater(number(summary, "frames inserted"), 300, summary)
        self.assertGreater(number(summary, "coverage of free space"), 40.0, summary)
        self.assertTrue(os.path.getsize(os.path.join(self.sim_dir, "map.bt")) > 10000)


if __name__ == "__main__":
    rostest.rosrun("fbet", "launch_files", LaunchFiles)
