"""fbet_frontier's team topics: the vehicles' goals (claims) and the regions each blacklists,
shared so that no two vehicles fly to one frontier and every region is tried by one vehicle, not
each. ROS side only; the rules are fbet.core.coordination's."""
import threading

import numpy as np
import rospy
from fbet.msg import TeamBlacklist, TeamGoal
from geometry_msgs.msg import Point
from std_msgs.msg import Header

from fbet.core import coordination


class Team:
    """p: fbet_frontier's parameters (frame_id, vehicle_id: this vehicle's id, team_goals_topic,
    team_blacklist_topic, claim_timeout_s); on_region(centre, radius, retries) takes another
    vehicle's blacklisted region."""

    def __init__(self, p, on_region):
        self.p, self.on_region = p, on_region
        self.claims, self.lock, self.goal_pub = None, threading.Lock(), None
        self.sent, self.sent_at = None, -float("inf")  # the goal last sent (None: none), ROS time
        if p.team_goals_topic:
            self.claims = coordination.Claims(p.vehicle_id, p.claim_timeout_s)
            self.goal_pub = rospy.Publisher(p.team_goals_topic, TeamGoal, queue_size=10)
            rospy.Subscriber(p.team_goals_topic, TeamGoal, self.on_goal, queue_size=100)
        self.blacklist_pub, self.heard = None, 0
        if p.team_blacklist_topic:
            self.blacklist_pub = rospy.Publisher(p.team_blacklist_topic, TeamBlacklist, queue_size=100)
            rospy.Subscriber(p.team_blacklist_topic, TeamBlacklist, self.on_blacklist, queue_size=100)

    def _in_frame(self, msg, what):
        if msg.header.frame_id.lstrip("/") == self.p.frame_id:
            return True
        rospy.logwarn_throttle(
            10.0,
            "fbet_frontier: ignoring %s's %s in frame '%s', not '%s'"
            % (msg.vehicle, what, msg.header.frame_id, self.p.frame_id),
        )
        return False

    def on_goal(self, msg):
        """Another vehicle's goal; its claim is timed by this node's clock (the vehicles' clocks
        may differ)."""
        if not self._in_frame(msg, "goal"):
            return
        with self.lock:
            goal = (msg.goal.x, msg.goal.y, msg.goal.z) if msg.has_goal else None
            if (
                not self.claims.heard(msg.vehicle, goal, rospy.get_time())
                and msg.vehicle != self.p.vehicle_id
            ):
                rospy.logwarn_throttle(
                    10.0,
                    "fbet_frontier: ignoring %s's goal %s: not finite, or vehicles beyond "
                    "%d" % (msg.vehicle, goal, self.claims.max_vehicles),
                )

    def others(self):
        """(ids, goals) of the other vehicles' claims, or None without a team."""
        if self.claims is None:
            return None
        with self.lock:
            return self.claims.active(rospy.get_time())

    def on_blacklist(self, msg):
        """A region another vehicle blacklisted: blacklisted here too (on_region)."""
        if msg.vehicle == self.p.vehicle_id or not self._in_frame(msg, "blacklisted region"):
            return
        c = (msg.center.x, msg.center.y, msg.center.z)
        try:
            self.on_region(c, msg.radius, msg.retries)
            self.heard += 1
        except ValueError as e:
            rospy.logwarn_throttle(
                10.0,
                "fbet_frontier: ignoring %s's blacklisted region, %r m around %r: %s"
                % (msg.vehicle, msg.radius, c, e),
            )

    def share_blacklisted(self, centre, radius, retries):
        """A region this vehicle blacklisted, on the team topic."""
        if self.blacklist_pub is not None:
            self.blacklist_pub.publish(
                TeamBlacklist(
                    header=Header(stamp=rospy.Time.now(), frame_id=self.p.frame_id),
                    vehicle=self.p.vehicle_id,
                    center=Point(*centre),
                    radius=radius,
                    retries=retries,
                )
            )

    def share_goal(self, position):
        """This vehicle's goal on the team topic, when it changes and every claim_timeout_s / 2."""
        if self.goal_pub is None:
            return
        now = rospy.get_time()
        same = (
            position is None
            if self.sent is None
            else position is not None and np.array_equal(position, self.sent)
        )
        if same and 0.0 <= now - self.sent_at < self.p.claim_timeout_s / 2.0:
            return
        msg = TeamGoal(
            header=Header(stamp=rospy.Time.now(), frame_id=self.p.frame_id),
            vehicle=self.p.vehicle_id,
            has_goal=position is not None,
        )
        if position is not None:
            msg.goal = Point(*position)
        self.goal_pub.publish(msg)
        self.sent, self.sent_at = position, now

    def restart(self):
        """Time went back: the claims heard before are void, and the goal goes out again."""
        self.sent_at = -float("inf")
        if self.claims is not None:
            with self.lock:
                self.claims.clear()
