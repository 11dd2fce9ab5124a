"""sim_mav: a holonomic MAV with yaw that carries the simulated RGB-D camera, flies to
fbet_frontier's goals through the space the map knows to be free, and writes the exploration
report. The goals come as a move_base_msgs/MoveBase action that it serves (interface "action",
as a robot's navigation stack would), or on fbet_frontier's ~goal topic (interface "topic"). In
simulated time it advances only after fbet_server and fbet_frontier have processed the last
frame, so a world and seed give the same run on any machine."""
import os
import time
import xmlrpc.client

import numpy as np
import rosgraph
import rosnode
import rospy
from fbet.msg import ExplorationState, MapUpdate, SharedScan
from fbet.srv import GetChanges, SaveMap

from fbet.core import frontier
from fbet.nodes import conversions
from fbet.nodes.map_client import Persistent
from fbet.sim import camera, planner, report, world as world_mod
from fbet.sim import mav_params
from fbet.sim_nodes.member import Member
from fbet.sim_nodes.sensor_nodes import FramePublisher


def load_params(get=rospy.get_param, warn=rospy.logwarn):
    """sim_mav's parameters (mav_params has the rules)."""
    return mav_params.load(get, warn)


class MapView:
    """sim_mav's copy of one fbet_server's map (made at its first answer), for the vehicles that
    plan on it and for the coverage."""

    def __init__(self, server):
        self.server = server
        self.get_changes = Persistent(server + "get_changes", GetChanges)
        self.save_map = rospy.ServiceProxy(server + "save_map", SaveMap)
        self.local = None

    def fetch(self):
        """This frame's map changes, or None while fbet_server is away (killed, restarting): its
        next answer is then the whole new map, which replaces this copy."""
        try:
            return self.get_changes(all_known=False)
        except (rospy.ServiceException, rospy.ROSException) as e:
            rospy.logwarn_throttle(5.0, "sim_mav: get_changes failed (fbet_server restarting?): %s" % e)
            return None


