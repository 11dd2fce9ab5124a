"""fbet_frontier's ~stats (one per update) and /diagnostics (diagnostic_updater): what its state,
timing, goal, blacklist, team and navigation are, and when a user should act (WARN). ROS side only."""
import time

import rospy
from diagnostic_msgs.msg import DiagnosticStatus
from fbet.msg import FrontierStats
from std_msgs.msg import Header


def frontier_status(status, node, state):
    """fbet_frontier's /diagnostics status: state, update rate, stage times, frontier cells, goal,
    goal age, blacklist, the team, the robot pose's age, the action server. WARN when an update
    failed (node.map.failure) or the robot pose is stale."""
    now = time.monotonic()
    rate = node.updates / max(now - node.diagnosed_at, 1e-3)
    node.updates, node.diagnosed_at = 0, now
    if node.map.failure is not None:
        status.summary(DiagnosticStatus.WARN, node.map.failure)
    elif not node.pose_age <= node.p.max_pose_age_s and node.tracker is not None:
        status.summary(
            DiagnosticStatus.WARN,
            "no fresh robot pose (%s in %s): no decisions" % (node.p.robot_frame, node.p.frame_id),
        )
    else:
        status.summary(DiagnosticStatus.OK, state)
    status.add("state", state)
    status.add("update rate (Hz)", "%.1f" % rate)
    s = node.last_stats
    if s is not None:
        for name in ("fetch", "frontier", "clustering", "evaluation", "publish"):
            status.add("%s time (ms)" % name, "%.2f" % getattr(s, name + "_ms"))
    status.add("frontier cells", len(node.tracker.frontiers) if node.tracker else 0)
    status.add(
        "goal",
        "none"
        if node.selector.goal is None
        else "(%.2f, %.2f, %.2f)" % tuple(node.center(node.selector.goal)[0]),
    )
    status.add("goal age (s)", "%.1f" % (now - node.outputs.goal_since))
    status.add("blacklisted regions", len(node.selector.blacklist))
    status.add("goals given up", node.goals_given_up)
    if node.team.blacklist_pub is not None:
        status.add("blacklisted regions heard from other vehicles", node.team.heard)
    others = node.team.others()
    if others is not None:
        status.add("other vehicles' claims", ", ".join(others[0]) or "none")
    status.add("robot pose age (s)", "%.2f" % node.pose_age)
    if node.navigator is not None:
        status.add(
            "action server",
            "%s (%s)" % (node.p.move_base_action, "there" if node.navigator.server_seen else "not seen yet"),
        )
        status.add("navigation goals succeeded", node.navigator.succeeded)
    return status


def frontier_stats(node, stamp, t=None, codes=(), check=(), new=(), candidates=((), ())):
    """FrontierStats: the decision as it stands; with the update's stage end times t
    (perf_counter: start, fetch, frontier, clustering, evaluation, publish), its sizes and times."""
    stats = FrontierStats(
        header=Header(stamp=stamp, frame_id=node.p.frame_id),
        has_goal=node.goal_pose is not None,
        complete=bool(node.complete),
        pose_age_s=node.pose_age,
        state=node.state,
        frontier_cells=len(node.tracker.frontiers) if node.tracker else 0,
    )
    if node.goal_pose is not None:
        stats.goal = node.goal_pose.pose
    if t is not None:
        ms = [1e3 * (b - a) for a, b in zip(t[:-1], t[1:])]
        stats.changed_cells, stats.checked_cells, stats.new_frontier_cells = len(codes), len(check), len(new)
        stats.candidates = len(candidates[0])
        stats.fetch_ms, stats.frontier_ms, stats.clustering_ms, stats.evaluation_ms, stats.publish_ms = ms
        rospy.logdebug(
            "fbet_frontier: %d changes, %d frontier cells, %d new; fetch %.2f, frontier %.2f, "
            "clustering %.2f, evaluation %.2f, publish %.2f ms",
            len(codes),
            stats.frontier_cells,
            len(new),
            *ms
        )
    return stats
