import numpy as np
import pytest

from fbet.core import frontier
from fbet.sim import planner
from fbet.sim.pose_error import PoseError
from fbet.sim.vehicle import Vehicle
from fbet.sim.world import World

RES = 0.1
P = {
    "max_speed_mps": 0.5,
    "yaw_rate_radps": 0.75,
    "radius_m": 0.2,
    "hfov_deg": 58.0,
    "vfov_deg": 45.0,
    "view_min_m": 0.8,
    "view_max_m": 2.0,
    "view_dwell_s": 1.0,
    "replan_distance_m": 0.5,
    "goal_tolerance_m": 1.0,
    "keep_way_in_view": False,
}


def vehicle(pose_error=None, keep_out_m=0.0, pillar=(1.8, 1.2, 0.0, 2.2, 1.8, 2.4), **p):
    """A 4 x 3 x 2.4 m room with a pillar, its map all known (free where the world is)."""
    w = World([0, 0, 0, 4, 3, 2.4], [0.8, 0.8, 1.2, 0.0], [pillar])
    m = planner.LocalMap(w.bounds, RES)
    g = [np.arange(RES / 2, hi, RES) for hi in (4.0, 3.0, 2.4)]
    cells = np.stack(np.meshgrid(*g, indexing="ij"), axis=-1).reshape(-1, 3)
    inside = np.all((cells >= pillar[:3]) & (cells <= pillar[3:]), axis=1)
    m.apply(cells, np.where(inside, frontier.OCCUPIED, frontier.FREE).astype(np.uint8), True)
    v = Vehicle(w, dict(P, **p), pose_error)
    v.planner = planner.Planner(m, 0.3, keep_out_m=keep_out_m)
    return v


def fly_until_arrived(v, target, others=(), others_true=(), steps=400):
    out = []
    for i in range(steps):
        out.append(v.fly(target, 0.1 * i, 0.1, others, others_true))
        if out[-1].arrived:
            break
    return out


def test_it_flies_around_the_pillar_to_a_pose_and_arrives():
    v = vehicle()
    target = (np.array([3.2, 2.2, 1.2]), 1.0, True)
    steps = [v.fly(target, 0.1 * i, 0.1) for i in range(400)]
    arrived = [i for i, s in enumerate(steps) if s.arrived]
    assert arrived, "never arrived"
    np.testing.assert_allclose(v.pose[:3], target[0], atol=1e-9)
    assert abs(v.pose[3] - 1.0) < 0.1  # turned to the goal's yaw
    assert not any(s.collided or s.failures for s in steps)
    flown = sum(s.moved for s in steps)
    assert np.linalg.norm(target[0] - [0.8, 0.8, 1.2]) < flown < 4.0  # around the pillar, not through it
    assert max(s.moved for s in steps) <= 0.05 + 1e-9  # max_speed * dt


def test_a_goal_it_faces_but_does_not_see_vanish_fails_after_the_dwell():
    v = vehicle()
    target = (np.array([3.0, 0.8, 1.2]), 0.0, False)
    step = next(s for s in (v.fly(target, 0.1 * i, 0.1) for i in range(300)) if s.failures)
    assert step.failures == ["cannot see"]
    horizontal = np.hypot(*(target[0][:2] - v.pose[:2]))
    assert P["view_min_m"] - 1e-9 <= horizontal <= P["view_max_m"] + 1e-9


def test_the_dwell_at_a_view_holds_for_a_goal_that_moved_less_than_replan_distance_m():
    """A goal that moves by less than replan_distance_m keeps the path and the dwell: the goals
    that follow one another so near count as one place, given up view_dwell_s after the MAV
    faced the first from its view (docs/simulation.md, sim_mav)."""
    v = vehicle()
    first, moved = np.array([3.0, 0.8, 1.2]), np.array([3.0, 1.1, 1.2])
    dt, steps, switched, arrived = 0.1, [], None, None
    for i in range(400):
        t = dt * i
        if switched is None and v.arrived is not None and t - v.arrived >= 0.5 * P["view_dwell_s"]:
            switched, arrived = i, v.arrived  # half-way through the dwell at the first goal's view
        steps.append(v.fly((first if switched is None else moved, 0.0, False), t, dt))
        if steps[-1].failures:
            break
    assert switched is not None and steps[-1].failures == ["cannot see"]
    assert not any(s.replanned for s in steps[switched:])
    assert dt * (len(steps) - 1) - arrived <= P["view_dwell_s"] + 2 * dt
    np.testing.assert_array_equal(v.planned_goal[0], first)