class SimMav:
    def __init__(self, p):
        self.p = p
        self.world = world_mod.load_world(p["world"])
        if p["robots"] > len(self.world.starts):
            raise ValueError(
                "~robots is %d, but world %s has %d start%s (its starts: list)"
                % (
                    p["robots"],
                    p["world"],
                    len(self.world.starts),
                    "" if len(self.world.starts) == 1 else "s",
                )
            )
        names = [""] if p["robots"] == 1 else ["mav%d" % k for k in range(p["robots"])]
        # map_sharing scans: each vehicle maps on board, on a server in its namespace.
        self.on_board = p["map_sharing"] == "scans"
        self.out = FramePublisher(p["frame_id"], [n + "/" for n in names] if self.on_board else ("",))
        servers = [n + "/fbet_server/" for n in names] if self.on_board else [p["server"].rstrip("/") + "/"]
        self.server_ms = [[] for _ in servers]
        self.scan_bytes, self.scans_sent = [0] * len(names), [0] * len(names)
        self.last_update = [None] * len(names)
        for k, srv in enumerate(servers):
            rospy.Subscriber(srv + "map_updates", MapUpdate, self.on_update, callback_args=k, queue_size=50)
            if self.on_board:  # the scans as they leave the vehicle (before a link simulator)
                topic = srv + "scans" if p["link_faults"] else "/team_scans"
                rospy.Subscriber(topic, SharedScan, self.on_scan, callback_args=k, queue_size=200)
            for name in ("get_changes", "save_map"):
                rospy.wait_for_service(srv + name, 60.0)
        self.servers = servers
        self.views = [MapView(srv) for srv in servers]
        self.team = [Member(p, name, k, self.world, self.out.lockstep) for k, name in enumerate(names)]
        self.disagreement = []  # (t, cells known by one map only, known by both as free and occupied)
        for m in self.team:
            if self.bubble_m(m.vehicle.pose[:3]) < p["radius_m"]:
                raise ValueError("%s's start is within ~radius_m of a box" % m.label)
        self.stage_ms = {"render": [], "plan": []}

    def wait_for_frontier_node(self, timeout_s=60.0):
        """In lockstep, until every fbet_frontier listens to the map updates and its stats reach
        this node: a first frame one missed would stall the run for lockstep_timeout_s and make it
        unrepeatable."""
        if not self.out.lockstep:
            return
        master = rosgraph.Master(rospy.get_name())
        deadline = time.monotonic() + timeout_s

        def topic(k):
            return rospy.resolve_name(self.servers[k if self.on_board else 0] + "map_updates")

        waiting = list(range(len(self.team)))
        while waiting and not rospy.is_shutdown() and time.monotonic() < deadline:
            waiting = [k for k in waiting if not self.team[k].listening(master, topic(k))]
            time.sleep(0.05)  # wall time: the simulated clock stands still
        for m in (self.team[k] for k in waiting):
            rospy.logwarn(
                "sim_mav: %s does not listen to %s%s: going on without waiting"
                % (
                    rospy.resolve_name(m.frontier),
                    topic(self.team.index(m)),
                    "" if m.nav is None else " or to the %s action" % m.action,
                )
            )

    def run(self):
        p, n = self.p, len(self.team)
        dt = 1.0 / p["rate_hz"]
        stamp0 = rospy.Time(1.0) if self.out.sim_time else rospy.Time.now()
        self.out.static_tf_pub.sendTransform(
            [
                conversions.transform(
                    m.base_frame, m.optical_frame, stamp0, (0.0, 0.0, 0.0), camera.Q_BODY_OPTICAL
                )
                for m in self.team
            ]
        )
        self.out.wait_for_server()
        self.wait_for_frontier_node()
        rate = None if self.out.lockstep else rospy.Rate(p["rate_hz"])
        times, coverage, trajectory, claims = [], [], [], [0, 0]  # claims: steps shared, claimed
        wall_start = time.time()
        stop_reason = "shutdown"
        for i in range(int(p["time_limit_s"] * p["rate_hz"]) + 1):
            if rospy.is_shutdown():
                break
            t = i * dt
            stamp = self.publish_frames(i, stamp0)
            # None while an fbet_server is away: fly on with the map as it was.
            answers = [view.fetch() for view in self.views]
            if any(a is None and v.local is None for a, v in zip(answers, self.views)):
                time.sleep(0.1)
                continue
            for view, answer in zip(self.views, answers):
                self.update_map(i, view, answer)
            times.append(t)
            # On board, the team has covered what every vehicle's map holds.
            coverage.append(min(view.local.coverage() for view in self.views))
            if self.on_board and i % int(max(1, p["rate_hz"])) == 0:
                self.disagreement.append((t,) + self.map_disagreement())
            trajectory.append([m.vehicle.true_pose() for m in self.team])
            if i % int(max(1, 5 * p["rate_hz"])) == 0:
                self.log_progress(t, coverage[-1])
            # A vehicle whose fbet_frontier stopped answering has dropped out: the others finish.
            if all(
                m.state.msg == ExplorationState.COMPLETE for m in self.team if m.frontier_alive or n == 1
            ) and any(m.frontier_alive for m in self.team):
                stop_reason = "exploration complete"
                break
            for m in self.team:
                m.decide(stamp)
            self.count_claims(claims)
            self.move(t, dt)
            if rate is not None:
                rate.sleep()
        else:
            stop_reason = "time limit"
        self.finish(
            times,
            coverage,
            trajectory,
            stop_reason,
            time.time() - wall_start,
            claims[1] / claims[0] if claims[0] else 0.0,
        )

    def publish_frames(self, i, stamp0):
        """The step's frames: the vehicles' cameras take turns within the step, each frame with
        its own stamp, so that every fbet_frontier answers each one (one vehicle: the frames of the
        step); in lockstep, until each fbet_frontier has. Returns the last frame's stamp."""
        p, n = self.p, len(self.team)
        for k, m in enumerate(self.team):
            stamp = self.out.stamp(stamp0, i * n + k, p["rate_hz"] * n)
            start = time.perf_counter()
            true_pose = m.vehicle.true_pose()
            points = m.camera.render(self.world, true_pose[:3], true_pose[3])
            self.stage_ms["render"].append(1e3 * (time.perf_counter() - start))
            tfs = []
            for other in self.team:
                reported = other.vehicle.pose_error.published(other.vehicle.pose)
                tfs.append(
                    conversions.transform(
                        p["frame_id"],
                        other.base_frame,
                        stamp,
                        reported[:3],
                        conversions.yaw_quaternion(reported[3]),
                    )
                )
            m.bytes_sent += self.out.publish(
                stamp,
                tfs,
                points,
                m.optical_frame,
                m.camera.width,
                m.camera.height,
                m.camera.intrinsics(),
                k if self.on_board else 0,
            ) + conversions.serialized_size(tfs[k])
            if self.out.lockstep:
                for member in self.team:
                    member.wait_for_frontier(stamp, self.out.lockstep_timeout_s)
        return stamp

    def update_map(self, i, view, answer):
        """A server's copy of the map (made at the first answer, with the planners of the vehicles
        that plan on it), the answer applied (None: fbet_server away), and the space the bodies
        sweep."""
        p = self.p
        members = [m for k, m in enumerate(self.team) if not self.on_board or self.views[k] is view]
        if view.local is None:
            view.local = planner.LocalMap(
                self.world.bounds, answer.resolution, p["obstacle_sightings"], p["forget_detached_obstacles"]
            )
            idx, inside = view.local.index(self.world.free_cell_centers(answer.resolution))
            view.local.track(idx[inside])
            for m in members:
                # Plan with a margin: thin things seen edge-on may be missing from the map.
                margin = p["radius_m"] + p["clearance_margin_m"]
                m.vehicle.planner = planner.Planner(
                    view.local,
                    margin,
                    max(1, int(round(p["plan_resolution_m"] / answer.resolution))),
                    keep_out_m=2.0 * margin,
                    vertical_margin_m=p["vertical_margin_m"],
                )
        if answer is not None:
            view.local.apply(
                answer.points.reshape(-1, 3),
                np.frombuffer(answer.states, np.uint8),
                answer.full,
                answer.sizes,
            )
        # The MAV starts in free space: a bubble around the start is free (the camera sees nothing
        # nearer than min_range and only a narrow cone just beyond it, so the MAV could not leave
        # a bubble smaller than min_range + its planning radius); afterwards the body sweeps
        # free space that the camera saw from further back. A new map (a restarted fbet_server)
        # starts like the first: the MAV is in free space, in a bubble it cannot see.
        # Every vehicle's body, in every vehicle's map: each knows where the others flew (their
        # poses are on tf), as one shared map would, so that on-board maps change only the maps.
        new_map = i == 0 or (answer is not None and answer.full)
        for m in self.team:
            position = m.vehicle.pose[:3]
            view.local.sweep(position, self.bubble_m(position) if new_map else p["radius_m"])

    def map_disagreement(self):
        """Cells of the world's box that the vehicles' maps (on board) know differently: known by
        one and unknown to another, which only scans not (yet) inserted cause since a cell is known
        once any scan touched it, whatever the order; and known by both with different states,
        which the order of the scans also causes (log-odds clamping), until the cell is seen again."""
        first = self.views[0].local.states
        known = first != frontier.UNKNOWN
        one, both = 0, 0
        for v in self.views[1:]:
            other = v.local.states != frontier.UNKNOWN
            one += int(np.count_nonzero(known != other))
            both += int(np.count_nonzero(known & other & (v.local.states != first)))
        return one, both

    def on_update(self, msg, k):
        self.last_update[k] = msg
        if not msg.scan_vehicle:
            self.server_ms[k].append(msg.insert_ms)

    def on_scan(self, msg, k):
        if self.p["link_faults"] or msg.vehicle == self.team[k].base_frame:  # /team_scans has every vehicle's
            self.scan_bytes[k] += conversions.serialized_size(msg)
            self.scans_sent[k] += 1

    def log_progress(self, t, coverage):
        for m in self.team:
            rospy.loginfo(
                "t = %6.1f s  coverage %5.1f %%  %s at (%.2f, %.2f, %.2f)  goals %3d  goal %s",
                t,
                100 * coverage,
                m.label,
                m.vehicle.pose[0],
                m.vehicle.pose[1],
                m.vehicle.pose[2],
                m.goals,
                "-" if m.last_goal is None else "(%.2f, %.2f, %.2f)" % tuple(m.last_goal),
            )

    def count_claims(self, claims):
        """claims: [steps with several goals, of them steps with two within claim_radius_m]."""
        goals = [m.target_now[0] for m in self.team if m.target_now is not None and not m.target_now[2]]
        if len(goals) > 1:
            claims[0] += 1
            gaps = np.linalg.norm(np.array(goals)[:, None] - np.array(goals)[None], axis=2)
            claims[1] += int(np.any(gaps[np.triu_indices(len(goals), 1)] < self.p["claim_radius_m"]))

    def move(self, t, dt):
        """Each vehicle flies one step (in lockstep, once fbet_frontier has the results)."""
        for m in self.team:
            others = [o for o in self.team if o is not m]
            m.step(t, dt, [o.vehicle.pose[:3] for o in others], [o.vehicle.true_pose()[:3] for o in others])
            m.vehicle.pose_error.step(dt)
            m.pose_drift_max = np.maximum(m.pose_drift_max, np.abs(m.vehicle.pose_error.offset[:3]))
            if self.out.lockstep:
                m.wait_for_results(self.out.lockstep_timeout_s)

    def bubble_m(self, position):
        """Radius of the free bubble assumed around a MAV on a new map: min_range + radius +
        clearance margin, or up to the nearest box if that is nearer."""
        p = self.p
        return min(
            p["min_range_m"] + p["radius_m"] + p["clearance_margin_m"], self.world.distance(position) - 1e-3
        )

    def finish(self, times, coverage, trajectory, stop_reason, wall_s, claim_overlap):
        p, dt = self.p, 1.0 / self.p["rate_hz"]
        output_dir = os.path.abspath(os.path.expanduser(p["output_dir"]))
        os.makedirs(output_dir, exist_ok=True)
        map_file = os.path.join(output_dir, "map.bt")
        saved = False
        for k, view in enumerate(self.views):  # on board: map.bt is mav0's, map_mav1.bt mav1's, ...
            path = map_file if k == 0 else os.path.join(output_dir, "map_%s.bt" % self.team[k].name)
            try:
                ok = view.save_map(path=path, overwrite=True).success  # its own output folder
            except (rospy.ServiceException, rospy.ROSException):
                ok = False
            saved = saved or (k == 0 and ok)
        sim_time_s = times[-1] if times else 0.0
        vehicles = [m.summary(dt, sim_time_s) for m in self.team]
        for k, v in enumerate(vehicles):
            v["cloud_bytes_per_s"] = v["sent_bytes_per_s"]
            if self.on_board:  # the clouds stay on board; the scans cross the link
                v["sent_bytes_per_s"] = self.scan_bytes[k] / sim_time_s if sim_time_s > 0 else 0.0
                u = self.last_update[k]
                v["scans"] = {
                    name: getattr(u, "scans_" + name) if u is not None else 0
                    for name in ("received", "inserted", "refused", "lost", "missing")
                }
                v["scans"]["sent"] = self.scans_sent[k]
        frontiers = {rospy.resolve_name(m.frontier).lstrip("/"): m.stages_frontier for m in self.team}
        self.stage_ms["plan"] = [ms for m in self.team for ms in m.vehicle.plan_ms]
        run = {
            "world": os.path.splitext(os.path.basename(world_mod.world_path(p["world"])))[0],
            "strategy": p["strategy"],
            "interface": p["interface"],
            "times": times,
            "coverage": coverage,
            "trajectory": trajectory,
            "robots": len(self.team),
            "vehicles": vehicles,
            "goals_within_claim_radius": claim_overlap,
            "path_length_m": sum(v["path_length_m"] for v in vehicles),
            "goals": sum(v["goals"] for v in vehicles),
            "goal_switches": sum(v["goal_switches"] for v in vehicles),
            "stop_reason": stop_reason,
            "collisions": sum(v["collisions"] for v in vehicles),
            "wall_s": wall_s,
            "map_file": map_file if saved else None,
            "resolution": self.views[0].local.resolution if self.views[0].local else None,
            "map_sharing": self.p["map_sharing"],
            "map_disagreement": self.disagreement,
            "camera": "%d x %d at %.0f Hz" % (p["width"], p["height"], p["rate_hz"]),
            "stages": dict(
                {srv.strip("/"): {"insert": ms} for srv, ms in zip(self.servers, self.server_ms)},
                **frontiers,
                sim_mav=self.stage_ms,
            ),
            "peak_memory_mib": {
                n: peak_memory_mib("/" + n)
                for n in [srv.strip("/") for srv in self.servers] + list(frontiers) + ["sim_mav"]
            },
        }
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
        rospy.loginfo(
            "sim_mav: the planner keeps a cell as an obstacle once seen occupied %d time(s)%s"
            % (
                params["obstacle_sightings"],
                ", unless no occupied cell is next to it" if params["forget_detached_obstacles"] else "",
            )
        )
        if params["keep_way_in_view"]:
            rospy.loginfo("sim_mav: the MAV keeps the way it flies inside its camera's horizontal field")
        mav = SimMav(params)
    except (ValueError, OSError, rospy.ROSException) as e:
        rospy.logfatal("sim_mav: %s" % e)
        raise SystemExit(1)
    mav.run()
    rospy.signal_shutdown("run complete")
