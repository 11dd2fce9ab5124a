"""fbet_frontier's navigation client: goals sent as a move_base_msgs/MoveBase action (actionlib),
their results queued for the node's update. ROS side only."""
import collections

import actionlib
import rospy
from actionlib.action_client import CommState
from actionlib_msgs.msg import GoalStatus, GoalStatusArray
from geometry_msgs.msg import PoseStamped
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal


class Navigator:
    """Sends each new goal to the action server, cancelling the one before, and cancels when
    there is none; results come back through results(). A goal the server has not acknowledged
    yet is cancelled once it has: a cancel that overtook the acknowledgement made actionlib's
    client mark the goal lost and log an ERROR for its result."""

    def __init__(self, action):
        self.action = action
        self.client = actionlib.ActionClient(action, MoveBaseAction)
        self.done_pub = rospy.Publisher("~goal_done", PoseStamped, queue_size=10)
        self.server_seen = False
        self.sent = None  # the goal sent last (a frontier cell's code, or the node's HOME), or None
        # The goals sent (their handles; a dropped handle would stop its callbacks), the newest last.
        self.handles = collections.deque(maxlen=8)
        self.to_cancel = collections.deque(maxlen=8)  # goals to cancel once acknowledged
        self.queue = collections.deque()  # (goal, centre, state, text), from actionlib's thread
        self.succeeded = 0
        # Whether a server is there, from its status messages: wait_for_server would wait on ROS
        # time, which a lockstep simulation stops while it waits for this node.
        rospy.Subscriber(action.rstrip("/") + "/status", GoalStatusArray, self._on_status, queue_size=1)

    def _on_status(self, _msg):
        self.server_seen = True

    def navigate(self, goal, pose, centre):
        """Sends goal (at pose; centre: where it is, m) unless it was sent already; None cancels.
        A goal not sent because no server is there yet goes out at a later call."""
        self._cancel_acknowledged()
        if goal == self.sent:
            return
        if self.sent is not None:
            self.to_cancel.append(self.handles[-1])
            self._cancel_acknowledged()
            self.sent = None
        if goal is None:
            return
        if not self.server_seen:
            rospy.logwarn_throttle(10.0, "fbet_frontier: no action server on %s yet" % self.action)
            return

        def on_transition(handle):  # actionlib's thread, its lock held: only queue
            if handle.get_comm_state() == CommState.DONE:
                status = handle.get_goal_status()
                self.queue.append((goal, centre, status, handle.get_goal_status_text()))
                if status in (GoalStatus.SUCCEEDED, GoalStatus.ABORTED, GoalStatus.REJECTED):
                    # The result and the next frame travel apart: a lockstep simulation waits for
                    # this before it sends the frame, so the next update always takes the result.
                    self.done_pub.publish(pose)

        self.handles.append(self.client.send_goal(MoveBaseGoal(target_pose=pose), on_transition))
        self.sent = goal

    def _cancel_acknowledged(self):
        """Cancels the goals to cancel that the server has acknowledged (done ones need none)."""
        for handle in list(self.to_cancel):
            state = handle.get_comm_state()
            if state != CommState.WAITING_FOR_GOAL_ACK:
                self.to_cancel.remove(handle)
                if state != CommState.DONE:
                    handle.cancel()

    def results(self):
        """The results that came since the last call: (goal, centre, state, text) each."""
        while self.queue:
            yield self.queue.popleft()
