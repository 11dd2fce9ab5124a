"""What the benchmarks share: a ROS master of their own, fbet.launch fed by the benchmark's clouds,
and figures as median and spread."""
import contextlib
import subprocess
import time
import urllib.parse

import numpy as np
import rosgraph
import rospy

CLOUD_TOPIC = "/bench/points"  # the benchmark's clouds, in ROBOT_FRAME's optical frame
ROBOT_FRAME = "bench_base"


def stats(values):
    v = np.asarray(values, dtype=float)
    return {
        "median": float(np.median(v)),
        "p5": float(np.percentile(v, 5)),
        "p95": float(np.percentile(v, 95)),
        "n": int(len(v)),
    }


def fmt(s, unit="ms"):
    return "median %8.2f %s   (p5 %7.2f, p95 %7.2f, n = %d)" % (s["median"], unit, s["p5"], s["p95"], s["n"])


@contextlib.contextmanager
def master(node_name):
    """A roscore of the benchmark's own (on ROS_MASTER_URI's port), with this process as node_name
    on it."""
    port = urllib.parse.urlparse(rosgraph.get_master_uri()).port or 11311
    core = subprocess.Popen(
        ["roscore", "-p", str(port)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        time.sleep(2.0)
        rospy.init_node(node_name, disable_signals=True)
        yield
    finally:
        core.terminate()
        core.wait()


def bounds_arg(bounds):
    return "[%s]" % ", ".join("%g" % v for v in bounds)


def fbet_launch(resolution, bounds, *args):
    """fbet.launch as a robot runs it (its defaults), on CLOUD_TOPIC and ROBOT_FRAME; args are
    more launch arguments."""
    return subprocess.Popen(
        [
            "roslaunch",
            "fbet",
            "fbet.launch",
            "cloud_in:=" + CLOUD_TOPIC,
            "resolution:=%s" % resolution,
            "robot_frame:=" + ROBOT_FRAME,
            "bounds:=" + bounds_arg(bounds),
        ]
        + list(args),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def subscribed(topic, node):
    """Whether node subscribes to topic (on the master)."""
    _, subscribers, _ = rosgraph.Master(rospy.get_name()).getSystemState()
    return any(t == topic and node in nodes for t, nodes in subscribers)
