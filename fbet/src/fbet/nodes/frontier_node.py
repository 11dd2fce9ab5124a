"""fbet_frontier: extracts frontiers from fbet_server's state changes, clusters and scores them,
and publishes the goal and what rviz shows. The ROS side only: the algorithms are in frontier,
clustering and evaluation, the goal selection in decision."""
import contextlib
import threading
import time

import diagnostic_updater
import numpy as np
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalStatus
from dynamic_reconfigure.server import Server as ReconfigureServer
from fbet.cfg import FrontierConfig
from fbet.msg import ExplorationState, FrontierStats, MapUpdate
from fbet.srv import BlacklistRegion, BlacklistRegionResponse
from geometry_msgs.msg import Point, PoseStamped
from std_msgs.msg import Bool, Header
from std_srvs.srv import Empty, EmptyResponse, Trigger, TriggerResponse
from visualization_msgs.msg import Marker, MarkerArray

from fbet.core import decision, evaluation, frontier, frontier_params, grid, paths, visibility
from fbet.nodes import conversions, diagnostics, markers, navigation, team
from fbet.nodes.map_client import MapClient, merge


def load_params(get=rospy.get_param):
    """fbet_frontier's parameters from the parameter server (frontier_params has the rules)."""
    return frontier_params.load(get, warn=rospy.logwarn)


