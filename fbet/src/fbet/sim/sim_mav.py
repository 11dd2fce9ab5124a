"""sim_mav: a holonomic MAV with yaw that carries the simulated RGB-D camera, flies to
fbet_frontier's goals through the space the map knows to be free, and writes the exploration
report. The goals come as a move_base_msgs/MoveBase action that it serves (interface "action",
as a robot's navigation stack would), or on fbet_frontier's ~goal topic (interface "topic"). In
simulated time it advances only after fbet_server and fbet_frontier have processed the last
frame, so a world and seed give the same run on any machine."""
import math
import os
import threading
import time
import xmlrpc.client

import actionlib
import numpy as np
import rosgraph
import rosnode
import rospy
from actionlib_msgs.msg import GoalStatus
from fbet.msg import ExplorationState, FrontierStats, MapUpdate
from fbet.srv import BlacklistRegion, GetChanges, SaveMap
from geometry_msgs.msg import Point, PoseStamped
from move_base_msgs.msg import MoveBaseAction
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker

from fbet.nodes import conversions
from fbet.sim import camera, planner, report, world as world_mod
from fbet.sim.pose_error import PoseError
from fbet.sim.vehicle import Vehicle
from fbet.sim.sensor_nodes import FramePublisher


def load_params(get=rospy.get_param):
    p = {name: get("~" + name, default) for name, default in (
        ("world", "office"), ("width", 160), ("height", 120), ("hfov_deg", 58.0), ("vfov_deg", 45.0),
        ("min_range_m", 0.5), ("max_range_m", 4.0), ("noise_stddev_m", 0.0), ("seed", 0), ("rate_hz", 10.0),
        ("pose_drift_m", 0.0), ("pose_drift_yaw_rad", 0.0), ("pose_noise_m", 0.0), ("pose_noise_yaw_rad", 0.0),
        ("max_speed_mps", 0.5), ("yaw_rate_radps", 0.75), ("radius_m", 0.2), ("clearance_margin_m", 0.1), ("time_limit_s", 300.0),
        ("goal_tolerance_m", 1.0), ("replan_distance_m", 0.5), ("no_goal_timeout_s", 10.0),
        ("blacklist_radius_m", 0.5), ("view_dwell_s", 1.0), ("view_min_m", 0.8), ("view_max_m", 2.0),
        ("plan_resolution_m", 0.1), ("output_dir", "fbet_output"),
        ("strategy", "fbet"), ("interface", "action"), ("move_base_action", "move_base"),
        ("map_frame", "map"), ("base_frame", "base_link"),
        ("optical_frame", "camera_depth_optical_frame"), ("server", "fbet_server"), ("frontier", "fbet_frontier"))}
    if p["interface"] not in ("action", "topic"):
        raise ValueError("~interface must be action or topic, not %r" % p["interface"])
    p["clearance_margin_m"] = float(p["clearance_margin_m"])
    if p["clearance_margin_m"] < 0.0:
        raise ValueError("~clearance_margin_m must be >= 0")
    for name in ("rate_hz", "max_speed_mps", "yaw_rate_radps", "radius_m", "time_limit_s", "goal_tolerance_m",
                 "replan_distance_m", "no_goal_timeout_s", "blacklist_radius_m", "view_dwell_s", "view_min_m",
                 "view_max_m", "plan_resolution_m"):
        p[name] = float(p[name])
        if not p[name] > 0.0:
            raise ValueError("~%s must be > 0" % name)
    return p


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
        self.server = actionlib.ActionServer(name, MoveBaseAction, self.on_event, self.on_event, auto_start=False)
        self.server.start()

    def on_event(self, handle):
        with self.cond:
            self.inbox.append(handle)
            self.cond.notify_all()

    def connected(self):
        """Whether a client listens to the goals' status and results and sends goals."""
        s = self.server
        return min(s.status_pub.get_num_connections(), s.result_pub.get_num_connections(),
                   s.goal_sub.get_num_connections()) > 0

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
                    handle.set_rejected(text="the goal is in frame '%s', not '%s'" % (pose.header.frame_id, self.frame))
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
        return np.array([pose.position.x, pose.position.y, pose.position.z]), \
            math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))

    def wait_for(self, position, timeout_s):
        """Until the active goal is at position (None: no active goal) or timeout_s (wall time)
        passed; whether it is."""
        deadline = time.monotonic() + timeout_s
        while True:
            self.take()
            goal = self.goal()
            if (goal is None) if position is None else (goal is not None and np.allclose(goal[0], position, atol=1e-5)):
                return True
            with self.cond:
                left = deadline - time.monotonic()
                if left <= 0.0:
                    return False
                if not self.inbox:
                    self.cond.wait(left)

    def finish(self, succeeded, text=""):
        if self.active is not None:
            if succeeded:
                self.active.set_succeeded(text=text)
            else:
                self.active.set_aborted(text=text)
            self.active = None