def test_it_collides_where_it_truly_is():
    error = PoseError()
    error.offset[:] = [-1.2, 0.0, 0.0, 0.0]  # truly 1.2 m further along x than it believes
    v = vehicle(error)
    target = (
        np.array([1.0, 1.5, 1.2]),
        0.0,
        True,
    )  # towards the pillar's west face, as it is truly 1.2 m east
    hit = next(s for s in (v.fly(target, 0.1 * i, 0.1) for i in range(100)) if s.collided)
    assert hit.failures == ["collided on the way to"] and hit.moved == 0.0
    assert not v.world.collides(v.true_pose()[:3], P["radius_m"])  # the step was refused


def test_a_collision_in_a_step_that_planned_drops_the_path_and_reports_no_new_one():
    error = PoseError()
    error.offset[:] = [-0.79, -0.7, 0.0, 0.0]  # truly 0.21 m west of the pillar, which it does not know
    v = vehicle(error)
    step = v.fly((np.array([1.0, 1.5, 1.2]), 0.0, True), 0.0, 0.1)  # the first step plans
    assert step.collided == "a box" and step.failures == ["collided on the way to"]
    assert v.path is None and not step.replanned and not step.arrived


def test_a_path_that_the_map_comes_to_show_blocked_is_planned_again():
    v = vehicle()
    m = v.planner.map
    g = [np.arange(RES / 2, hi, RES) for hi in (4.0, 3.0, 2.4)]
    cells = np.stack(np.meshgrid(*g, indexing="ij"), axis=-1).reshape(-1, 3)
    pillar = cells[np.all((cells >= [1.8, 1.2, 0.0]) & (cells <= [2.2, 1.8, 2.4]), axis=1)]
    m.apply(cells, np.full(len(cells), frontier.FREE, np.uint8), True)  # the pillar not seen yet
    v.pose[:3] = [0.8, 1.5, 1.2]
    target = (np.array([3.2, 1.5, 1.2]), 0.0, True)  # straight through the pillar
    first = v.fly(target, 0.0, 0.1)
    assert first.replanned and np.all(np.abs(v.path[:, 1] - 1.5) <= RES)
    # The camera sees it now, 0.9 m ahead on the path: the MAV goes round it.
    m.apply(pillar, np.full(len(pillar), frontier.OCCUPIED, np.uint8), False)
    steps = fly_until_arrived(v, target)
    assert steps[0].replanned and steps[-1].arrived
    assert not any(s.collided or s.failures for s in steps)


def test_it_flies_around_another_vehicle_in_its_way():
    other = np.array([1.4, 0.8, 1.2])  # on the straight line to the goal
    v = vehicle(keep_out_m=0.6)
    steps = fly_until_arrived(v, (np.array([2.0, 0.5, 1.2]), 0.0, True), [other], [other])
    assert steps[-1].arrived and not any(s.collided or s.failures for s in steps)
    track = np.cumsum([s.moved for s in steps])
    assert track[-1] > 1.25  # the straight line is 1.24 m


def test_it_waits_for_a_vehicle_that_blocks_the_only_way_and_goes_once_it_moved():
    # A wall from the north wall leaves a 1.2 m gap at the south wall, and the other vehicle is in
    # it: with a 1 m keep-out, not even over or under it.
    v = vehicle(keep_out_m=1.0, pillar=(1.8, 1.2, 0.0, 2.2, 3.0, 2.4))
    target, other = (np.array([3.2, 0.8, 1.2]), 0.0, True), np.array([2.0, 0.6, 1.2])
    waiting = [v.fly(target, 0.1 * i, 0.1, [other], [other]) for i in range(20)]
    assert all(s.waited and not s.failures and s.moved == 0.0 for s in waiting)
    steps = fly_until_arrived(v, target, [[3.5, 2.5, 1.2]], [[3.5, 2.5, 1.2]])  # it moved out of the gap
    assert steps[-1].arrived and not any(s.waited or s.collided for s in steps)


def test_a_step_into_another_vehicle_is_refused_as_a_collision():
    v = vehicle()  # no keep-out: it plans through the other vehicle, whose true position differs
    hit = fly_until_arrived(v, (np.array([2.0, 0.8, 1.2]), 0.0, True), [], [[1.4, 0.8, 1.2]])[-1]
    assert (
        hit.collided == "another vehicle" and hit.failures == ["collided on the way to"] and hit.moved == 0.0
    )
    assert np.linalg.norm(v.true_pose()[:3] - [1.4, 0.8, 1.2]) >= 2 * P["radius_m"]


