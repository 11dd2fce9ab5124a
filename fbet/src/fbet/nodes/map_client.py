"""fbet_server's services as fbet_frontier calls them: persistent connections made anew after a
failure, requests cut to the server's limits, replies checked, and the merge of changes fetched
but not applied yet."""
import numpy as np
import rospy
from fbet.srv import GetChanges, GetNeighbors, GetSphereStats

from fbet.nodes import conversions

# Request sizes, within fbet_server's default ~max_query_cells and ~max_sphere_centers.
NEIGHBOR_CHUNK = 200000
SPHERE_CHUNK = 1000


class Persistent:
    """A persistent (one connection) service proxy with numpy arrays, made anew after a failure:
    a new connection per call would cost about a millisecond each."""

    def __init__(self, name, srv_class):
        self.name, self.srv_class = name, conversions.numpy_service(srv_class)
        self.proxy = None

    def __call__(self, **request):
        if self.proxy is None:
            self.proxy = rospy.ServiceProxy(self.name, self.srv_class, persistent=True)
        try:
            return self.proxy(**request)
        except (rospy.ServiceException, rospy.ROSException):
            self.proxy.close()
            self.proxy = None
            raise


class MapClient:
    """get_changes, get_neighbors and get_sphere_stats of the server in namespace `server`. A
    failed call raises rospy.ServiceException or rospy.ROSException; the next call connects anew."""

    SERVICES = ("get_changes", "get_neighbors", "get_sphere_stats")

    def __init__(self, server):
        self.ns = server.rstrip("/") + "/"
        self.get_changes = Persistent(self.ns + "get_changes", GetChanges)
        self._neighbors = Persistent(self.ns + "get_neighbors", GetNeighbors)
        self._spheres = Persistent(self.ns + "get_sphere_stats", GetSphereStats)

    def wait(self):
        """Until every service is there, saying so every 5 s (wall time)."""
        for name in self.SERVICES:
            while not rospy.is_shutdown():
                try:
                    rospy.wait_for_service(self.ns + name, timeout=5.0)
                    break
                except rospy.ROSException:
                    rospy.loginfo("fbet_frontier: waiting for %s%s", self.ns, name)

    def neighbor_states(self, centers):
        """The 26 neighbour states of the cells at centers (N x 3), in requests of at most
        NEIGHBOR_CHUNK cells."""
        parts = [np.zeros(0, dtype=np.uint8)]
        for first in range(0, len(centers), NEIGHBOR_CHUNK):
            reply = self._neighbors(points=centers[first : first + NEIGHBOR_CHUNK].astype(np.float32).ravel())
            if not reply.success:
                raise rospy.ServiceException(reply.message)
            parts.append(np.frombuffer(reply.states, dtype=np.uint8))
        return np.concatenate(parts)

    def sphere_counts(self, centers, radius, bounds):
        """(unknown, total) cell counts of the spheres of radius around centers (N x 3), clipped to
        bounds (6 floats, or none), in requests of at most SPHERE_CHUNK centres."""
        unknown, total = [np.zeros(0)], [np.zeros(0)]
        for first in range(0, len(centers), SPHERE_CHUNK):
            reply = self._spheres(
                centers=centers[first : first + SPHERE_CHUNK].astype(np.float32).ravel(),
                radius=radius,
                bounds=bounds,
            )
            if not reply.success:
                raise rospy.ServiceException(reply.message)
            unknown.append(np.asarray(reply.unknown))
            total.append(np.asarray(reply.total))
        return np.concatenate(unknown), np.concatenate(total)


def merge(older, newer):
    """Two change sets (codes, states) as one, one change per cell, the newer state winning."""
    codes = np.concatenate([newer[0], older[0]])
    states = np.concatenate([newer[1], older[1]])
    codes, first = np.unique(codes, return_index=True)
    return codes, states[first]
