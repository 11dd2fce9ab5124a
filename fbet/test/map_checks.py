"""Helpers for the rostests: read fbet_server's whole map and recompute its answers by brute force."""
import threading

import numpy as np
import rospy
from fbet.msg import MapUpdate
from fbet.srv import GetChanges, GetNeighbors, GetSphereStats
from std_msgs.msg import Bool

from fbet.core import grid
from fbet.nodes import conversions

SERVER = "/fbet_server/"


def wall_points(x, n=20):
    """A square of points 2 m wide at distance x ahead (sensor frame, z forward as an optical frame)."""
    s = np.linspace(-1.0, 1.0, n)
    u, v = np.meshgrid(s, s)
    return np.stack([u.ravel(), v.ravel(), np.full(u.size, x)], axis=1).astype(np.float32)


def wait_until_done(topic, timeout_s):
    done = threading.Event()
    sub = rospy.Subscriber(topic, Bool, lambda m: m.data and done.set())
    ok = done.wait(timeout_s)
    sub.unregister()
    return ok


def service(name, srv_type):
    rospy.wait_for_service(SERVER + name, 30.0)
    return rospy.ServiceProxy(SERVER + name, conversions.numpy_service(srv_type))


def states_of(answer):
    return np.frombuffer(answer.states, dtype=np.uint8)


def full_map():
    """(resolution, {key code: state}, keys N x 3, states N) of every known cell."""
    answer = service("get_changes", GetChanges)(all_known=True)
    assert answer.full
    keys, states = grid.expand_leaves(
        *grid.leaves_of(answer.points, answer.sizes, answer.resolution), states_of(answer)
    )
    return answer.resolution, dict(zip(grid.codes_of(keys).tolist(), states.tolist())), keys, states


def neighbor_offsets():
    """The documented order: x slowest, z fastest, the centre skipped."""
    return [
        (dx, dy, dz)
        for dx in (-1, 0, 1)
        for dy in (-1, 0, 1)
        for dz in (-1, 0, 1)
        if (dx, dy, dz) != (0, 0, 0)
    ]


def check_neighbors(test, resolution, cells, keys, count=300, seed=1):
    rng = np.random.default_rng(seed)
    sample = keys[rng.choice(len(keys), size=min(count, len(keys)), replace=False)]
    answer = service("get_neighbors", GetNeighbors)(
        points=grid.centers_of(sample, resolution).astype(np.float32).ravel()
    )
    test.assertTrue(answer.success, answer.message)
    got = states_of(answer).reshape(-1, 26)
    offsets = np.array(neighbor_offsets())
    for i, key in enumerate(sample):
        expected = [cells.get(int(c), MapUpdate.UNKNOWN) for c in grid.codes_of(key + offsets)]
        test.assertEqual(got[i].tolist(), expected)


def check_spheres(test, resolution, cells, centers, radius, bounds=()):
    """Counts against the cells one by one; with bounds, only the cells whose centre lies in them."""
    answer = service("get_sphere_stats", GetSphereStats)(
        centers=np.ravel(centers).astype(np.float32), radius=radius, bounds=np.asarray(bounds, np.float32)
    )
    test.assertTrue(answer.success, answer.message)
    r = int(np.ceil(radius / resolution))
    span = np.arange(-r, r + 1)
    offsets = np.stack(np.meshgrid(span, span, span, indexing="ij"), axis=-1).reshape(-1, 3)
    offsets = offsets[np.sum(offsets**2, axis=1) * resolution**2 <= radius**2 + 1e-9]
    for i, center in enumerate(np.reshape(centers, (-1, 3))):
        keys = grid.keys_of(center, resolution)[0] + offsets
        if len(bounds):
            c = grid.centers_of(keys, resolution)
            keys = keys[np.all((c >= bounds[:3]) & (c <= bounds[3:]), axis=1)]
        states = np.array([cells.get(int(c), 0) for c in grid.codes_of(keys)])
        test.assertEqual(
            (answer.unknown[i], answer.free[i], answer.occupied[i], answer.total[i]),
            (np.sum(states == 0), np.sum(states == 1), np.sum(states == 2), len(keys)),
        )
