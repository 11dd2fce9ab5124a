"""sim_mav: a holonomic MAV with yaw that carries the simulated RGB-D camera, flies to
fbet_frontier's goals through the space the map knows to be free, and writes the exploration
report. In simulated time it advances only after fbet_server and fbet_frontier have processed the
last frame, so a world and seed give the same run on any machine."""
import math
import os
import threading
import time
import xmlrpc.client

import numpy as np
import rosgraph
import rosnode
import rospy
from fbet.msg import FrontierStats, MapUpdate
from fbet.srv import BlacklistRegion, GetChanges, SaveMap
from geometry_msgs.msg import Point, PoseStamped
from std_msgs.msg import Bool, ColorRGBA, Header
from visualization_msgs.msg import Marker

from fbet import camera, conversions, planner, report, world as world_mod
from fbet.sensor_nodes import FramePublisher


def load_params(get=rospy.get_param):
    p = {name: get("~" + name, default) for name, default in (
        ("world", "office"), ("width", 160), ("height", 120), ("hfov_deg", 58.0), ("vfov_deg", 45.0),
        ("min_range", 0.5), ("max_range", 4.0), ("noise_stddev", 0.0), ("seed", 0), ("rate_hz", 10.0),
        ("max_speed", 0.5), ("yaw_rate", 0.75), ("radius", 0.2), ("clearance_margin_m", 0.1), ("time_limit_s", 300.0),
        ("goal_tolerance_m", 1.0), ("replan_distance_m", 0.5), ("no_goal_timeout_s", 10.0),
        ("blacklist_radius_m", 0.5), ("view_dwell_s", 1.0), ("view_min_m", 0.8), ("view_max_m", 2.0),
        ("plan_resolution", 0.1), ("output_dir", "fbet_output"),
        ("strategy", "fbet"), ("map_frame", "map"), ("base_frame", "base_link"),
        ("optical_frame", "camera_depth_optical_frame"), ("server", "fbet_server"), ("frontier", "fbet_frontier"))}
    p["clearance_margin_m"] = float(p["clearance_margin_m"])
    if p["clearance_margin_m"] < 0.0:
        raise ValueError("~clearance_margin_m must be >= 0")
    for name in ("rate_hz", "max_speed", "yaw_rate", "radius", "time_limit_s", "goal_tolerance_m",
                 "replan_distance_m", "no_goal_timeout_s", "blacklist_radius_m", "view_dwell_s", "view_min_m",
                 "view_max_m", "plan_resolution"):
        p[name] = float(p[name])
        if not p[name] > 0.0:
            raise ValueError("~%s must be > 0" % name)
    return p


class Latest:
    def __init__(self):
        self.msg = None

    def __call__(self, msg):
        self.msg = msg


