"""One simulated vehicle of sim_mav: its camera, its flight and its fbet_frontier, and the
move_base action it serves (NavigationServer)."""
import math
import threading
import time

import actionlib
import numpy as np
import rospy
from actionlib_msgs.msg import GoalStatus
from fbet.msg import ExplorationState, FrontierStats
from fbet.srv import BlacklistRegion
from geometry_msgs.msg import Point, PoseStamped
from move_base_msgs.msg import MoveBaseAction
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker

from fbet.sim import camera
from fbet.sim.pose_error import PoseError
from fbet.sim.vehicle import Vehicle


class Latest:
    def __init__(self):
        self.msg = None

    def __call__(self, msg):
        self.msg = msg


class NavigationServer:
    """The MoveBase action as sim_mav serves it: one goal at a time; a new goal preempts the one
    before, a cancel stops it, and the flight ends it (succeeded, or aborted with the reason).
    actionlib calls back with its own lock held, so the callbacks only queue; the main loop
    takes the queue and answers."""

    def __init__(self, name, frame):
        self.frame, self.cond, self.inbox = frame, threading.Condition(), []
        self.active, self.received = None, 0
        self.finished = rospy.Time(0)  # the newest stamp of a goal that succeeded, aborted or was rejected
        self.server = actionlib.ActionServer(
            name, MoveBaseAction, self.on_event, self.on_event, auto_start=False
        )
        self.server.start()

    def on_event(self, handle):
        with self.cond:
            self.inbox.append(handle)
            self.cond.notify_all()

    def connected(self):
        """Whether a client listens to the goals' status and results and sends goals."""
        s = self.server
        return (
            min(
                s.status_pub.get_num_connections(),
                s.result_pub.get_num_connections(),
                s.goal_sub.get_num_connections(),
            )
            > 0
        )

    def take(self):
        """Answers what came: accepts a new goal (preempting the active one), or cancels."""
        with self.cond:
            handles, self.inbox = self.inbox, []
        for handle in handles:
            status = handle.get_goal_status().status
            if status == GoalStatus.PENDING:
                pose = handle.get_goal().target_pose
                if self.active is not None:
                    self.active.set_canceled(text="preempted by a new goal")
                    self.active = None
                if pose.header.frame_id.lstrip("/") != self.frame:
                    handle.set_rejected(
                        text="the goal is in frame '%s', not '%s'" % (pose.header.frame_id, self.frame)
                    )
                    self.finished = max(self.finished, pose.header.stamp)
                    continue
                handle.set_accepted()
                self.active, self.received = handle, self.received + 1
            elif status in (GoalStatus.PREEMPTING, GoalStatus.RECALLING):
                handle.set_canceled(text="cancelled")
                # (actionlib's handles cannot be compared with None)
                if self.active is not None and handle.get_goal_id().id == self.active.get_goal_id().id:
                    self.active = None

    def goal(self):
        """(position, yaw) of the active goal, or None."""
        if self.active is None:
            return None
        pose = self.active.get_goal().target_pose.pose
        q = pose.orientation
        return np.array([pose.position.x, pose.position.y, pose.position.z]), math.atan2(
            2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z)
        )

    def wait_for(self, position, timeout_s):
        """Until the active goal is at position (None: no active goal) or timeout_s (wall time)
        passed; whether it is."""
        deadline = time.monotonic() + timeout_s
        while True:
            self.take()
            goal = self.goal()
            if (
                (goal is None)
                if position is None
                else (goal is not None and np.allclose(goal[0], position, atol=1e-5))
            ):
                return True
            with self.cond:
                left = deadline - time.monotonic()
                if left <= 0.0:
                    return False
                if not self.inbox:
                    self.cond.wait(left)

    def finish(self, succeeded, text=""):
        if self.active is not None:
            self.finished = max(self.finished, self.active.get_goal().target_pose.header.stamp)
            if succeeded:
                self.active.set_succeeded(text=text)
            else:
                self.active.set_aborted(text=text)
            self.active = None