class SimMav:
    def __init__(self, p):
        self.p = p
        self.world = world_mod.load_world(p["world"])
        self.camera = camera.DepthCamera(width=p["width"], height=p["height"], hfov_deg=p["hfov_deg"],
                                         vfov_deg=p["vfov_deg"], min_range=p["min_range_m"], max_range=p["max_range_m"],
                                         noise_stddev=p["noise_stddev_m"], seed=p["seed"])
        self.out = FramePublisher(p["map_frame"])
        srv, front = p["server"].rstrip("/") + "/", p["frontier"].rstrip("/") + "/"
        self.goal, self.state = Latest(), Latest()  # the goal on ~goal (topic interface); fbet_frontier's state
        if not self.out.lockstep:  # in lockstep, each frame's FrontierStats carries its decision
            if p["interface"] == "topic":
                rospy.Subscriber(front + "goal", PoseStamped, self.goal, queue_size=1)
            rospy.Subscriber(front + "state", ExplorationState, lambda m: self.state(m.state), queue_size=1)
        self.nav = NavigationServer(p["move_base_action"], p["map_frame"]) if p["interface"] == "action" else None
        self.stats_cond = threading.Condition()
        self.frontier_stats, self.server_ms = {}, []
        self.stats_received, self.stats_seen = 0, 0
        self.stats_sub = rospy.Subscriber(front + "stats", FrontierStats, self.on_stats, queue_size=50)
        rospy.Subscriber(srv + "map_updates", MapUpdate, lambda m: self.server_ms.append(m.insert_ms), queue_size=50)
        for name in ("get_changes", "save_map"):
            rospy.wait_for_service(srv + name, 60.0)
        self.changes_service, self.get_changes = srv + "get_changes", None
        self.save_map = rospy.ServiceProxy(srv + "save_map", SaveMap)
        if self.nav is None:  # with the action, failures go back as its results
            rospy.wait_for_service(front + "blacklist", 60.0)
            self.blacklist = rospy.ServiceProxy(front + "blacklist", BlacklistRegion)
        self.frontier_alive = True
        self.path_pub = rospy.Publisher("~path", Marker, queue_size=1, latch=True)
        self.local = None
        # The map is built from the vehicle's pose estimate; the camera sees from the truth.
        self.vehicle = Vehicle(self.world, p, PoseError(p["pose_drift_m"], p["pose_drift_yaw_rad"], p["pose_noise_m"],
                                                        p["pose_noise_yaw_rad"], p["seed"]))
        if self.bubble_m(self.vehicle.pose[:3]) < p["radius_m"]:
            raise ValueError("the world's start is within ~radius of a box")
        self.stage_ms = {"render": [], "plan": self.vehicle.plan_ms}
        self.stages_frontier = {k: [] for k in ("fetch", "frontier", "clustering", "evaluation", "publish")}

    def on_stats(self, msg):
        with self.stats_cond:
            self.frontier_stats.setdefault(msg.header.stamp, msg)
            self.stats_received += 1
            self.stats_cond.notify_all()

    def wait_for_frontier_node(self, timeout_s=60.0):
        """In lockstep, until fbet_frontier listens to the map updates and its stats reach this
        node: a first frame it missed would stall the run for lockstep_timeout_s and make it
        unrepeatable."""
        if not self.out.lockstep:
            return
        topic = rospy.resolve_name(self.p["server"].rstrip("/") + "/map_updates")
        node = rospy.resolve_name(self.p["frontier"])
        master = rosgraph.Master(rospy.get_name())
        deadline = time.monotonic() + timeout_s
        while not rospy.is_shutdown() and time.monotonic() < deadline:
            _, subscribers, _ = master.getSystemState()
            if node in next((nodes for t, nodes in subscribers if t == topic), []) and \
                    self.stats_sub.get_num_connections() and (self.nav is None or self.nav.connected()):
                return
            time.sleep(0.05)  # wall time: the simulated clock stands still
        rospy.logwarn("sim_mav: %s does not listen to %s%s: going on without waiting" % (
            node, topic, "" if self.nav is None else " or to the %s action" % self.p["move_base_action"]))

    def wait_for_frontier(self, stamp):
        """Lockstep with fbet_frontier too (its goal for this frame comes before its stats), while it
        answers: once it has answered nothing for a frame, only a moment per frame, so that a dead
        node stalls nothing; any answer makes it alive again."""
        if not self.out.lockstep:
            return
        with self.stats_cond:
            self.stats_cond.wait_for(lambda: stamp in self.frontier_stats or rospy.is_shutdown(),
                                     timeout=self.out.lockstep_timeout_s if self.frontier_alive else 0.05)
            msg = self.frontier_stats.pop(stamp, None)
            self.frontier_stats = {k: v for k, v in self.frontier_stats.items() if k > stamp}  # not asked again
            answered, self.stats_seen = self.stats_received != self.stats_seen, self.stats_received
        if self.frontier_alive and msg is None:
            rospy.logwarn("sim_mav: no answer from fbet_frontier for the frame at t = %.2f" % stamp.to_sec())
        self.frontier_alive = msg is not None or answered
        if msg is not None:
            # This frame's decision, rather than whatever came last on the goal and state topics.
            self.goal.msg = PoseStamped(header=msg.header, pose=msg.goal) if msg.has_goal else self.goal.msg
            self.state(msg.state)
            for name in self.stages_frontier:
                self.stages_frontier[name].append(getattr(msg, name + "_ms"))
            # The action's goal (or cancel) travels beside the stats: wait for it to match them.
            if self.nav is not None:
                position = np.array([msg.goal.position.x, msg.goal.position.y, msg.goal.position.z]) \
                    if msg.has_goal else None
                if not self.nav.wait_for(position, 1.0):
                    rospy.logwarn("sim_mav: the %s action's goal does not match fbet_frontier's decision for the frame "
                                  "at t = %.2f: the run may not repeat" % (self.p["move_base_action"], stamp.to_sec()))

    def run(self):
        p, world = self.p, self.world
        dt = 1.0 / p["rate_hz"]
        stamp0 = rospy.Time(1.0) if self.out.sim_time else rospy.Time.now()
        self.out.static_tf_pub.sendTransform(conversions.transform(
            p["base_frame"], p["optical_frame"], stamp0, (0.0, 0.0, 0.0), camera.Q_BODY_OPTICAL))
        self.out.wait_for_server()
        self.wait_for_frontier_node()
        rate = None if self.out.lockstep else rospy.Rate(p["rate_hz"])
        times, coverage, trajectory = [], [], []
        path_length, collisions, goals, switches, last_goal = 0.0, 0, 0, 0, None
        wall_start = time.time()
        stop_reason = "shutdown"
        for i in range(int(p["time_limit_s"] * p["rate_hz"]) + 1):
            if rospy.is_shutdown():
                break
            t = i * dt
            stamp = self.out.stamp(stamp0, i, p["rate_hz"])
            start = time.perf_counter()
            true_pose = self.vehicle.true_pose()
            points = self.camera.render(world, true_pose[:3], true_pose[3])
            self.stage_ms["render"].append(1e3 * (time.perf_counter() - start))
            reported = self.vehicle.pose_error.published(self.vehicle.pose)
            tf = conversions.transform(p["map_frame"], p["base_frame"], stamp, reported[:3],
                                       conversions.yaw_quaternion(reported[3]))
            self.out.publish(stamp, [tf], points, p["optical_frame"], self.camera.width, self.camera.height)
            self.wait_for_frontier(stamp)
            answer = self.fetch_changes()  # None while fbet_server is away: fly on with the map as it was
            if answer is None and self.local is None:
                time.sleep(0.1)
                continue
            if self.local is None:
                self.local = planner.LocalMap(world.bounds, answer.resolution)
                # Plan with a margin: thin things seen edge-on may be missing from the map.
                self.vehicle.planner = planner.Planner(self.local, p["radius_m"] + p["clearance_margin_m"],
                                               max(1, int(round(p["plan_resolution_m"] / answer.resolution))))
                idx, inside = self.local.index(world.free_cell_centers(answer.resolution))
                self.local.track(idx[inside])
            if answer is not None:
                self.local.apply(answer.points.reshape(-1, 3), np.frombuffer(answer.states, np.uint8), answer.full,
                                 answer.sizes)
            # The MAV starts in free space: a bubble around the start is free (the camera sees nothing
            # nearer than min_range and only a narrow cone just beyond it, so the MAV could not leave
            # a bubble smaller than min_range + its planning radius); afterwards the body sweeps
            # free space that the camera saw from further back. A new map (a restarted fbet_server)
            # starts like the first: the MAV is in free space, in a bubble it cannot see.
            new_map = i == 0 or (answer is not None and answer.full)
            self.local.sweep(self.vehicle.pose[:3], self.bubble_m(self.vehicle.pose[:3]) if new_map else p["radius_m"])
            times.append(t)
            coverage.append(self.local.coverage())
            trajectory.append(true_pose)
            if i % int(max(1, 5 * p["rate_hz"])) == 0:
                rospy.loginfo("t = %6.1f s  coverage %5.1f %%  at (%.2f, %.2f, %.2f)  goals %3d  goal %s", t,
                              100 * coverage[-1], self.vehicle.pose[0], self.vehicle.pose[1], self.vehicle.pose[2], goals,
                              "-" if last_goal is None else "(%.2f, %.2f, %.2f)" % tuple(last_goal))
            if self.state.msg == ExplorationState.COMPLETE:
                stop_reason = "exploration complete"
                break
            target = self.target(stamp)
            if target is not None and (last_goal is None or np.linalg.norm(target[0] - last_goal) > 1e-6):
                goals += 1
                switches += int(last_goal is not None and np.linalg.norm(target[0] - last_goal) > 1.0)
                last_goal = target[0]
            if target is None:
                # No goal yet, or goals stopped coming: hold position, turning in place to look around.
                self.vehicle.hold(dt)
            else:
                moved, collided = self.step(target, t, dt)
                path_length += moved
                collisions += collided
            self.vehicle.pose_error.step(dt)
            if rate is not None:
                rate.sleep()
        else:
            stop_reason = "time limit"
        self.finish(times, coverage, trajectory, path_length, goals, switches, stop_reason, collisions,
                    time.time() - wall_start)

    def bubble_m(self, position):
        """Radius of the free bubble assumed around the MAV on a new map: min_range + radius +
        clearance margin, or up to the nearest box if that is nearer."""
        p = self.p
        return min(p["min_range_m"] + p["radius_m"] + p["clearance_margin_m"], self.world.distance(position) - 1e-3)

    def fetch_changes(self):
        """This frame's map changes, or None while fbet_server is away (killed, restarting): its
        next answer is then the whole new map, which replaces this node's copy."""
        try:
            if self.get_changes is None:
                self.get_changes = rospy.ServiceProxy(self.changes_service, conversions.numpy_service(GetChanges),
                                                      persistent=True)
            return self.get_changes(all_known=False)
        except (rospy.ServiceException, rospy.ROSException) as e:
            rospy.logwarn_throttle(5.0, "sim_mav: get_changes failed (fbet_server restarting?): %s" % e)
            if self.get_changes is not None:
                self.get_changes.close()
            self.get_changes = None
            return None

    def target(self, stamp):
        """What to fly to: (position, yaw, to_point) of the goal, to_point when fbet_frontier
        returns to the start (the pose itself, not a view of a frontier); None without a goal."""
        to_point = self.state.msg == ExplorationState.RETURNING
        if self.nav is not None:
            if not self.out.lockstep:
                self.nav.take()
            goal = self.nav.goal()
            return None if goal is None else (goal[0], goal[1], to_point)
        goal = self.goal.msg
        if goal is None:
            return None
        age = (stamp - goal.header.stamp).to_sec()
        if age > self.p["no_goal_timeout_s"]:
            rospy.logwarn_throttle(10.0, "sim_mav: no goal for %.0f s: holding position" % age)
            return None
        q = goal.pose.orientation
        return np.array([goal.pose.position.x, goal.pose.position.y, goal.pose.position.z]), \
            math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z)), to_point

    def step(self, target, t, dt):
        """Flies one time step (the vehicle model's); reports what came of the goal. Returns
        (distance moved, 1 if a collision was stopped)."""
        step = self.vehicle.fly(target, t, dt)
        if step.replanned:
            self.publish_path()
        if step.arrived and self.nav is not None:  # on the topic, fbet_frontier sees the MAV there
            self.nav.finish(True, "at the goal")
        if step.collided:
            rospy.logerr("sim_mav: collision: the step from (%.2f, %.2f, %.2f) is refused", *self.vehicle.true_pose()[:3])
        for why in step.failures:
            self.unreachable(target[0], why, target[2])
        return step.moved, int(step.collided)

    def publish_path(self):
        m = Marker(header=Header(stamp=rospy.Time.now(), frame_id=self.p["map_frame"]), ns="sim_mav_path",
                   type=Marker.LINE_STRIP, action=Marker.ADD, color=ColorRGBA(0.0, 1.0, 1.0, 1.0))
        m.pose.orientation.w = 1.0
        m.scale.x = 0.03
        m.points = [Point(*q) for q in np.vstack([self.vehicle.pose[:3], self.vehicle.path]).tolist()]
        self.path_pub.publish(m)

    def unreachable(self, goal, why, to_point):
        """A goal the MAV cannot reach or see: the action aborts it (fbet_frontier blacklists
        it), or, on the topic interface, ~blacklist is called (not for the start)."""
        what = "%s (%.2f, %.2f, %.2f)" % (why, goal[0], goal[1], goal[2])
        if self.nav is not None:
            rospy.logwarn("sim_mav: %s: aborting the goal" % what)
            self.nav.finish(False, what)
            return
        if to_point:
            rospy.logwarn_throttle(10.0, "sim_mav: %s" % what)
            return
        rospy.logwarn("sim_mav: %s: blacklisting %.2f m around it" % (what, self.p["blacklist_radius_m"]))
        try:
            self.blacklist(center=Point(*goal), radius=self.p["blacklist_radius_m"])
        except (rospy.ServiceException, rospy.ROSException) as e:
            rospy.logwarn("sim_mav: blacklist failed: %s" % e)

    def finish(self, times, coverage, trajectory, path_length, goals, switches, stop_reason, collisions, wall_s):
        p = self.p
        output_dir = os.path.abspath(os.path.expanduser(p["output_dir"]))
        os.makedirs(output_dir, exist_ok=True)
        map_file = os.path.join(output_dir, "map.bt")
        try:
            saved = self.save_map(path=map_file, overwrite=True).success  # its own output folder
        except (rospy.ServiceException, rospy.ROSException):
            saved = False
        run = {"world": os.path.splitext(os.path.basename(world_mod.world_path(p["world"])))[0],
               "strategy": p["strategy"], "interface": p["interface"], "times": times, "coverage": coverage, "trajectory": trajectory,
               "path_length_m": path_length,
               "goals": goals, "goal_switches": switches, "stop_reason": stop_reason, "collisions": collisions, "wall_s": wall_s,
               "map_file": map_file if saved else None, "resolution": self.local.resolution if self.local else None,
               "camera": "%d x %d at %.0f Hz" % (self.camera.width, self.camera.height, p["rate_hz"]),
               "stages": {"fbet_server": {"insert": self.server_ms}, "fbet_frontier": self.stages_frontier,
                          "sim_mav": self.stage_ms},
               "peak_memory_mib": {n: peak_memory_mib("/" + n) for n in ("fbet_server", "fbet_frontier", "sim_mav")}}
        summary = report.write(output_dir, run)
        print(summary, flush=True)
        self.out.finish()


def peak_memory_mib(node):
    """VmHWM of a ROS node's process, asked through its XML-RPC API (the node may run anywhere,
    but this reads /proc, so only a node on this machine answers)."""
    try:
        uri = rosnode.get_api_uri(rosgraph.Master("/sim_mav"), node)
        _, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/sim_mav")
        with open("/proc/%d/status" % pid) as f:
            return next(int(line.split()[1]) / 1024.0 for line in f if line.startswith("VmHWM:"))
    except (OSError, StopIteration, TypeError, rosnode.ROSNodeIOException, xmlrpc.client.Error):
        return float("nan")


def main():
    rospy.init_node("sim_mav")
    try:
        params = load_params()
        mav = SimMav(params)
    except (ValueError, OSError, rospy.ROSException) as e:
        rospy.logfatal("sim_mav: %s" % e)
        raise SystemExit(1)
    mav.run()
    rospy.signal_shutdown("run complete")