def test_a_vehicle_already_too_close_never_comes_closer():
    other = np.array([1.3, 0.8, 1.2])  # 0.5 m away, inside the 0.6 m keep-out, and towards the goal
    v = vehicle(keep_out_m=0.6)
    steps = []
    for i in range(400):
        steps.append(v.fly((np.array([1.8, 0.6, 1.2]), 0.0, True), 0.1 * i, 0.1, [other], [other]))
        assert np.linalg.norm(v.pose[:3] - other) >= 0.5 - 0.01 - 1e-9
        if steps[-1].arrived:
            break
    assert steps[-1].arrived and not any(s.collided for s in steps)


def fly_logged(v, target, steps=200):
    """Flies to target (at most steps steps); returns the steps and the poses, the start's first."""
    out, poses = [], [v.pose.copy()]
    for i in range(steps):
        out.append(v.fly(target, 0.1 * i, 0.1))
        poses.append(v.pose.copy())
        if out[-1].arrived:
            break
    return out, np.array(poses)


def off_the_way(poses, steps, target, yaw_after):
    """For each step that moved and ended farther than the radius from the target: how far (rad)
    the yaw (after the step, or before it) was off the way the step went."""
    way = np.diff(poses[:, :2], axis=0)
    far = np.linalg.norm(target[0] - poses[1:, :3], axis=1) > P["radius_m"] + 0.05
    keep = far & np.array([s.moved > 0.0 for s in steps])
    yaw = poses[1:, 3] if yaw_after else poses[:-1, 3]
    return np.abs(np.angle(np.exp(1j * (yaw - np.arctan2(way[:, 1], way[:, 0])))))[keep]


@pytest.mark.parametrize("keep_way_in_view", (False, True))
def test_it_faces_the_way_it_flies_and_turns_to_the_end_yaw_on_the_way(keep_way_in_view):
    """A pose 2.4 m ahead, facing back: it flies facing the way while the rest of the path is
    longer than the half turn needs (4.2 s at 0.75 rad/s: 2.1 m at 0.5 m/s), then turns on the
    way and arrives facing back. Without keep_way_in_view it turns on the rest of the path, no
    step standing still; with it, while the way leads beyond its radius, no further than keeps
    the way inside the camera's horizontal field with a margin (23.2 degrees), and it ends the
    turn standing, in less time than the whole half turn."""
    v = vehicle(keep_way_in_view=keep_way_in_view)
    target = (np.array([3.2, 0.8, 1.2]), np.pi, True)
    steps, poses = fly_logged(v, target)
    assert steps[-1].arrived and not any(s.collided or s.failures for s in steps)
    assert abs(np.angle(np.exp(1j * (v.pose[3] - np.pi)))) < 0.1
    yaw_far = np.abs(poses[1:, 3][np.linalg.norm(target[0] - poses[1:, :3], axis=1) > 2.2])
    assert len(yaw_far) >= 3 and max(yaw_far) < 0.3
    moving = [s.moved > 0.0 for s in steps]
    if not keep_way_in_view:
        assert all(moving[:-1])
        return
    keep = np.radians(58.0) / 2.0 * 0.8
    off = off_the_way(poses, steps, target, yaw_after=True)
    assert len(off) >= 40 and keep - 0.1 < max(off) <= keep + 1e-6  # it did turn on the way, that far
    standing = moving.index(False)
    assert not any(moving[standing:])  # it stands only for the rest of the turn, at the end
    assert len(steps) - standing < np.pi / (0.75 * 0.1)


def test_keeping_the_way_in_view_it_turns_before_it_flies_a_way_outside_the_camera_field():
    """A pose 1.6 m to its left: without keep_way_in_view it flies at once, turning as it goes,
    its camera up to 70 degrees off the way; with it, it first turns in place, and no step
    farther than its radius from the goal goes more than half the field (29 degrees) off the
    yaw it was flown with."""
    target = (np.array([0.8, 2.4, 1.2]), 0.0, True)
    for keep, off_max in ((False, np.radians(70.0)), (True, np.radians(29.0))):
        steps, poses = fly_logged(vehicle(keep_way_in_view=keep), target)
        assert steps[-1].arrived and not any(s.collided or s.failures for s in steps)
        assert (steps[0].moved == 0.0) == keep
        assert (max(off_the_way(poses, steps, target, yaw_after=False)) <= off_max) == keep