class Member:
    """One vehicle of the team: its camera, its flight, its fbet_frontier (in the vehicle's
    namespace with several vehicles) and what came of its goals. Frames, nodes and the action
    are prefixed with the vehicle's name (mav0, mav1, ...) when there are several."""

    def __init__(self, p, name, k, world, lockstep):
        self.p, self.name, self.lockstep = p, name, lockstep
        prefix = name + "/" if name else ""
        self.label = name or "the MAV"
        self.base_frame, self.optical_frame = prefix + p["robot_frame"], prefix + p["optical_frame"]
        self.frontier = prefix + p["frontier"]
        self.action = prefix + p["move_base_action"]
        self.camera = camera.DepthCamera(
            width=p["width"],
            height=p["height"],
            hfov_deg=p["hfov_deg"],
            vfov_deg=p["vfov_deg"],
            min_range=p["min_range_m"],
            max_range=p["camera_max_range_m"],
            noise_stddev=p["noise_stddev_m"],
            seed=p["seed"] + k,
        )
        front = self.frontier.rstrip("/") + "/"
        self.goal, self.state = (
            Latest(),
            Latest(),
        )  # the goal on ~goal (topic interface); fbet_frontier's state
        if not lockstep:  # in lockstep, each frame's FrontierStats carries its decision
            if p["interface"] == "topic":
                rospy.Subscriber(front + "goal", PoseStamped, self.goal, queue_size=1)
            rospy.Subscriber(front + "state", ExplorationState, lambda m: self.state(m.state), queue_size=1)
        self.nav = NavigationServer(self.action, p["frame_id"]) if p["interface"] == "action" else None
        if self.nav is not None:
            self.done_cond, self.goal_done = threading.Condition(), rospy.Time(0)
            self.done_sub = rospy.Subscriber(
                front + "goal_done", PoseStamped, self.on_goal_done, queue_size=10
            )
        self.stats_cond = threading.Condition()
        self.frontier_stats, self.stats_received, self.stats_seen = {}, 0, 0
        self.stats_sub = rospy.Subscriber(front + "stats", FrontierStats, self.on_stats, queue_size=50)
        if self.nav is None:  # with the action, failures go back as its results
            rospy.wait_for_service(front + "blacklist", 60.0)
            self.blacklist = rospy.ServiceProxy(front + "blacklist", BlacklistRegion)
        self.frontier_alive = True
        self.stages_frontier = {k: [] for k in ("fetch", "frontier", "clustering", "evaluation", "publish")}
        # The map is built from the vehicle's pose estimate; the camera sees from the truth.
        self.vehicle = Vehicle(
            world,
            p,
            PoseError(
                p["pose_drift_m"],
                p["pose_drift_yaw_rad"],
                p["pose_noise_m"],
                p["pose_noise_yaw_rad"],
                p["seed"] + k,
                p["pose_drift_z_m"],
            ),
            world.starts[k],
        )
        self.path_pub = rospy.Publisher(
            "~%spath" % (name + "_" if name else ""), Marker, queue_size=1, latch=True
        )
        self.path_length, self.collisions, self.goals, self.switches, self.last_goal = 0.0, 0, 0, 0, None
        self.vehicle_collisions, self.idle_steps, self.waited_steps, self.bytes_sent = 0, 0, 0, 0
        self.late_pose_frames = 0
        self.pose_drift_max = np.zeros(
            3
        )  # the largest offset of the pose estimate from the truth, per axis (m)
        self.target_now = None

    def on_stats(self, msg):
        with self.stats_cond:
            self.frontier_stats.setdefault(msg.header.stamp, msg)
            self.stats_received += 1
            self.stats_cond.notify_all()

    def on_goal_done(self, msg):
        with self.done_cond:
            self.goal_done = max(self.goal_done, msg.header.stamp)
            self.done_cond.notify_all()

    def listening(self, master, topic):
        """Whether its fbet_frontier listens to the map updates, its stats reach this node, and it
        is connected to the action."""
        _, subscribers, _ = master.getSystemState()
        return (
            rospy.resolve_name(self.frontier) in next((nodes for t, nodes in subscribers if t == topic), [])
            and self.stats_sub.get_num_connections() > 0
            and (self.nav is None or (self.nav.connected() and self.done_sub.get_num_connections() > 0))
        )

    def wait_for_results(self, timeout_s):
        """Lockstep with the action: until its fbet_frontier has the results of the goals that
        ended in this step (it says so on ~goal_done): a result that came after the next frame
        would be taken one update later, and the run would not repeat."""
        if self.nav is None:
            return
        with self.done_cond:
            done = self.done_cond.wait_for(
                lambda: self.goal_done >= self.nav.finished or rospy.is_shutdown(),
                timeout=timeout_s if self.frontier_alive else 0.05,
            )
        if not done and self.frontier_alive:
            rospy.logwarn(
                "sim_mav: %s did not say that it has the result of the goal of t = %.2f: the run may not "
                "repeat" % (self.frontier, self.nav.finished.to_sec())
            )

    def wait_for_frontier(self, stamp, timeout_s):
        """Lockstep with its fbet_frontier too (its goal for this frame comes before its stats),
        while it answers: once it has answered nothing for a frame, only a moment per frame, so that
        a dead node stalls nothing; any answer makes it alive again."""
        with self.stats_cond:
            self.stats_cond.wait_for(
                lambda: stamp in self.frontier_stats or rospy.is_shutdown(),
                timeout=timeout_s if self.frontier_alive else 0.05,
            )
            msg = self.frontier_stats.pop(stamp, None)
            self.frontier_stats = {
                k: v for k, v in self.frontier_stats.items() if k > stamp
            }  # not asked again
            answered, self.stats_seen = self.stats_received != self.stats_seen, self.stats_received
        if self.frontier_alive and msg is None:
            rospy.logwarn(
                "sim_mav: no answer from %s for the frame at t = %.2f" % (self.frontier, stamp.to_sec())
            )
        self.frontier_alive = msg is not None or answered
        if msg is None:
            return
        # This frame's decision, rather than whatever came last on the goal and state topics.
        self.goal.msg = PoseStamped(header=msg.header, pose=msg.goal) if msg.has_goal else self.goal.msg
        if msg.pose_age_s > 0.0:  # its tf wait gave way: the decision used an older pose
            self.late_pose_frames += 1
            rospy.logwarn_throttle(
                10.0,
                "sim_mav: %s decided the frame at t = %.2f from a pose %.2f s older than it "
                "(its tf came late): the run may not repeat"
                % (self.frontier, stamp.to_sec(), msg.pose_age_s),
            )
        self.state(msg.state)
        for name in self.stages_frontier:
            self.stages_frontier[name].append(getattr(msg, name + "_ms"))
        # The action's goal (or cancel) travels beside the stats: wait for it to match them.
        if self.nav is not None:
            position = (
                np.array([msg.goal.position.x, msg.goal.position.y, msg.goal.position.z])
                if msg.has_goal
                else None
            )
            if not self.nav.wait_for(position, 1.0):
                rospy.logwarn(
                    "sim_mav: the %s action's goal does not match %s's decision for the frame at t = %.2f: "
                    "the run may not repeat" % (self.action, self.frontier, stamp.to_sec())
                )

    def target(self, stamp):
        """What to fly to: (position, yaw, to_point) of the goal, to_point when fbet_frontier
        returns to the start (the pose itself, not a view of a frontier); None without a goal."""
        to_point = self.state.msg == ExplorationState.RETURNING
        if self.nav is not None:
            if not self.lockstep:
                self.nav.take()
            goal = self.nav.goal()
            return None if goal is None else (goal[0], goal[1], to_point)
        goal = self.goal.msg
        if goal is None:
            return None
        age = (stamp - goal.header.stamp).to_sec()
        if age > self.p["no_goal_timeout_s"]:
            rospy.loginfo_throttle(
                10.0, "sim_mav: no goal for %s for %.0f s: holding position" % (self.label, age)
            )
            return None
        q = goal.pose.orientation
        return (
            np.array([goal.pose.position.x, goal.pose.position.y, goal.pose.position.z]),
            math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z)),
            to_point,
        )

    def decide(self, stamp):
        """Takes this step's target and counts goal changes and switches (moves of over 1 m)."""
        target = self.target_now = self.target(stamp)
        if target is not None and (
            self.last_goal is None or np.linalg.norm(target[0] - self.last_goal) > 1e-6
        ):
            self.goals += 1
            self.switches += int(
                self.last_goal is not None and np.linalg.norm(target[0] - self.last_goal) > 1.0
            )
            self.last_goal = target[0]

    def step(self, t, dt, others, others_true):
        """Flies one time step towards the target, or holds without one, and reports what came of
        the goal."""
        if self.target_now is None:
            # No goal yet, or goals stopped coming: hold position, turning in place to look around.
            self.vehicle.hold(dt)
            self.idle_steps += 1
            return
        step = self.vehicle.fly(self.target_now, t, dt, others, others_true)
        self.path_length += step.moved
        self.waited_steps += int(step.waited)
        self.idle_steps += int(step.waited)
        if step.replanned:
            self.publish_path()
        if step.arrived and self.nav is not None:  # on the topic, fbet_frontier sees the MAV there
            self.nav.finish(True, "at the goal")
        if step.collided:
            self.collisions += 1
            self.vehicle_collisions += int(step.collided == "another vehicle")
            rospy.logerr(
                "sim_mav: collision with %s: the step of %s from (%.2f, %.2f, %.2f) is refused"
                % ((step.collided, self.label) + tuple(self.vehicle.true_pose()[:3]))
            )
        for why in step.failures:
            self.unreachable(self.target_now[0], why, self.target_now[2])

    def publish_path(self):
        m = Marker(
            header=Header(stamp=rospy.Time.now(), frame_id=self.p["frame_id"]),
            ns="sim_mav_path",
            type=Marker.LINE_STRIP,
            action=Marker.ADD,
            color=ColorRGBA(0.0, 1.0, 1.0, 1.0),
        )
        m.pose.orientation.w = 1.0
        m.scale.x = 0.03
        m.points = [Point(*q) for q in np.vstack([self.vehicle.pose[:3], self.vehicle.path]).tolist()]
        self.path_pub.publish(m)

    def unreachable(self, goal, why, to_point):
        """A goal the MAV cannot reach or see: the action aborts it (fbet_frontier blacklists
        it), or, on the topic interface, ~blacklist is called (not for the start)."""
        what = "%s (%.2f, %.2f, %.2f)" % (why, goal[0], goal[1], goal[2])
        if self.nav is not None:
            rospy.loginfo("sim_mav: %s: aborting the goal of %s" % (what, self.label))
            self.nav.finish(False, what)
            return
        if to_point:
            rospy.loginfo_throttle(10.0, "sim_mav: %s" % what)
            return
        rospy.loginfo("sim_mav: %s: blacklisting %.2f m around it" % (what, self.p["blacklist_radius_m"]))
        try:
            self.blacklist(center=Point(*goal), radius=self.p["blacklist_radius_m"], reason=what)
        except (rospy.ServiceException, rospy.ROSException) as e:
            rospy.logwarn("sim_mav: blacklist failed: %s" % e)

    def summary(self, dt, sim_time_s):
        return {
            "name": self.name or "mav",
            "path_length_m": self.path_length,
            "goals": self.goals,
            "goal_switches": self.switches,
            "collisions": self.collisions,
            "vehicle_collisions": self.vehicle_collisions,
            "idle_s": self.idle_steps * dt,
            "waited_s": self.waited_steps * dt,
            "late_pose_frames": self.late_pose_frames,
            "pose_drift_max_m": self.pose_drift_max.tolist(),
            "sent_bytes_per_s": self.bytes_sent / sim_time_s if sim_time_s > 0 else 0.0,
        }