class SimMav:
    def __init__(self, p):
        self.p = p
        self.world = world_mod.load_world(p["world"])
        self.camera = camera.DepthCamera(width=p["width"], height=p["height"], hfov_deg=p["hfov_deg"],
                                         vfov_deg=p["vfov_deg"], min_range=p["min_range"], max_range=p["max_range"],
                                         noise_stddev=p["noise_stddev"], seed=p["seed"])
        self.out = FramePublisher(p["map_frame"])
        srv, front = p["server"].rstrip("/") + "/", p["frontier"].rstrip("/") + "/"
        self.goal, self.complete = Latest(), Latest()
        if not self.out.lockstep:  # in lockstep, each frame's FrontierStats carries its decision
            rospy.Subscriber(front + "goal", PoseStamped, self.goal, queue_size=1)
            rospy.Subscriber(front + "exploration_complete", Bool, self.complete, queue_size=1)
        self.stats_cond = threading.Condition()
        self.frontier_stats, self.server_ms = {}, []
        self.stats_received, self.stats_seen = 0, 0
        self.stats_sub = rospy.Subscriber(front + "stats", FrontierStats, self.on_stats, queue_size=50)
        rospy.Subscriber(srv + "map_updates", MapUpdate, lambda m: self.server_ms.append(m.insert_ms), queue_size=50)
        for name in ("get_changes", "save_map"):
            rospy.wait_for_service(srv + name, 60.0)
        rospy.wait_for_service(front + "blacklist", 60.0)
        self.changes_service, self.get_changes = srv + "get_changes", None
        self.save_map = rospy.ServiceProxy(srv + "save_map", SaveMap)
        self.blacklist = rospy.ServiceProxy(front + "blacklist", BlacklistRegion)
        self.frontier_alive = True
        self.path_pub = rospy.Publisher("~path", Marker, queue_size=1, latch=True)
        self.local = None
        self.pose = np.array(self.world.start, dtype=float)  # x, y, z, yaw
        if self.bubble_m(self.pose[:3]) < p["radius"]:
            raise ValueError("the world's start is within ~radius of a box")
        self.path, self.planned_goal, self.arrived = None, None, None
        self.stage_ms = {"render": [], "plan": []}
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
                    self.stats_sub.get_num_connections():
                return
            time.sleep(0.05)  # wall time: the simulated clock stands still
        rospy.logwarn("sim_mav: %s does not listen to %s: going on without waiting" % (node, topic))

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
            # This frame's decision, rather than whatever came last on the goal topics.
            self.goal.msg = PoseStamped(header=msg.header, pose=msg.goal) if msg.has_goal else self.goal.msg
            self.complete.msg = Bool(msg.complete)
            for name in self.stages_frontier:
                self.stages_frontier[name].append(getattr(msg, name + "_ms"))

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
        path_length, collisions, goals, last_goal = 0.0, 0, 0, None
        wall_start = time.time()
        stop_reason = "shutdown"
        for i in range(int(p["time_limit_s"] * p["rate_hz"]) + 1):
            if rospy.is_shutdown():
                break
            t = i * dt
            stamp = self.out.stamp(stamp0, i, p["rate_hz"])
            start = time.perf_counter()
            points = self.camera.render(world, self.pose[:3], self.pose[3])
            self.stage_ms["render"].append(1e3 * (time.perf_counter() - start))
            tf = conversions.transform(p["map_frame"], p["base_frame"], stamp, self.pose[:3],
                                       conversions.yaw_quaternion(self.pose[3]))
            self.out.publish(stamp, [tf], points, p["optical_frame"], self.camera.width, self.camera.height)
            self.wait_for_frontier(stamp)
            answer = self.fetch_changes()  # None while fbet_server is away: fly on with the map as it was
            if answer is None and self.local is None:
                time.sleep(0.1)
                continue
            if self.local is None:
                self.local = planner.LocalMap(world.bounds, answer.resolution)
                # Plan with a margin: thin things seen edge-on may be missing from the map.
                self.planner = planner.Planner(self.local, p["radius"] + p["clearance_margin_m"],
                                               max(1, int(round(p["plan_resolution"] / answer.resolution))))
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
            self.local.sweep(self.pose[:3], self.bubble_m(self.pose[:3]) if new_map else p["radius"])
            times.append(t)
            coverage.append(self.local.coverage())
            trajectory.append(self.pose.copy())
            if i % int(max(1, 5 * p["rate_hz"])) == 0:
                rospy.loginfo("t = %6.1f s  coverage %5.1f %%  at (%.2f, %.2f, %.2f)  goals %3d  goal %s", t,
                              100 * coverage[-1], self.pose[0], self.pose[1], self.pose[2], goals,
                              "-" if self.goal.msg is None else "(%.2f, %.2f, %.2f)" % (
                                  self.goal.msg.pose.position.x, self.goal.msg.pose.position.y,
                                  self.goal.msg.pose.position.z))
            if self.complete.msg is not None and self.complete.msg.data:
                stop_reason = "exploration complete"
                break
            goal = self.goal.msg
            if goal is not None:
                g = np.array([goal.pose.position.x, goal.pose.position.y, goal.pose.position.z])
                if last_goal is None or np.linalg.norm(g - last_goal) > 1e-6:
                    goals += 1
                    last_goal = g
            if goal is None or (stamp - goal.header.stamp).to_sec() > p["no_goal_timeout_s"]:
                # No goal yet, or goals stopped coming: hold position, turning in place to look around.
                if goal is not None:
                    rospy.logwarn_throttle(10.0, "sim_mav: no goal for %.0f s: holding position" % (
                        (stamp - goal.header.stamp).to_sec()))
                self.path = None
                self.pose[3] += p["yaw_rate"] * dt
            else:
                moved, collided = self.step(last_goal, t, dt)
                path_length += moved
                collisions += collided
            if rate is not None:
                rate.sleep()
        else:
            stop_reason = "time limit"
        self.finish(times, coverage, trajectory, path_length, goals, stop_reason, collisions, time.time() - wall_start)

    def bubble_m(self, position):
        """Radius of the free bubble assumed around the MAV on a new map: min_range + radius +
        clearance margin, or up to the nearest box if that is nearer."""
        p = self.p
        return min(p["min_range"] + p["radius"] + p["clearance_margin_m"], self.world.distance(position) - 1e-3)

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

    def step(self, goal, t, dt):
        """Flies one time step towards a view of goal; returns (distance moved, 1 if a collision was
        stopped)."""
        p = self.p
        if self.path is None or np.linalg.norm(goal - self.planned_goal) > p["replan_distance_m"]:
            self.arrived = None
            start = time.perf_counter()
            # A view of the goal within the camera's depth range and (with a margin) its vertical field.
            self.path = self.planner.plan(self.pose[:3], goal, p["view_min_m"], p["view_max_m"],
                                          math.radians(p["vfov_deg"]) / 2.0 * 0.8, p["goal_tolerance_m"])
            self.stage_ms["plan"].append(1e3 * (time.perf_counter() - start))
            self.planned_goal = goal
            if self.path is None:
                self.report_unreachable(goal, "no path to a view of", p["blacklist_radius_m"])
                return 0.0, 0
            self.path = self.path[1:] if len(self.path) > 1 else self.path
            self.publish_path()
        budget, position = p["max_speed"] * dt, self.pose[:3].copy()
        while budget > 1e-9 and len(self.path):
            step = self.path[0] - position
            d = float(np.linalg.norm(step))
            if d <= budget:
                position, budget = self.path[0].copy(), budget - d
                self.path = self.path[1:]
            else:
                position, budget = position + step * (budget / d), 0.0
        # Face the way it flies (the camera sees where it goes), and the goal once there.
        heading = position - self.pose[:3]
        to_goal = goal - position
        arriving = len(self.path) == 0 or np.linalg.norm(self.path[-1] - position) < 0.5
        target_yaw = math.atan2(to_goal[1], to_goal[0]) if arriving or np.hypot(heading[0], heading[1]) < 1e-6 \
            else math.atan2(heading[1], heading[0])
        turn = math.atan2(math.sin(target_yaw - self.pose[3]), math.cos(target_yaw - self.pose[3]))
        self.pose[3] += float(np.clip(turn, -p["yaw_rate"] * dt, p["yaw_rate"] * dt))
        if not len(self.path) and abs(turn) < 0.1:
            # At the view, facing the goal: it should vanish from the frontiers; if it stays, the
            # camera cannot see it from here.
            self.arrived = t if self.arrived is None else self.arrived
            if t - self.arrived > p["view_dwell_s"]:
                self.report_unreachable(goal, "cannot see", p["blacklist_radius_m"])
                self.path, self.arrived = None, None
        if self.world.collides(position, p["radius"]) or not self.world.inside_bounds(position):
            rospy.logerr("sim_mav: collision at (%.2f, %.2f, %.2f): the step is refused", *position)
            self.report_unreachable(goal, "collided on the way to", p["blacklist_radius_m"])
            self.path = None
            return 0.0, 1
        moved = float(np.linalg.norm(position - self.pose[:3]))
        self.pose[:3] = position
        return moved, 0

    def publish_path(self):
        m = Marker(header=Header(stamp=rospy.Time.now(), frame_id=self.p["map_frame"]), ns="sim_mav_path",
                   type=Marker.LINE_STRIP, action=Marker.ADD, color=ColorRGBA(0.0, 1.0, 1.0, 1.0))
        m.pose.orientation.w = 1.0
        m.scale.x = 0.03
        m.points = [Point(*q) for q in np.vstack([self.pose[:3], self.path]).tolist()]
        self.path_pub.publish(m)

    def report_unreachable(self, goal, why, radius):
        rospy.logwarn("sim_mav: %s (%.2f, %.2f, %.2f): blacklisting %.2f m around it", why, *goal, radius)
        try:
            self.blacklist(center=Point(*goal), radius=radius)
        except (rospy.ServiceException, rospy.ROSException) as e:
            rospy.logwarn("sim_mav: blacklist failed: %s" % e)

    def finish(self, times, coverage, trajectory, path_length, goals, stop_reason, collisions, wall_s):
        p = self.p
        output_dir = os.path.abspath(os.path.expanduser(p["output_dir"]))
        os.makedirs(output_dir, exist_ok=True)
        map_file = os.path.join(output_dir, "map.bt")
        try:
            saved = self.save_map(path=map_file, overwrite=True).success  # its own output folder
        except (rospy.ServiceException, rospy.ROSException):
            saved = False
        run = {"world": os.path.splitext(os.path.basename(world_mod.world_path(p["world"])))[0],
               "strategy": p["strategy"], "times": times, "coverage": coverage, "trajectory": trajectory,
               "path_length_m": path_length,
               "goals": goals, "stop_reason": stop_reason, "collisions": collisions, "wall_s": wall_s,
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
