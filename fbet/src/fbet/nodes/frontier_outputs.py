"""What fbet_frontier publishes about the frontiers and the goal: ~goal (on change, and now and
then), the goal marker, and the whole-set outputs (~frontier_cells, the frontier and candidate
markers), built only for listeners and markers at most at ~marker_rate_hz."""
import time

import numpy as np
import rospy
from geometry_msgs.msg import Point, PoseStamped
from visualization_msgs.msg import Marker, MarkerArray

from fbet.nodes import conversions, markers


class FrontierOutputs:
    def __init__(self):
        self.cells_pub = rospy.Publisher("frontier_cells_vis_array", MarkerArray, queue_size=1, latch=True)
        self.goal_marker_pub = rospy.Publisher("frontier_goal_marker", Marker, queue_size=1, latch=True)
        self.goal_pub = rospy.Publisher("~goal", PoseStamped, queue_size=1, latch=True)
        self.candidates_pub = rospy.Publisher("~candidates", MarkerArray, queue_size=1, latch=True)
        self.cloud_pub = rospy.Publisher("~frontier_cells", conversions.PointCloud2, queue_size=1, latch=True)
        self.last_marker_time = 0.0
        self.published_goal, self.goal_published_at = None, -float("inf")  # on ~goal: its id, wall time
        self.goal_since = time.monotonic()  # when the goal last changed, wall time

    def frontier_sets(self, header, cells, candidates, scores, resolution, marker_rate_hz):
        """The frontier cells and the candidates with their scores; cells() gives the frontier
        cells' centres, only when someone listens (at 10^5 cells they cost more than the update)."""
        now = time.monotonic()
        send_cloud = self.cloud_pub.get_num_connections() > 0
        send_markers = now - self.last_marker_time >= 1.0 / marker_rate_hz
        if send_markers:
            self.last_marker_time = now
        send_cells = send_markers and self.cells_pub.get_num_connections() > 0
        if send_cloud or send_cells:
            centers = cells()
            if send_cloud:
                self.cloud_pub.publish(conversions.xyz_to_cloud(centers, header))
            if send_cells:
                self.cells_pub.publish(markers.frontier_cells(header, centers, resolution))
        if send_markers and self.candidates_pub.get_num_connections():
            self.candidates_pub.publish(markers.candidates(header, candidates, scores, resolution))

    def goal(self, header, goal, pose, resolution, republish_period_s):
        """The goal (goal: its id, None for none; pose: its PoseStamped), on ~goal when it changes
        and every republish_period_s for a consumer that missed it, not at every update, which
        would make a planner re-plan at the cloud rate."""
        if goal is None:
            if self.published_goal is not None:
                self.goal_marker_pub.publish(markers.no_goal(header))
                self.published_goal = None
            return
        now = time.monotonic()
        if goal == self.published_goal and now - self.goal_published_at < republish_period_s:
            return
        self.goal_pub.publish(pose)
        if goal != self.published_goal:
            self.goal_since = now
        self.published_goal, self.goal_published_at = goal, now
        self.goal_marker_pub.publish(markers.goal(header, pose.pose, resolution))


def pose_of(header, position, quaternion):
    pose = PoseStamped(header=header)
    pose.pose.position = Point(*position)
    o = pose.pose.orientation
    o.x, o.y, o.z, o.w = quaternion
    return pose


def no_points():
    return np.zeros((0, 3))