class FrontierNode:
    def __init__(self, params):
        self.p = params
        self.lock = threading.Lock()
        self.tracker = None
        self.free_space = None  # with ~path_distance or ~visible_gain: the map inside the bounds
        self.sphere = None  # with ~visible_gain: Eq. (1)'s sphere in cells
        self.pending = None  # changes fetched but not applied yet (a later call failed)
        self.selector = decision.GoalSelector(self.p)  # the goal, the blacklist, the goal timeouts
        self.goal_pose = None  # this update's goal pose (in FrontierStats)
        self.published_goal, self.goal_published_at = None, -float("inf")  # on ~goal: cell, wall time
        self.clock = 0.0  # goal timeouts' time: map stamps, and ROS time while clouds stop
        self.latest_time = 0.0  # the newest ROS time seen, to notice time going back
        self.epoch = None  # of the server's map: a new map (reset, load, restart) voids the blacklist
        self.complete = None
        self.pose_age = float("nan")  # of the pose the last decision used, s
        self.map_seen = False  # whether the map has known cells
        self.last_update_time = 0.0  # ROS time of the last map update
        self.last_marker_time = 0.0
        self.updates, self.failure, self.last_stats = 0, None, None  # for /diagnostics
        self.goal_since = self.diagnosed_at = time.monotonic()
        self.tf_buffer = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)

        self.server = MapClient(self.p["server"])
        # Eq. (1) counts only the space to explore: the unknown beyond the bounds (behind the walls,
        # under the floor) would draw the goals to them.
        self.sphere_bounds = (
            np.zeros(0, np.float32) if self.p["bounds"] is None else self.p["bounds"].astype(np.float32)
        )
        self._advertise()
        # Navigation through actionlib (move_base's interface), besides ~goal; a goal the server
        # aborts or rejects is blacklisted.
        self.navigator = (
            navigation.Navigator(self.p["move_base_action"]) if self.p["move_base_action"] else None
        )
        self.goals_given_up = 0  # aborted, rejected or without progress: expected, so INFO lines
        # ~return_home: the robot's first pose (position, quaternion), and how the way back ended
        # through the action server (None: not ended).
        self.home, self.home_outcome = None, None
        self.paused, self.state = not self.p["autostart"], None
        self.set_state(
            ExplorationState.PAUSED if self.paused else ExplorationState.WAITING_FOR_MAP,
            "~autostart is false: waiting for ~resume" if self.paused else "started",
        )
        self.map_stamp = rospy.Time(0)  # stamp of the newest cloud in the map, on all this node publishes
        # Several vehicles: the others' goals (claims) and the regions each blacklists.
        self.team = team.Team(self.p, self.on_team_region)
        self._serve()

        self.server.wait()
        # Listening before the robot's tf comes: the first cloud and its tf come together.
        rospy.Subscriber(self.server.ns + "map_updates", MapUpdate, self.on_map_update, queue_size=1)
        self.wait_for_robot_pose(10.0)
        with self.lock:
            if self.tracker is None:  # no map update came yet
                self.update(all_known=True)
        # Between map updates too: the robot moves, and a goal it does not reach must time out.
        # reset: the timer goes on when time jumps back (a restarted simulation, a looping bag).
        rospy.Timer(rospy.Duration(self.p["idle_update_period_s"]), self.on_idle, reset=True)

    def _advertise(self):
        """The topics this node publishes."""
        self.cells_pub = rospy.Publisher("frontier_cells_vis_array", MarkerArray, queue_size=1, latch=True)
        self.goal_marker_pub = rospy.Publisher("frontier_goal_marker", Marker, queue_size=1, latch=True)
        self.goal_pub = rospy.Publisher("~goal", PoseStamped, queue_size=1, latch=True)
        self.candidates_pub = rospy.Publisher("~candidates", MarkerArray, queue_size=1, latch=True)
        self.cloud_pub = rospy.Publisher("~frontier_cells", conversions.PointCloud2, queue_size=1, latch=True)
        self.complete_pub = rospy.Publisher("~exploration_complete", Bool, queue_size=1, latch=True)
        self.stats_pub = rospy.Publisher("~stats", FrontierStats, queue_size=10)
        self.state_pub = rospy.Publisher("~state", ExplorationState, queue_size=1, latch=True)

    def _serve(self):
        """Services, dynamic_reconfigure and diagnostics; the options in force, logged."""
        rospy.Service("~blacklist", BlacklistRegion, self.on_blacklist)
        rospy.Service("~clear_blacklist", Empty, self.on_clear_blacklist)
        rospy.Service("~pause", Trigger, self.on_pause)
        rospy.Service("~resume", Trigger, self.on_resume)
        if self.p["path_distance"]:
            rospy.loginfo(
                "fbet_frontier: distances are path lengths through the known free space (%g m cells)"
                % self.p["path_resolution_m"]
            )
        if self.p["visible_gain"]:
            rospy.loginfo("fbet_frontier: Eq. (1) counts the unknown cells seen from the candidate")
        if self.p["min_gain_fraction"] > 0.0:
            rospy.loginfo(
                "fbet_frontier: frontiers whose Eq. (1) sphere is less than %g %% unknown wait while "
                "a richer one is left" % (100.0 * self.p["min_gain_fraction"])
            )
        # dynamic_reconfigure starts from the parameter server, or else from its cfg's defaults:
        # the values in force go there first (the paper's R, from the server's range, among them).
        for name in ("w1", "w2", "sphere_radius_m", "min_cluster_size"):
            rospy.set_param("~" + name, self.p[name])
        self.reconfigure = ReconfigureServer(FrontierConfig, self.on_reconfigure)
        self.diagnostics = diagnostic_updater.Updater()
        self.diagnostics.setHardwareID("fbet_frontier")
        self.diagnostics.add("Frontiers", self.diagnose)
        # Wall time: a simulated clock may stand still while the node is very much alive.
        threading.Thread(target=self.diagnose_loop, daemon=True).start()

    def wait_for_robot_pose(self, timeout_s):
        """Waits (wall time: a simulated clock may not run yet) for the robot's tf, so that the
        first goal comes with the first map; its pose is the start that ~return_home returns to."""
        deadline = time.monotonic() + timeout_s
        while not rospy.is_shutdown() and time.monotonic() < deadline:
            if self.tf_buffer.can_transform(self.p["frame_id"], self.p["robot_frame"], rospy.Time(0)):
                tf = self.tf_buffer.lookup_transform(self.p["frame_id"], self.p["robot_frame"], rospy.Time(0))
                v, q = tf.transform.translation, tf.transform.rotation
                self.home = np.array([v.x, v.y, v.z]), (q.x, q.y, q.z, q.w)
                return
            rospy.loginfo_throttle(
                5.0,
                "fbet_frontier: waiting for tf from %s to %s" % (self.p["robot_frame"], self.p["frame_id"]),
            )
            time.sleep(0.05)

    # -- callbacks ---------------------------------------------------------------------------

    def on_reconfigure(self, config, _level):
        proposed = dict(
            self.p,
            w1=config.w1,
            w2=config.w2,
            sphere_radius_m=config.sphere_radius_m,
            min_cluster_size=config.min_cluster_size,
        )
        try:
            frontier_params.check_weights(proposed)
        except ValueError as e:
            rospy.logerr("fbet_frontier: refused %s", e)
            config.w1, config.w2 = self.p["w1"], self.p["w2"]
            config.sphere_radius_m, config.min_cluster_size = (
                self.p["sphere_radius_m"],
                self.p["min_cluster_size"],
            )
            return config
        self.p = self.selector.p = proposed
        return config

    def on_team_region(self, centre, radius, retries):
        """A region another vehicle blacklisted: blacklisted here too, with its retries (at most
        this node's goal_retries: a region retried for ever would keep exploration from ending)."""
        with self.lock:
            self.selector.blacklist.add(centre, radius, min(retries, self.p["goal_retries"]))
            if self.tracker is not None:
                self.selector.drop_goal_if_blacklisted(self.tracker.resolution)

    def on_blacklist(self, req):
        try:
            with self.lock:
                s = self.selector
                # A navigator's reason makes it a goal given up, tried again as an aborted goal's
                # region is; without one (a no-go zone) it is for good.
                s.blacklist.add(
                    [req.center.x, req.center.y, req.center.z],
                    req.radius,
                    self.p["goal_retries"] if req.reason else 0,
                )
                if self.tracker is not None:
                    code = int(
                        grid.codes_of(
                            grid.keys_of([req.center.x, req.center.y, req.center.z], self.tracker.resolution)
                        )[0]
                    )
                    self.blacklist_unseen_cluster(code, req.reason)
                    s.drop_goal_if_blacklisted(self.tracker.resolution)
        except ValueError as e:
            rospy.logwarn(
                "fbet_frontier: refused to blacklist %r m around (%r, %r, %r): %s"
                % (req.radius, req.center.x, req.center.y, req.center.z, e)
            )
            return BlacklistRegionResponse(success=False, message=str(e))
        rospy.loginfo(
            "fbet_frontier: blacklisted %.2f m around (%.2f, %.2f, %.2f)",
            req.radius,
            req.center.x,
            req.center.y,
            req.center.z,
        )
        return BlacklistRegionResponse(
            success=True, message="%d regions blacklisted" % len(self.selector.blacklist)
        )

    def on_pause(self, _req):
        with self.lock:
            if self.paused:
                return TriggerResponse(success=False, message="already paused")
            self.paused = True
            self.selector.drop_goal()  # no goal while paused
            self.set_state(ExplorationState.PAUSED, "~pause called")
        return TriggerResponse(success=True, message="paused")

    def on_resume(self, _req):
        with self.lock:
            if not self.paused:
                return TriggerResponse(success=False, message="not paused")
            self.paused = False
            self.set_state(ExplorationState.EXPLORING, "~resume called")
        return TriggerResponse(success=True, message="resumed")

    def set_state(self, state, reason):
        """~state, when it changes."""
        if state != self.state:
            self.state = state
            self.state_pub.publish(
                ExplorationState(header=Header(stamp=rospy.Time.now()), state=state, reason=reason)
            )
            rospy.loginfo("fbet_frontier: %s: %s" % (_STATE_NAMES[state], reason))

    def on_clear_blacklist(self, _req):
        with self.lock:
            n = len(self.selector.blacklist)
            self.selector.blacklist.clear()
        rospy.loginfo("fbet_frontier: blacklist cleared (%d regions)" % n)
        return EmptyResponse()

    def diagnose_loop(self):
        while not rospy.is_shutdown():
            time.sleep(1.0)
            with self.lock:
                self.diagnostics.force_update()

    def diagnose(self, status):
        """/diagnostics (diagnostics.frontier_status); the failure reported is cleared."""
        status = diagnostics.frontier_status(status, self, _STATE_NAMES[self.state])
        self.failure = None
        return status

    def on_map_update(self, msg):
        with self.lock, quiet_at_shutdown():
            self.check_time()
            self.last_update_time = rospy.get_time()
            if not self.update(all_known=False):
                # This cloud still gets its answer (the decision as it was), so that a lockstep
                # partner does not wait for it.
                self.stats_pub.publish(self.stats(msg.header.stamp))

    def on_idle(self, _event):
        """Updates when no map update came for idle_update_period_s (clouds stopped)."""
        with self.lock, quiet_at_shutdown():
            self.check_time()
            if rospy.get_time() - self.last_update_time >= self.p["idle_update_period_s"]:
                self.last_update_time = rospy.get_time()
                self.update(all_known=False, idle=True)

    def check_time(self):
        """Time going back (a restarted simulation, a looping bag) voids the goal timeouts' records
        and the other vehicles' claims (heard in the time before); tf2's listener clears its own
        buffer."""
        now = rospy.get_time()
        if now < self.latest_time:
            rospy.logwarn(
                "fbet_frontier: time went back %.2f s: goal timeouts start anew" % (self.latest_time - now)
            )
            self.selector.restart_timeouts()
            self.clock = 0.0
            self.last_update_time = now
            self.team.restart()
        self.latest_time = now

    # -- one update: changes, frontiers, clusters, evaluation, publishing --------------------

    def update(self, all_known, idle=False):
        all_known = all_known or self.tracker is None  # a (re)started node rebuilds from the whole map
        t = [time.perf_counter()]
        answer = self._fetch(all_known, idle)
        if answer is None:
            return False
        states = np.frombuffer(answer.states, dtype=np.uint8)
        keys, sizes = grid.leaves_of(answer.points, answer.sizes, answer.resolution)
        codes = grid.codes_of(keys)
        self.map_seen = (self.map_seen and not answer.full) or len(codes) > 0
        t.append(time.perf_counter())
        if answer.full or self.tracker is None:
            check, new = codes, self._rebuild(answer.resolution, keys, sizes, codes, states)
        else:
            if self.pending is not None:
                codes, states = merge(self.pending, (codes, states))
            if np.any(states == frontier.UNKNOWN):
                self.pending = None
                return self.update(all_known=True, idle=idle)
            check = self.tracker.cells_to_check(codes, states)
            new = self._apply(codes, states, check)
        if new is None:
            return False
        t.append(time.perf_counter())
        candidates = self.select_goal(new, t, at_map_stamp=not idle)
        self.publish(candidates)
        t.append(time.perf_counter())
        self._publish_stats(t, codes, check, new, candidates)
        return True

    def _fetch(self, all_known, idle):
        """fbet_server's changes (or whole map), or None if the call failed. A new map (epoch)
        voids what was learnt of the old one."""
        try:
            answer = self.server.get_changes(all_known=all_known)
        except (rospy.ServiceException, rospy.ROSException) as e:
            rospy.logwarn_throttle(
                5.0, "fbet_frontier: get_changes failed, retrying at the next update: %s" % e
            )
            self.failure = "get_changes failed: %s" % e
            return None
        if self.epoch is not None and answer.epoch != self.epoch and self.selector.new_map():
            rospy.loginfo(
                "fbet_frontier: the server has a new map (reset, load or restart): blacklist cleared"
            )
        self.epoch = answer.epoch
        self.map_stamp = answer.stamp
        # Goal timeouts run on the map's stamps, which follow a simulated clock and arrive with the
        # map (deterministic in lockstep), and on ROS time when clouds stop.
        self.clock = max(self.clock, self.map_stamp.to_sec(), rospy.get_time() if idle else 0.0)
        return answer

    def _rebuild(self, resolution, keys, sizes, codes, states):
        """The frontier set (and the free space for path lengths) from a whole map; the codes of
        its frontier cells, or None if it cannot be rebuilt."""
        if self.tracker is None or self.tracker.resolution != resolution:
            self.tracker = frontier.FrontierTracker(
                resolution, self.p["bounds"], self.p["require_free_neighbor"], self.p["max_map_cells"]
            )
        self.pending = None
        try:
            new = self.tracker.rebuild(codes, states, sizes)
            if self.p["path_distance"] or self.p["visible_gain"]:
                if self.free_space is None or self.free_space.resolution != resolution:
                    self.free_space = paths.FreeSpace(
                        resolution, self.p["bounds"], self.p["path_resolution_m"], self.p["max_map_cells"]
                    )
                self.free_space.paint(keys, sizes, states, full=True)
        except ValueError as e:
            self.tracker = None  # the next update asks for the whole map again
            rospy.logerr_throttle(
                10.0,
                "fbet_frontier: cannot rebuild the frontiers: %s (~max_map_cells = %d)"
                % (e, self.p["max_map_cells"]),
            )
            self.failure = "cannot rebuild the frontiers: %s" % e
            return None
        rospy.loginfo(
            "fbet_frontier: rebuilt from %d known leaves: %d frontier cells, %d of them new",
            len(codes),
            len(self.tracker.frontiers),
            len(new),
        )
        return new

    def _apply(self, codes, states, check):
        """The changes applied to the frontier set (the neighbours of the cells to check from
        fbet_server); the new frontier cells' codes, or None if the neighbours cannot be had (the
        changes are kept for the next update)."""
        try:
            neighbor_states = self.server.neighbor_states(self.center(check))
        except (rospy.ServiceException, rospy.ROSException) as e:
            self.pending = (codes, states)
            rospy.logwarn_throttle(
                5.0, "fbet_frontier: get_neighbors failed, retrying at the next update: %s" % e
            )
            self.failure = "get_neighbors failed: %s" % e
            return None
        self.pending = None
        new = self.tracker.apply(codes, states, check, neighbor_states)
        if self.free_space is not None:
            self.free_space.paint(
                frontier.keys_from_codes(codes), np.ones(len(codes), dtype=np.int64), states, full=False
            )
        return new

    def _publish_stats(self, t, codes, check, new, candidates):
        ms = [1e3 * (b - a) for a, b in zip(t[:-1], t[1:])]
        stats = self.stats(self.map_stamp)
        stats.changed_cells, stats.checked_cells, stats.new_frontier_cells = len(codes), len(check), len(new)
        stats.candidates = len(candidates[0])
        stats.fetch_ms, stats.frontier_ms, stats.clustering_ms, stats.evaluation_ms, stats.publish_ms = ms
        self.stats_pub.publish(stats)
        self.updates, self.last_stats = self.updates + 1, stats
        rospy.logdebug(
            "fbet_frontier: %d changes, %d frontier cells, %d new; fetch %.2f, frontier %.2f, "
            "clustering %.2f, evaluation %.2f, publish %.2f ms",
            len(codes),
            len(self.tracker.frontiers),
            len(new),
            *ms
        )

    def stats(self, stamp):
        """FrontierStats with the decision as it stands (sizes and times are the caller's)."""
        stats = FrontierStats(
            header=Header(stamp=stamp, frame_id=self.p["frame_id"]),
            has_goal=self.goal_pose is not None,
            complete=bool(self.complete),
            pose_age_s=self.pose_age,
            state=self.state,
            frontier_cells=len(self.tracker.frontiers) if self.tracker else 0,
        )
        if self.goal_pose is not None:
            stats.goal = self.goal_pose.pose
        return stats

    def center(self, codes):
        return grid.centers_of(frontier.keys_from_codes(np.atleast_1d(codes)), self.tracker.resolution)

    def robot_position(self, at_map_stamp):
        """P_O: the robot's position when the newest cloud in the map was taken (its tf may still
        be on its way: a short wall-time wait while tf flows), or the latest (at_map_stamp false:
        clouds stopped). None, with a warning, if there is none or it is older than the map by
        more than max_pose_age_s."""
        frame, robot = self.p["frame_id"], self.p["robot_frame"]
        self.pose_age = float("nan")
        try:
            latest = self.tf_buffer.lookup_transform(frame, robot, rospy.Time(0))
        except tf2_ros.TransformException as e:
            rospy.logwarn_throttle(5.0, "fbet_frontier: no transform from %s to %s: %s" % (robot, frame, e))
            return None
        age = (self.map_stamp - latest.header.stamp).to_sec()
        tf = latest
        if at_map_stamp and age > 0.0:
            deadline = time.monotonic() + (0.2 if age <= self.p["max_pose_age_s"] else 0.0)
            while (
                not self.tf_buffer.can_transform(frame, robot, self.map_stamp) and time.monotonic() < deadline
            ):
                time.sleep(0.002)
            try:
                tf, age = self.tf_buffer.lookup_transform(frame, robot, self.map_stamp), 0.0
            except tf2_ros.TransformException:
                pass
        self.pose_age = max(0.0, age)
        if age > self.p["max_pose_age_s"]:
            rospy.logwarn_throttle(
                5.0,
                "fbet_frontier: the newest transform from %s to %s is %.2f s older than the "
                "map (~max_pose_age_s %.2f s): no decision until it comes"
                % (robot, frame, age, self.p["max_pose_age_s"]),
            )
            return None
        v, q = tf.transform.translation, tf.transform.rotation
        position = np.array([v.x, v.y, v.z])
        if self.home is None:
            self.home = position, (q.x, q.y, q.z, q.w)
        return position

    def select_goal(self, new, t, at_map_stamp):
        """This update's decision (the decision module's); appends the clustering and evaluation
        end times to t. Returns (candidate codes, their scores) for display."""
        if self.paused:
            t += [time.perf_counter()] * 2
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        self.take_navigation_results()
        position = self.robot_position(at_map_stamp)
        if position is None:
            t += [time.perf_counter()] * 2
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        d = self.selector.decide(
            self.tracker.frontiers,
            new,
            self.tracker.resolution,
            position,
            self.clock,
            self.sphere_gain,
            self.map_seen,
            self.team.others(),
            None
            if not self.p["path_distance"]
            else lambda points: self.free_space.distances(position, points),
        )
        if d.blacklisted is not None:
            # Expected while exploring (a goal behind an obstacle): INFO, counted in /diagnostics.
            self.goals_given_up += 1
            rospy.loginfo(
                "fbet_frontier: no progress towards (%.2f, %.2f, %.2f) for %.0f s: blacklisted"
                % (tuple(d.blacklisted[0]) + (self.p["goal_timeout_s"],))
            )
            self.team.share_blacklisted(*d.blacklisted)
        if d.complete is not None:
            self.set_complete(d.complete, len(self.tracker.frontiers))
        self.set_state(*self.exploration_state(d, position))
        t += [t[-1] + d.clustering_s, t[-1] + d.clustering_s + d.evaluation_s]
        return d.candidates, d.scores

    def exploration_state(self, d, position):
        """(state, reason) after a decision on a map with known cells (decision.exploration_state)."""
        if not d.complete:
            self.home_outcome = None
        distance = None if self.home is None else float(np.linalg.norm(position - self.home[0]))
        name, reason = decision.exploration_state(
            d.complete,
            d.reason,
            self.p["return_home"],
            self.home_outcome,
            distance,
            self.p["home_tolerance_m"],
        )
        return _STATES[name], reason

    def take_navigation_results(self):
        """Goals the action server aborted or rejected are blacklisted (blacklist_radius_m), as
        explore_lite does; successes are counted. The way home ends with its result."""
        for code, centre, state, text in self.navigator.results() if self.navigator else ():
            if code == HOME:
                if state == GoalStatus.SUCCEEDED:
                    self.navigator.succeeded += 1
                    self.home_outcome = "back at the start (%s)" % self.p["move_base_action"]
                elif state in (GoalStatus.ABORTED, GoalStatus.REJECTED):
                    self.home_outcome = "could not return to the start: %s" % (text or "no reason given")
                    rospy.logerr("fbet_frontier: %s %s" % (self.p["move_base_action"], self.home_outcome))
            elif state == GoalStatus.SUCCEEDED:
                self.navigator.succeeded += 1
            elif state in (GoalStatus.ABORTED, GoalStatus.REJECTED):
                self.goals_given_up += 1
                rospy.loginfo(
                    "fbet_frontier: %s %s the goal (%.2f, %.2f, %.2f): %s; blacklisting %.2f m around it"
                    % (
                        self.p["move_base_action"],
                        "aborted" if state == GoalStatus.ABORTED else "rejected",
                        centre[0],
                        centre[1],
                        centre[2],
                        text or "no reason given",
                        self.p["blacklist_radius_m"],
                    )
                )
                retries = self.selector.blacklist.add(
                    centre, self.p["blacklist_radius_m"], self.p["goal_retries"]
                )
                self.team.share_blacklisted(centre, self.p["blacklist_radius_m"], retries)
                if self.tracker is not None:
                    self.blacklist_unseen_cluster(code, text)
                self.selector.drop_goal(code)

    def blacklist_unseen_cluster(self, code, reason):
        """With ~cannot_see_cluster_radius_m, a goal given up because the camera cannot see it (on
        either interface) blacklists its frontier cluster within that distance too."""
        if not (reason or "").startswith("cannot see") or self.p["cannot_see_cluster_radius_m"] <= 0.0:
            return
        regions = self.selector.blacklist_cluster(
            self.tracker.frontiers, code, self.tracker.resolution, self.p["cannot_see_cluster_radius_m"]
        )
        for region in regions:
            self.team.share_blacklisted(*region)
        rospy.loginfo(
            "fbet_frontier: and %d regions over its frontier cluster within %.2f m"
            % (len(regions), self.p["cannot_see_cluster_radius_m"])
        )

    def navigate(self, goal, pose):
        """The goal to the action server (None: cancel), when there is one."""
        if self.navigator is not None:
            centre = None if goal is None else self.home[0] if goal == HOME else self.center(goal)[0]
            self.navigator.navigate(goal, pose, centre)

    def sphere_gain(self, cands):
        """(unknown, total) cell counts of the spheres of Eq. (1) around the candidates, from
        fbet_server (with ~visible_gain, of the map kept here: only unknown cells seen from the
        candidate); None if they cannot be had."""
        if self.p["visible_gain"]:
            radius = self.p["sphere_radius_m"] / self.free_space.resolution
            try:
                if self.sphere is None or self.sphere[0] != radius:
                    self.sphere = radius, visibility.Sphere(radius)
            except ValueError as e:
                rospy.logerr_throttle(
                    10.0,
                    "fbet_frontier: ~visible_gain: %s (~sphere_radius_m %g m)"
                    % (e, self.p["sphere_radius_m"]),
                )
                return None
            keys = frontier.keys_from_codes(np.asarray(cands, dtype=np.int64)) - self.free_space.lo
            return visibility.visible_counts(
                self.free_space.cells, self.free_space.inside, keys, self.sphere[1]
            )
        try:
            return self.server.sphere_counts(
                self.center(cands), self.p["sphere_radius_m"], self.sphere_bounds
            )
        except (rospy.ServiceException, rospy.ROSException) as e:
            rospy.logwarn_throttle(5.0, "fbet_frontier: get_sphere_stats failed: %s" % e)
            return None

    def set_complete(self, complete, remaining):
        if complete != self.complete:
            self.complete = complete
            self.complete_pub.publish(Bool(complete))
            if complete:
                rospy.loginfo(
                    "fbet_frontier: exploration complete (%d frontier cells left, all blacklisted or next "
                    "to the robot)" % remaining
                    if remaining
                    else "fbet_frontier: exploration complete: no frontier left"
                )

    # -- publishing --------------------------------------------------------------------------

    def publish(self, candidates):
        header = Header(stamp=self.map_stamp, frame_id=self.p["frame_id"])
        res = self.tracker.resolution
        now = time.monotonic()
        # Whole-set outputs are built only for listeners, and markers at most at marker_rate_hz: at
        # 10^5 frontier cells they cost more than the update itself.
        send_cloud = self.cloud_pub.get_num_connections() > 0
        send_markers = now - self.last_marker_time >= 1.0 / self.p["marker_rate_hz"]
        if send_markers:
            self.last_marker_time = now
        send_cells = send_markers and self.cells_pub.get_num_connections() > 0
        if send_cloud or send_cells:
            centers = self.center(self.tracker.codes()) if self.tracker.frontiers else np.zeros((0, 3))
            if send_cloud:
                self.cloud_pub.publish(conversions.xyz_to_cloud(centers, header))
            if send_cells:
                self.cells_pub.publish(markers.frontier_cells(header, centers, res))
        if send_markers and self.candidates_pub.get_num_connections():
            self.candidates_pub.publish(
                markers.candidates(
                    header,
                    self.center(candidates[0]) if len(candidates[0]) else np.zeros((0, 3)),
                    candidates[1],
                    res,
                )
            )
        self.goal_pose = None
        goal = HOME if self.state == ExplorationState.RETURNING else self.selector.goal
        self.team.share_goal(None if goal is None or goal == HOME or self.paused else self.center(goal)[0])
        if goal is None:
            self.navigate(None, None)
            if self.published_goal is not None:
                self.goal_marker_pub.publish(markers.no_goal(header))
                self.published_goal = None
            return
        if goal == HOME:
            c, q = self.home
        else:
            c = self.center(goal)[0]
            q = conversions.yaw_quaternion(
                evaluation.facing_yaw(self.tracker.frontiers.get(goal, 0), frontier.OFFSETS)
            )
        pose = PoseStamped(header=header)
        pose.pose.position = Point(*c)
        pose.pose.orientation.x, pose.pose.orientation.y, pose.pose.orientation.z, pose.pose.orientation.w = q
        self.goal_pose = pose
        self.navigate(goal, pose)
        # ~goal when the goal changes, and now and then for a consumer that missed it; not at
        # every update, which would make a planner re-plan at the cloud rate.
        if goal == self.published_goal and now - self.goal_published_at < self.p["goal_republish_period_s"]:
            return
        self.goal_pub.publish(pose)
        if goal != self.published_goal:
            self.goal_since = now
        self.published_goal, self.goal_published_at = goal, now
        self.goal_marker_pub.publish(markers.goal(header, pose.pose, res))


_STATES = {
    "exploring": ExplorationState.EXPLORING,
    "complete": ExplorationState.COMPLETE,
    "returning": ExplorationState.RETURNING,
}
_STATE_NAMES = {
    ExplorationState.WAITING_FOR_MAP: "waiting for the map",
    ExplorationState.EXPLORING: "exploring",
    ExplorationState.PAUSED: "paused",
    ExplorationState.RETURNING: "returning to the start",
    ExplorationState.COMPLETE: "exploration complete",
}
HOME = "home"  # the goal while returning to the start, beside the frontier cells' codes


@contextlib.contextmanager
def quiet_at_shutdown():
    """An update that races the node's shutdown fails to publish: nothing is lost then, so no
    traceback either."""
    try:
        yield
    except rospy.ROSException:
        # rospy closes the topics in its shutdown hooks, before is_shutdown() turns true.
        if not (rospy.is_shutdown() or rospy.core.is_shutdown_requested()):
            raise


def main():
    rospy.init_node("fbet_frontier")
    try:
        params = load_params()
    except (ValueError, TypeError) as e:
        rospy.logfatal("fbet_frontier: invalid parameter %s" % e)
        raise SystemExit(1)
    FrontierNode(params)
    rospy.spin()
