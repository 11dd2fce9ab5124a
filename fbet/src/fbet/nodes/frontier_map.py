"""fbet_frontier's copy of what it needs of fbet_server's map: the frontier set kept from the
server's state changes, and the free space that path lengths and ~visible_gain use. The ROS side
(service calls, their failures); the algorithms are core.frontier, core.paths and core.visibility."""
import time

import numpy as np
import rospy

from fbet.core import frontier, grid, paths, visibility
from fbet.nodes.map_client import MapClient, merge


class FrontierMap:
    def __init__(self, params):
        self.p = params  # the node's FrontierParams (replaced on reconfigure)
        self.server = MapClient(params.server)
        self.tracker = None
        self.free_space = None  # with ~path_distance or ~visible_gain: the map inside the bounds
        self.sphere = None  # with ~visible_gain: Eq. (1)'s sphere in cells
        self.pending = None  # changes fetched but not applied yet (a later call failed)
        self.epoch = None  # of the server's map: a new map (reset, load, restart)
        self.stamp = rospy.Time(0)  # of the newest cloud in the map
        self.clock = 0.0  # goal timeouts' time: map stamps, and ROS time while clouds stop
        self.seen = False  # whether the map has known cells
        self.failure = None  # the last failure, for /diagnostics (which clears it)
        # Eq. (1) counts only the space to explore: the unknown beyond the bounds (behind the walls,
        # under the floor) would draw the goals to them.
        self.sphere_bounds = (
            np.zeros(0, np.float32) if params.bounds is None else np.array(params.bounds, np.float32)
        )

    @property
    def resolution(self):
        return self.tracker.resolution

    def center(self, codes):
        return grid.centers_of(frontier.keys_from_codes(np.atleast_1d(codes)), self.tracker.resolution)

    def update(self, all_known, idle, on_new_map, t):
        """Brings the frontier set up to date with the server: its changes, or the whole map
        (all_known, or a change to unknown: a region cleared). Returns (changed codes, codes
        checked, new frontier codes), or None if a call failed (retried at the next update).
        on_new_map() is called when the server's map is a new one; t gets the fetch's end time
        (perf_counter) as its second element."""
        all_known = all_known or self.tracker is None  # a (re)started node rebuilds from the whole map
        answer = self._fetch(all_known, idle, on_new_map)
        if answer is None:
            return None
        states = np.frombuffer(answer.states, dtype=np.uint8)
        keys, sizes = grid.leaves_of(answer.points, answer.sizes, answer.resolution)
        codes = grid.codes_of(keys)
        t[1:] = [time.perf_counter()]
        self.seen = (self.seen and not answer.full) or len(codes) > 0
        if answer.full or self.tracker is None:
            check, new = codes, self._rebuild(answer.resolution, keys, sizes, codes, states)
        else:
            if self.pending is not None:
                codes, states = merge(self.pending, (codes, states))
            if np.any(states == frontier.UNKNOWN):
                self.pending = None
                return self.update(True, idle, on_new_map, t)
            check = self.tracker.cells_to_check(codes, states)
            new = self._apply(codes, states, check)
        return None if new is None else (codes, check, new)

    def _fetch(self, all_known, idle, on_new_map):
        try:
            answer = self.server.get_changes(all_known=all_known)
        except (rospy.ServiceException, rospy.ROSException) as e:
            rospy.logwarn_throttle(
                5.0, "fbet_frontier: get_changes failed, retrying at the next update: %s" % e
            )
            self.failure = "get_changes failed: %s" % e
            return None
        if self.epoch is not None and answer.epoch != self.epoch:
            on_new_map()
        self.epoch = answer.epoch
        self.stamp = answer.stamp
        # Goal timeouts run on the map's stamps, which follow a simulated clock and arrive with the
        # map (deterministic in lockstep), and on ROS time when clouds stop.
        self.clock = max(self.clock, self.stamp.to_sec(), rospy.get_time() if idle else 0.0)
        return answer

    def _rebuild(self, resolution, keys, sizes, codes, states):
        """The frontier set (and the free space) from a whole map; the codes of its frontier
        cells, or None if it cannot be rebuilt."""
        p = self.p
        if self.tracker is None or self.tracker.resolution != resolution:
            self.tracker = frontier.FrontierTracker(resolution, p.bounds_array(), p.require_free_neighbor)
        self.pending = None
        try:
            new = self.tracker.rebuild(codes, states, sizes)
            if p.path_distance or p.visible_gain:
                if self.free_space is None or self.free_space.resolution != resolution:
                    self.free_space = paths.FreeSpace(resolution, p.bounds_array(), p.path_resolution_m)
                self.free_space.paint(keys, sizes, states, full=True)
        except ValueError as e:
            self.tracker = None  # the next update asks for the whole map again
            rospy.logerr_throttle(
                10.0,
                "fbet_frontier: cannot rebuild the frontiers: %s" % e,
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

    def sphere_gain(self, cands):
        """(unknown, total) cell counts of the spheres of Eq. (1) around the candidates, from
        fbet_server (with ~visible_gain, of the map kept here: only unknown cells seen from the
        candidate); None if they cannot be had."""
        p = self.p
        if p.visible_gain:
            radius = p.sphere_radius_m / self.free_space.resolution
            try:
                if self.sphere is None or self.sphere[0] != radius:
                    self.sphere = radius, visibility.Sphere(radius)
            except ValueError as e:
                rospy.logerr_throttle(
                    10.0, "fbet_frontier: ~visible_gain: %s (~sphere_radius_m %g m)" % (e, p.sphere_radius_m)
                )
                return None
            keys = frontier.keys_from_codes(np.asarray(cands, dtype=np.int64)) - self.free_space.lo
            return visibility.visible_counts(
                self.free_space.states_at, self.free_space.inside, keys, self.sphere[1]
            )
        try:
            return self.server.sphere_counts(self.center(cands), p.sphere_radius_m, self.sphere_bounds)
        except (rospy.ServiceException, rospy.ROSException) as e:
            rospy.logwarn_throttle(5.0, "fbet_frontier: get_sphere_stats failed: %s" % e)
            return None

    def distances(self, position):
        """Path lengths from position (~path_distance), or None for straight lines."""
        if not self.p.path_distance:
            return None
        return lambda points: self.free_space.distances(position, points)
