"""The robot's pose from tf (tf2), as fbet_frontier's decisions need it: at the newest cloud's
stamp when tf has it, refused when it is older than the map by more than ~max_pose_age_s."""
import time

import numpy as np
import rospy
import tf2_ros


class RobotPose:
    def __init__(self, frame_id, robot_frame, max_pose_age_s):
        self.frame, self.robot, self.max_age_s = frame_id, robot_frame, max_pose_age_s
        self.buffer = tf2_ros.Buffer()
        self.listener = tf2_ros.TransformListener(self.buffer)
        self.age = float("nan")  # of the pose the last lookup gave, s

    def wait(self, timeout_s):
        """Waits (wall time: a simulated clock may not run yet) for the robot's tf; its pose
        (position, quaternion), or None."""
        deadline = time.monotonic() + timeout_s
        while not rospy.is_shutdown() and time.monotonic() < deadline:
            if self.buffer.can_transform(self.frame, self.robot, rospy.Time(0)):
                return _pose(self.buffer.lookup_transform(self.frame, self.robot, rospy.Time(0)))
            rospy.loginfo_throttle(
                5.0, "fbet_frontier: waiting for tf from %s to %s" % (self.robot, self.frame)
            )
            time.sleep(0.05)
        return None

    def at(self, stamp, at_stamp):
        """The robot's pose (position, quaternion) when the newest cloud in the map was taken
        (stamp; its tf may still be on its way: a short wall-time wait while tf flows), or the
        latest (at_stamp false: clouds stopped). None, with a warning, if there is none or it is
        older than the map by more than max_pose_age_s."""
        self.age = float("nan")
        try:
            latest = self.buffer.lookup_transform(self.frame, self.robot, rospy.Time(0))
        except tf2_ros.TransformException as e:
            rospy.logwarn_throttle(
                5.0, "fbet_frontier: no transform from %s to %s: %s" % (self.robot, self.frame, e)
            )
            return None
        age = (stamp - latest.header.stamp).to_sec()
        tf = latest
        if at_stamp and age > 0.0:
            deadline = time.monotonic() + (0.2 if age <= self.max_age_s else 0.0)
            while (
                not self.buffer.can_transform(self.frame, self.robot, stamp) and time.monotonic() < deadline
            ):
                time.sleep(0.002)
            try:
                tf, age = self.buffer.lookup_transform(self.frame, self.robot, stamp), 0.0
            except tf2_ros.TransformException:
                pass
        self.age = max(0.0, age)
        if age > self.max_age_s:
            rospy.logwarn_throttle(
                5.0,
                "fbet_frontier: the newest transform from %s to %s is %.2f s older than the "
                "map (~max_pose_age_s %.2f s): no decision until it comes"
                % (self.robot, self.frame, age, self.max_age_s),
            )
            return None
        return _pose(tf)


def _pose(tf):
    v, q = tf.transform.translation, tf.transform.rotation
    return np.array([v.x, v.y, v.z]), (q.x, q.y, q.z, q.w)
