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
# collided: the step was refused for a collision.
Step = collections.namedtuple("Step", "moved replanned arrived failures collided")


class Vehicle:
    """p: max_speed, yaw_rate, radius, vfov_deg, view_min_m, view_max_m, view_dwell_s,
    replan_distance_m, goal_tolerance_m (as sim_mav's parameters)."""

    def __init__(self, world, p, pose_error=None):
        self.world, self.p = world, p
        self.pose = np.array(world.start, dtype=float)  # the estimate: x, y, z, yaw
        self.pose_error = pose_error if pose_error is not None else PoseError()
        self.planner = None  # set once the map's resolution is known
        self.path, self.planned_goal, self.arrived = None, None, None  # planned_goal: (position, to_point)
        self.plan_ms = []

    def true_pose(self):
        return self.pose_error.true_pose(self.pose)

    def hold(self, dt):
        """Holds position, turning in place to look around."""
        self.path = None
        self.pose[3] += self.p["yaw_rate_radps"] * dt

    def fly(self, target, t, dt):
        """One time step towards target (position, yaw, to_point): a view of the goal, or the goal
        itself with to_point. Returns a Step."""
        p = self.p
        goal, goal_yaw, to_point = target
        replanned, failures = False, []
        if self.path is None or self.planned_goal[1] != to_point or \
                np.linalg.norm(goal - self.planned_goal[0]) > p["replan_distance_m"]:
            self.arrived = None
            start = time.perf_counter()
            if to_point:
                self.path = self.planner.plan_to(self.pose[:3], goal, p["goal_tolerance_m"])
            else:
                # A view of the goal within the camera's depth range and (with a margin) its vertical field.
                self.path = self.planner.plan(self.pose[:3], goal, p["view_min_m"], p["view_max_m"],
                                              math.radians(p["vfov_deg"]) / 2.0 * 0.8, p["goal_tolerance_m"])
            self.plan_ms.append(1e3 * (time.perf_counter() - start))
            self.planned_goal = goal, to_point
            if self.path is None:
                return Step(0.0, False, False, ["no path to the start at" if to_point else "no path to a view of"],
                            False)
            self.path = self.path[1:] if len(self.path) > 1 else self.path
            replanned = True
        budget, position = p["max_speed_mps"] * dt, self.pose[:3].copy()
        while budget > 1e-9 and len(self.path):
            step = self.path[0] - position
            d = float(np.linalg.norm(step))
            if d <= budget:
                position, budget = self.path[0].copy(), budget - d
                self.path = self.path[1:]
            else:
                position, budget = position + step * (budget / d), 0.0
        # Face the way it flies (the camera sees where it goes), and the goal (or the goal's yaw)
        # once there.
        heading = position - self.pose[:3]
        to_goal = goal - position
        arriving = len(self.path) == 0 or np.linalg.norm(self.path[-1] - position) < 0.5
        if to_point and len(self.path) == 0:
            target_yaw = goal_yaw
        elif arriving or np.hypot(heading[0], heading[1]) < 1e-6:
            target_yaw = math.atan2(to_goal[1], to_goal[0])
        else:
            target_yaw = math.atan2(heading[1], heading[0])
        turn = math.atan2(math.sin(target_yaw - self.pose[3]), math.cos(target_yaw - self.pose[3]))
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
        if self.world.collides(truth, p["radius_m"]) or not self.world.inside_bounds(truth):
            failures.append("collided on the way to")
            self.path = None
            return Step(0.0, replanned, arrived, failures, True)
        moved = float(np.linalg.norm(position - self.pose[:3]))
        self.pose[:3] = position
        return Step(moved, replanned, arrived, failures, False)
