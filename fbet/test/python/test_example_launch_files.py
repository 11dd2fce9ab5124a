"""The example launch files for real robots name driver and SLAM packages that Debian does not
have (and fbet must not depend on); roslaunch's loader reads them against stand-in packages of
those names, so that everything else in them (fbet's part, arguments, includes) is checked for
real."""
import glob
import os
import subprocess

import pytest

EXAMPLES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "launch", "examples")


def stand_in(root, name, launch=None):
    os.makedirs(os.path.join(root, name, "launch"))
    with open(os.path.join(root, name, "package.xml"), "w") as f:
        f.write(
            '<package format="2"><name>%s</name><version>0.0.1</version><description>stand-in'
            '</description><maintainer email="stand-in@example.org">stand-in</maintainer>'
            "<license>BSD</license></package>" % name
        )
    if launch:
        with open(os.path.join(root, name, "launch", launch), "w") as f:
            f.write('<launch><arg name="camera"/><arg name="depth_registration"/></launch>')


LOAD = """
import sys
import roslaunch.config
config = roslaunch.config.load_config_default([sys.argv[1]], None)
print(" ".join(sorted("%s/%s" % (n.package, n.type) for n in config.nodes)))
print(" ".join(n.args for n in config.nodes if n.name == "fbet_server"))
print(" ".join(sorted(r[0] + ">" + r[1] for n in config.nodes for r in n.remap_args)))
"""


@pytest.mark.skipif("ROS_PACKAGE_PATH" not in os.environ, reason="needs the sourced catkin workspace")
@pytest.mark.parametrize("path", sorted(glob.glob(os.path.join(EXAMPLES, "*.launch"))))
def test_example_launch_file_loads_and_wires_fbet(tmp_path, path):
    stand_in(str(tmp_path), "openni2_launch", "openni2.launch")
    stand_in(str(tmp_path), "rgbdslam")
    env = dict(os.environ, ROS_PACKAGE_PATH=str(tmp_path) + os.pathsep + os.environ["ROS_PACKAGE_PATH"])
    result = subprocess.run(["/usr/bin/python3", "-c", LOAD, path], env=env, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    nodes, server_args, remaps = result.stdout.split("\n")[:3]
    assert "fbet/fbet_frontier" in nodes
    if os.path.basename(path) == "openni2.launch":  # a nodelet in the driver's manager
        assert "nodelet/nodelet" in nodes
        assert server_args == "load fbet/MapServerNodelet camera/camera_nodelet_manager"
    elif os.path.basename(path) == "depth_camera.launch":  # beside point_cloud_xyz, in one manager
        assert server_args == "load fbet/MapServerNodelet fbet_nodelet_manager"
        assert "camera_info>camera/depth/camera_info" in remaps and "points>camera/depth/points" in remaps
    else:
        assert "fbet/fbet_server" in nodes
    assert "cloud_in>" in remaps  # the camera's or SLAM's cloud goes to fbet_server


def test_there_are_examples():
    assert len(glob.glob(os.path.join(EXAMPLES, "*.launch"))) == 3
