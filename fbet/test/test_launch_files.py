#!/usr/bin/python3
"""tum_mapping.launch on the TUM RGB-D excerpt and sim_mapping.launch on the office, each run by
roslaunch to its end as a user would: the launch ends by itself, the summary and the map are
written, and the map holds what the recording and the flight saw. The excerpt is mapped through
the standard depth pipeline too (depth images, depth_image_proc's point_cloud_xyz, fbet_server as
a nodelet), and that map agrees with the cloud path's cell by cell, within a tolerance."""
import os
import re
import subprocess
import tempfile
import unittest

import numpy as np
import rospkg
import rospy
import rostest
from fbet.srv import GetChanges

from fbet.core import grid
from fbet.nodes.map_client import Persistent

TUM = os.path.join(rospkg.RosPack().get_path("fbet"), "test", "data", "tum_fr3_cabinet")


def run(launch, output_dir, *args):
    """(exit code, summary text) of roslaunch fbet launch, which must end by itself."""
    cmd = ["roslaunch", "fbet", launch, "output_dir:=" + output_dir] + list(args)
    with open(os.path.join(output_dir, "roslaunch.log"), "w") as log:
        code = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, timeout=400, check=False).returncode
    path = os.path.join(output_dir, "summary.txt")
    return code, open(path).read() if os.path.isfile(path) else ""


def known_cells(map_file):
    """{code: state} of every known cell of a .bt map, as an fbet_server of its own reads it."""
    reader = subprocess.Popen(
        ["rosrun", "fbet", "fbet_server", "__name:=map_reader", "_map_file:=" + map_file],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        rospy.wait_for_service("/map_reader/get_changes", 30.0)
        answer = Persistent("/map_reader/get_changes", GetChanges)(all_known=True)
    finally:
        reader.terminate()
        reader.wait()
    keys, sizes = grid.leaves_of(answer.points, answer.sizes, answer.resolution)
    keys, states = grid.expand_leaves(keys, sizes, np.frombuffer(answer.states, np.uint8))
    return dict(zip(grid.codes_of(keys).tolist(), states.tolist()))


# The depth pipeline's map may differ from the cloud path's in this share of the known cells (by
# being known in one only, or in state): point_cloud_xyz computes a point's x and y in float32
# from the image, tum_player in float64, which moves a few end points across a cell face. Measured
# on the excerpt: 5 cells of 151,864 (32FC1), 2 (16UC1).
DEPTH_TOLERANCE = 0.001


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
        cls.depth = {}
        for encoding in ("32FC1", "16UC1"):
            out = tempfile.mkdtemp(prefix="fbet_tum_depth_")
            args = (
                "directory:=" + TUM,
                "rate_hz:=5.0",
                "step:=2",
                "input:=depth",
                "depth_encoding:=" + encoding,
            )
            cls.depth[encoding] = out, run("tum_mapping.launch", out, *args)

    def test_tum_mapping_maps_every_frame_of_the_excerpt(self):
        code, summary = self.tum
        self.assertEqual(code, 0, summary)
        self.assertEqual(number(summary, "frames inserted"), 29, summary)
        self.assertGreater(number(summary, r"known cells"), 50000, summary)
        self.assertTrue(os.path.getsize(os.path.join(self.tum_dir, "map.bt")) > 10000)

    def test_the_depth_pipeline_maps_the_excerpt_as_the_cloud_path_does(self):
        cloud = known_cells(os.path.join(self.tum_dir, "map.bt"))
        for encoding, (out, (code, summary)) in self.depth.items():
            self.assertEqual(code, 0, summary)
            self.assertEqual(number(summary, "frames inserted"), 29, summary)
            depth = known_cells(os.path.join(out, "map.bt"))
            both = cloud.keys() & depth.keys()
            differ = len(cloud.keys() ^ depth.keys()) + sum(cloud[c] != depth[c] for c in both)
            print("%s: %d of %d known cells differ" % (encoding, differ, len(cloud)))
            self.assertGreater(len(both), 100000)
            self.assertLessEqual(differ, DEPTH_TOLERANCE * len(cloud), encoding)

    def test_sim_mapping_maps_the_office_flight(self):
        code, summary = self.sim
        self.assertEqual(code, 0, summary)
        # The scripted flight at 160 x 120 sees about half of the office (49.3 % in lockstep).
        self.assertGreater(number(summary, "frames inserted"), 300, summary)
        self.assertGreater(number(summary, "coverage of free space"), 40.0, summary)
        self.assertTrue(os.path.getsize(os.path.join(self.sim_dir, "map.bt")) > 10000)


if __name__ == "__main__":
    rostest.rosrun("fbet", "launch_files", LaunchFiles)
