"""fbet_frontier's /diagnostics (diagnostic_updater): what its state, timing, goal, blacklist,
team and navigation are, and when a user should act (WARN). ROS side only."""
import time

from diagnostic_msgs.msg import DiagnosticStatus


def frontier_status(status, node, state):
    """fbet_frontier's /diagnostics status: state, update rate, stage times, frontier cells, goal,
    goal age, blacklist, the team, the robot pose's age, the action server. WARN when an update
    failed (node.failure) or the robot pose is stale."""
    now = time.monotonic()
    rate = node.updates / max(now - node.diagnosed_at, 1e-3)
    node.updates, node.diagnosed_at = 0, now
    if node.failure is not None:
        status.summary(DiagnosticStatus.WARN, node.failure)
    elif not node.pose_age <= node.p["max_pose_age_s"] and node.tracker is not None:
        status.summary(
            DiagnosticStatus.WARN,
            "no fresh robot pose (%s in %s): no decisions" % (node.p["robot_frame"], node.p["frame_id"]),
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
    status.add("goal age (s)", "%.1f" % (now - node.goal_since))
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
            "%s (%s)"
            % (node.p["move_base_action"], "there" if node.navigator.server_seen else "not seen yet"),
        )
        status.add("navigation goals succeeded", node.navigator.succeeded)
    return status
