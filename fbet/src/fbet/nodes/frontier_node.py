"""fbet_frontier: extracts frontiers from fbet_server's state changes, clusters and scores them,
and publishes the goal and what rviz shows. The ROS side only: the algorithms are in frontier,
clustering and evaluation, the goal selection in decision."""
import contextlib
import threading
import time

import diagnostic_updater
import numpy as np
import rospy
from actionlib_msgs.msg import GoalStatus
from dynamic_reconfigure.server import Server as ReconfigureServer
from fbet.cfg import FrontierConfig
from fbet.msg import ExplorationState, FrontierStats, MapUpdate
from fbet.srv import BlacklistRegion, BlacklistRegionResponse
from std_msgs.msg import Bool, Header
from std_srvs.srv import Empty, EmptyResponse, Trigger, TriggerResponse

from fbet.core import decision, evaluation, frontier, frontier_params
from fbet.nodes import conversions, diagnostics, frontier_map, frontier_outputs, navigation, robot_pose, team


def load_params(get=rospy.get_param):
    """fbet_frontier's parameters from the parameter server (frontier_params has the rules)."""
    return frontier_params.load(get, warn=rospy.logwarn)


class FrontierNode:
    def __init__(self, params):
        self.p = params
        self.lock = threading.Lock()
        self.map = frontier_map.FrontierMap(params)
        self.selector = decision.GoalSelector(params)  # the goal, the blacklist, the goal timeouts
        self.home = decision.ReturnHome(params.return_home, params.home_tolerance_m)
        self.pose = robot_pose.RobotPose(params.frame_id, params.robot_frame, params.max_pose_age_s)
        self.goal_pose = None  # this update's goal pose (in FrontierStats)
        self.latest_time = 0.0  # the newest ROS time seen, to notice time going back
        self.complete = None
        self.last_update_time = 0.0  # ROS time of the last map update
        self.updates, self.last_stats = 0, None  # for /diagnostics
        self.diagnosed_at = time.monotonic()
        self._advertise()
        # Navigation through actionlib (move_base's interface), besides ~goal; a goal the server
        # aborts or rejects is blacklisted.
        self.navigator = navigation.Navigator(params.move_base_action) if params.move_base_action else None
        self.goals_given_up = 0  # aborted, rejected or without progress: expected, so INFO lines
        self.paused, self.state = not params.autostart, None
        self.set_state(
            ExplorationState.PAUSED if self.paused else ExplorationState.WAITING_FOR_MAP,
            "~autostart is false: waiting for ~resume" if self.paused else "started",
        )
        # Several vehicles: the others' goals (claims) and the regions each blacklists.
        self.team = team.Team(params, self.on_team_region)
        self._serve()

        self.map.server.wait()
        # Listening before the robot's tf comes: the first cloud and its tf come together.
        rospy.Subscriber(self.map.server.ns + "map_updates", MapUpdate, self.on_map_update, queue_size=1)
        # The first goal comes with the first map; the first pose is the start ~return_home returns to.
        pose = self.pose.wait(10.0)
        if pose is not None:
            self.home.saw(pose)
        with self.lock:
            if self.map.tracker is None:  # no map update came yet
                self.update(all_known=True)
        # Between map updates too: the robot moves, and a goal it does not reach must time out.
        # reset: the timer goes on when time jumps back (a restarted simulation, a looping bag).
        rospy.Timer(rospy.Duration(params.idle_update_period_s), self.on_idle, reset=True)

    @property
    def tracker(self):
        return self.map.tracker

    @property
    def pose_age(self):
        return self.pose.age

    def _advertise(self):
        """The topics this node publishes."""
        self.outputs = frontier_outputs.FrontierOutputs()  # the goal and the frontier sets
        self.complete_pub = rospy.Publisher("~exploration_complete", Bool, queue_size=1, latch=True)
        self.stats_pub = rospy.Publisher("~stats", FrontierStats, queue_size=10)
        self.state_pub = rospy.Publisher("~state", ExplorationState, queue_size=1, latch=True)

    def _serve(self):
        """Services, dynamic_reconfigure and diagnostics; the options in force, logged."""
        rospy.Service("~blacklist", BlacklistRegion, self.on_blacklist)
        rospy.Service("~clear_blacklist", Empty, self.on_clear_blacklist)
        rospy.Service("~pause", Trigger, self.on_pause)
        rospy.Service("~resume", Trigger, self.on_resume)
        for line in frontier_params.options_in_force(self.p):
            rospy.loginfo("fbet_frontier: " + line)
        # dynamic_reconfigure starts from the parameter server, or else from its cfg's defaults:
        # the values in force go there first (the paper's R, from the server's range, among them).
        for name in ("w1", "w2", "sphere_radius_m", "min_cluster_size"):
            rospy.set_param("~" + name, getattr(self.p, name))
        self.reconfigure = ReconfigureServer(FrontierConfig, self.on_reconfigure)
        self.diagnostics = diagnostic_updater.Updater()
        self.diagnostics.setHardwareID("fbet_frontier")
        self.diagnostics.add("Frontiers", self.diagnose)
        # Wall time: a simulated clock may stand still while the node is very much alive.
        threading.Thread(target=self.diagnose_loop, daemon=True).start()

    # -- callbacks ---------------------------------------------------------------------------

    def on_reconfigure(self, config, _level):
        try:
            proposed = self.p.replace(
                w1=config.w1,
                w2=config.w2,
                sphere_radius_m=config.sphere_radius_m,
                min_cluster_size=config.min_cluster_size,
            )
        except ValueError as e:
            rospy.logerr("fbet_frontier: refused %s", e)
            config.w1, config.w2 = self.p.w1, self.p.w2
            config.sphere_radius_m, config.min_cluster_size = self.p.sphere_radius_m, self.p.min_cluster_size
            return config
        self.p = self.selector.p = self.map.p = proposed
        return config

    def on_team_region(self, centre, radius, retries):
        """A region another vehicle blacklisted: blacklisted here too, with its retries (at most
        this node's goal_retries: a region retried for ever would keep exploration from ending)."""
        with self.lock:
            self.selector.blacklist.add(centre, radius, min(retries, self.p.goal_retries))
            if self.tracker is not None:
                self.selector.drop_goal_if_blacklisted(self.map.resolution)

    def on_blacklist(self, req):
        centre = [req.center.x, req.center.y, req.center.z]
        try:
            with self.lock:
                tracked = self.tracker is not None
                regions = self.selector.blacklist_region(
                    centre,
                    req.radius,
                    req.reason,
                    self.tracker.frontiers if tracked else None,
                    self.map.resolution if tracked else None,
                )
                self.share_cluster(regions)
        except ValueError as e:
            rospy.logwarn(
                "fbet_frontier: refused to blacklist %r m around (%r, %r, %r): %s"
                % ((req.radius,) + tuple(centre) + (e,))
            )
            return BlacklistRegionResponse(success=False, message=str(e))
        rospy.loginfo("fbet_frontier: blacklisted %.2f m around (%.2f, %.2f, %.2f)", req.radius, *centre)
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
        self.map.failure = None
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
            if rospy.get_time() - self.last_update_time >= self.p.idle_update_period_s:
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
            self.map.clock = 0.0
            self.last_update_time = now
            self.team.restart()
        self.latest_time = now

    # -- one update: changes, frontiers, clusters, evaluation, publishing --------------------

    def update(self, all_known, idle=False):
        t = [time.perf_counter()]
        changes = self.map.update(all_known, idle, self.on_new_map, t)
        if changes is None:
            return False
        t.append(time.perf_counter())
        candidates = self.select_goal(changes[2], t, at_map_stamp=not idle)
        self.publish(candidates)
        t.append(time.perf_counter())
        self._publish_stats(t, *changes, candidates)
        return True

    def on_new_map(self):
        """The server has a new map (reset, load, restart): what was learnt of the old one goes."""
        if self.selector.new_map():
            rospy.loginfo(
                "fbet_frontier: the server has a new map (reset, load or restart): blacklist cleared"
            )

    def _publish_stats(self, t, codes, check, new, candidates):
        stats = diagnostics.frontier_stats(self, self.map.stamp, t, codes, check, new, candidates)
        self.stats_pub.publish(stats)
        self.updates, self.last_stats = self.updates + 1, stats

    def stats(self, stamp):
        """FrontierStats with the decision as it stands (sizes and times are the caller's)."""
        return diagnostics.frontier_stats(self, stamp)

    def center(self, codes):
        return self.map.center(codes)

    def select_goal(self, new, t, at_map_stamp):
        """This update's decision (the decision module's); appends the clustering and evaluation
        end times to t. Returns (candidate codes, their scores) for display."""
        if self.paused:
            t += [time.perf_counter()] * 2
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        self.take_navigation_results()
        pose = self.pose.at(self.map.stamp, at_map_stamp)
        if pose is None:
            t += [time.perf_counter()] * 2
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        position = pose[0]
        self.home.saw(pose)
        d = self.selector.decide(
            self.tracker.frontiers,
            new,
            self.map.resolution,
            position,
            self.map.clock,
            self.map.sphere_gain,
            self.map.seen,
            self.team.others(),
            self.map.distances(position),
        )
        if d.blacklisted is not None:
            # Expected while exploring (a goal behind an obstacle): INFO, counted in /diagnostics.
            self.goals_given_up += 1
            rospy.loginfo(
                "fbet_frontier: no progress towards (%.2f, %.2f, %.2f) for %.0f s: blacklisted"
                % (tuple(d.blacklisted[0]) + (self.p.goal_timeout_s,))
            )
            self.team.share_blacklisted(*d.blacklisted)
        if d.complete is not None:
            self.set_complete(d.complete, len(self.tracker.frontiers))
        name, reason = self.home.state(d.complete, d.reason, position)
        self.set_state(_STATES[name], reason)
        t += [t[-1] + d.clustering_s, t[-1] + d.clustering_s + d.evaluation_s]
        return d.candidates, d.scores

    def take_navigation_results(self):
        """Goals the action server aborted or rejected are given up (the decision layer's
        give_up), as explore_lite does; successes are counted. The way home ends with its result."""
        action = self.p.move_base_action
        for code, centre, state, text in self.navigator.results() if self.navigator else ():
            failed = state in (GoalStatus.ABORTED, GoalStatus.REJECTED)
            if state == GoalStatus.SUCCEEDED:
                self.navigator.succeeded += 1
                if code == HOME:
                    self.home.outcome = "back at the start (%s)" % action
            elif failed and code == HOME:
                self.home.outcome = "could not return to the start: %s" % (text or "no reason given")
                rospy.logerr("fbet_frontier: %s %s" % (action, self.home.outcome))
            elif failed:
                self.goals_given_up += 1
                rospy.loginfo(
                    "fbet_frontier: %s %s the goal (%.2f, %.2f, %.2f): %s; blacklisting %.2f m around it"
                    % (
                        (action, "aborted" if state == GoalStatus.ABORTED else "rejected")
                        + tuple(centre)
                        + (text or "no reason given", self.p.blacklist_radius_m)
                    )
                )
                tracked = self.tracker is not None
                regions = self.selector.give_up(
                    self.tracker.frontiers if tracked else None,
                    code,
                    centre,
                    self.map.resolution if tracked else None,
                    text,
                )
                self.team.share_blacklisted(*regions[0])
                self.share_cluster(regions[1:])

    def share_cluster(self, regions):
        """Regions blacklisted over a frontier cluster the camera could not see, to the team."""
        for region in regions:
            self.team.share_blacklisted(*region)
        if regions:
            rospy.loginfo(
                "fbet_frontier: and %d regions over its frontier cluster within %.2f m"
                % (len(regions), self.p.cannot_see_cluster_radius_m)
            )

    def navigate(self, goal, pose):
        """The goal to the action server (None: cancel), when there is one."""
        if self.navigator is not None:
            centre = None if goal is None else self.home.start[0] if goal == HOME else self.center(goal)[0]
            self.navigator.navigate(goal, pose, centre)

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
        header = Header(stamp=self.map.stamp, frame_id=self.p.frame_id)
        res = self.map.resolution
        tracked = self.tracker.frontiers
        self.outputs.frontier_sets(
            header,
            lambda: self.center(self.tracker.codes()) if tracked else frontier_outputs.no_points(),
            self.center(candidates[0]) if len(candidates[0]) else frontier_outputs.no_points(),
            candidates[1],
            res,
            self.p.marker_rate_hz,
        )
        goal = HOME if self.state == ExplorationState.RETURNING else self.selector.goal
        self.team.share_goal(None if goal is None or goal == HOME or self.paused else self.center(goal)[0])
        if goal is None:
            self.goal_pose = None
        elif goal == HOME:
            self.goal_pose = frontier_outputs.pose_of(header, *self.home.start)
        else:
            q = conversions.yaw_quaternion(evaluation.facing_yaw(tracked.get(goal, 0), frontier.OFFSETS))
            self.goal_pose = frontier_outputs.pose_of(header, self.center(goal)[0], q)
        self.navigate(goal, self.goal_pose)
        self.outputs.goal(header, goal, self.goal_pose, res, self.p.goal_republish_period_s)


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
