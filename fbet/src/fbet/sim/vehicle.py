"""The simulated MAV's flight, without ROS: a holonomic vehicle with yaw that plans through the
space its map knows to be free and flies one time step at a time towards a view of a frontier
goal, or to a goal pose itself. It flies by its pose estimate (pose); a PoseError says where it
truly is, which is where it collides."""
import collections
import math
import time

import numpy as np

from fbet.sim.pose_error import PoseError

# moved: distance flown (m); replanned: a new path was planned (path); arrived: at the goal pose
# itself; failures: why the goal failed, if it did (no path, cannot see it, a collision);
# collided: the step was refused for a collision: with "a box" or "another vehicle" ("" if none);
# waited: held back, another vehicle in the way.
Step = collections.namedtuple("Step", "moved replanned arrived failures collided waited")
LOOKAHEAD_M = 1.0  # how far along its path a vehicle looks for others in the way and for obstacles newly seen


def wrap(angle):
    """angle in (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


class Vehicle:
    """p: max_speed, yaw_rate, radius, hfov_deg, vfov_deg, view_min_m, view_max_m, view_dwell_s,
    replan_distance_m, goal_tolerance_m, keep_way_in_view (as sim_mav's parameters)."""

    def __init__(self, world, p, pose_error=None, start=None):
        self.world, self.p = world, p
        self.pose = np.array(
            world.start if start is None else start, dtype=float
        )  # the estimate: x, y, z, yaw
        self.pose_error = pose_error if pose_error is not None else PoseError()
        self.planner = None  # set once the map's resolution is known
        self.path, self.planned_goal, self.arrived = None, None, None  # planned_goal: (position, to_point)
        self.path_clearance = None  # per waypoint, the map clearance (m) it must keep
        self.plan_ms = []

    def true_pose(self):
        return self.pose_error.true_pose(self.pose)

    def hold(self, dt):
        """Holds position, turning in place to look around."""
        self.path = None
        self.pose[3] += self.p["yaw_rate_radps"] * dt

    def plan(self, goal, to_point):
        start = time.perf_counter()
        if to_point:
            path = self.planner.plan_to(self.pose[:3], goal, self.p["goal_tolerance_m"])
        else:
            # A view of the goal within the camera's depth range and (with a margin) its vertical field.
            path = self.planner.plan(
                self.pose[:3],
                goal,
                self.p["view_min_m"],
                self.p["view_max_m"],
                math.radians(self.p["vfov_deg"]) / 2.0 * 0.8,
                self.p["goal_tolerance_m"],
            )
        self.plan_ms.append(1e3 * (time.perf_counter() - start))
        return path

    def ahead(self, position=None):
        """The MAV's position (or position) and the waypoints of the path's next LOOKAHEAD_M."""
        points = np.vstack([self.pose[:3] if position is None else position, self.path])
        along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        return points[along <= LOOKAHEAD_M]

    def way_yaw(self, position):
        """The yaw from position to the end of the path's next LOOKAHEAD_M (or its next waypoint,
        if farther); None if that leads no farther than the MAV's radius."""
        if not len(self.path):
            return None
        on = self.ahead(position)
        way = (on[-1] if len(on) > 1 else self.path[0]) - position
        return math.atan2(way[1], way[0]) if np.hypot(way[0], way[1]) > self.p["radius_m"] else None

    def keep_path(self, path):
        """Takes a new path (the first waypoint, the centre of the MAV's own cell, dropped) and the
        clearance each waypoint must keep: the planner's radius, or, on the way out of a place
        where the map shows the MAV nearer an obstacle than that, the clearance it had."""
        self.path = path[1:] if len(path) > 1 else path
        self.path_clearance = np.full(len(self.path), self.planner.radius)
        near = (
            np.linalg.norm(self.path - self.pose[:3], axis=1)
            <= self.planner.radius + 2.0 * self.planner.resolution
        )
        if near.any():
            self.path_clearance[near] = np.minimum(
                self.planner.map_clearance_at(self.path[near]), self.planner.radius
            )

    def path_blocked(self):
        """Whether the map has come to show an obstacle nearer a waypoint of the path's next
        LOOKAHEAD_M than the clearance it was planned with (a shelf's edge seen only on the way)."""
        ahead = self.ahead()[1:]
        return bool(len(ahead)) and bool(
            np.any(self.planner.map_clearance_at(ahead) < self.path_clearance[: len(ahead)] - 1e-9)
        )

    def in_the_way(self, others):
        """Whether another vehicle is within the planner's keep-out of the path's next LOOKAHEAD_M."""
        if self.path is None or not len(others):
            return False
        ahead = self.ahead()
        # Sampled at a tenth of the keep-out (waypoints can be far apart), from the first step on.
        samples = [
            q
            for a, b in zip(ahead[:-1], ahead[1:])
            for q in np.linspace(
                a, b, max(2, int(np.ceil(np.linalg.norm(b - a) / (0.1 * self.planner.keep_out_m + 1e-9))))
            )[1:]
        ]
        return self.planner.blocked_by_others(np.array(samples).reshape(-1, 3))

    def fly(self, target, t, dt, others=(), others_true=()):
        """One time step towards target (position, yaw, to_point): a view of the goal, or the goal
        itself with to_point, around the other vehicles at others (their estimated positions, N x 3):
        when one is in the way, a path around it, or if there is none but one through it, waiting
        for it to go. others_true: where they truly are, which is where they collide (closer than
        two radii). Returns a Step."""
        p = self.p
        goal, goal_yaw, to_point = target
        replanned, failures = False, []
        self.planner.set_others(others, self.pose[:3])
        if (
            self.path is None
            or self.planned_goal[1] != to_point
            or np.linalg.norm(goal - self.planned_goal[0]) > p["replan_distance_m"]
            or self.in_the_way(others)
            or self.path_blocked()
        ):
            self.arrived = None
            self.path = self.plan(goal, to_point)
            self.planned_goal = goal, to_point
            if self.path is None and len(self.planner.others):
                self.planner.set_others(())
                if self.plan(goal, to_point) is not None:
                    return Step(0.0, False, False, [], "", True)
            if self.path is None:
                return Step(
                    0.0,
                    False,
                    False,
                    ["no path to the start at" if to_point else "no path to a view of"],
                    "",
                    False,
                )
            self.keep_path(self.path)
            replanned = True
        # With keep_way_in_view the way on stays inside the camera's horizontal field, so that a
        # face the map holds where an older pose estimate put it is seen again before it is
        # reached: the MAV turns before it flies a way outside the field, and turns (on the way)
        # no further than keeps the way inside it with a margin.
        keep = math.radians(p["hfov_deg"]) / 2.0 * 0.8
        way_yaw = self.way_yaw(self.pose[:3]) if p["keep_way_in_view"] else None
        turn_first = (
            way_yaw is not None and abs(wrap(way_yaw - self.pose[3])) > math.radians(p["hfov_deg"]) / 2.0
        )
        budget, position = 0.0 if turn_first else p["max_speed_mps"] * dt, self.pose[:3].copy()
        while budget > 1e-9 and len(self.path):
            step = self.path[0] - position
            d = float(np.linalg.norm(step))
            if d <= budget:
                position, budget = self.path[0].copy(), budget - d
                self.path, self.path_clearance = self.path[1:], self.path_clearance[1:]
            else:
                position, budget = position + step * (budget / d), 0.0
        # Face the way it flies (the camera sees where it goes), then the yaw it must end with (the
        # goal from the path's end, or the goal's yaw), turning to it as soon as the rest of the
        # path takes no longer than the turn: a turn left for the end is time standing still.
        heading = position - self.pose[:3]
        end = self.path[-1] if len(self.path) else position
        end_yaw = goal_yaw if to_point else math.atan2(goal[1] - end[1], goal[0] - end[0])
        rest_m = (
            float(
                np.linalg.norm(self.path[0] - position)
                + np.sum(np.linalg.norm(np.diff(self.path, axis=0), axis=1))
            )
            if len(self.path)
            else 0.0
        )
        end_turn = abs(wrap(end_yaw - self.pose[3]))
        way_yaw = self.way_yaw(position) if p["keep_way_in_view"] else None
        if turn_first:
            target_yaw = way_yaw
        elif (
            rest_m / p["max_speed_mps"] <= end_turn / p["yaw_rate_radps"]
            or np.hypot(heading[0], heading[1]) < 1e-6
        ):
            target_yaw = end_yaw
            if way_yaw is not None and abs(wrap(end_yaw - way_yaw)) > keep:
                # The edge of the field on the shorter turn to the end yaw: with the end yaw
                # behind, the side it is on stays (the way's direction wavers).
                target_yaw = min(
                    (way_yaw - keep, way_yaw + keep),
                    key=lambda edge: abs(wrap(edge - self.pose[3])) + abs(wrap(end_yaw - edge)),
                )
        else:
            target_yaw = math.atan2(heading[1], heading[0]) if way_yaw is None else way_yaw
        turn = wrap(target_yaw - self.pose[3])
        self.pose[3] += float(np.clip(turn, -p["yaw_rate_radps"] * dt, p["yaw_rate_radps"] * dt))
        arrived = False
        if not len(self.path) and abs(turn) < 0.1:
            if to_point:
                arrived = True
            else:
                # At the view, facing the goal: it should vanish from the frontiers; if it stays,
                # the camera cannot see it from here.
                self.arrived = t if self.arrived is None else self.arrived
                if t - self.arrived > p["view_dwell_s"]:
                    failures.append("cannot see")
                    self.path, self.arrived = None, None
        truth = position - self.pose_error.offset[:3]
        others_true = np.asarray(others_true, dtype=float).reshape(-1, 3)
        if self.world.collides(truth, p["radius_m"]) or not self.world.inside_bounds(truth):
            collided = "a box"
        elif np.any(np.linalg.norm(others_true - truth, axis=1) < 2.0 * p["radius_m"]):
            collided = "another vehicle"
        else:
            moved = float(np.linalg.norm(position - self.pose[:3]))
            self.pose[:3] = position
            return Step(moved, replanned, arrived, failures, "", False)
        failures.append("collided on the way to")
        # The path is dropped, so the step leaves no plan to follow (sim_mav draws the plan of a step
        # that made one).
        self.path = None
        return Step(0.0, False, False, failures, collided, False)
