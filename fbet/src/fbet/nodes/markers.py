"""fbet_frontier's rviz markers, built in one place: frontier cells, the goal, the candidates
with their scores."""
import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

RED = ColorRGBA(1.0, 0.0, 0.0, 1.0)
YELLOW = ColorRGBA(1.0, 1.0, 0.0, 1.0)
ORANGE = ColorRGBA(1.0, 0.5, 0.0, 0.8)
WHITE = ColorRGBA(1.0, 1.0, 1.0, 1.0)


def cube_list(header, ns, centers, size, color):
    """Cubes of edge size at centers (N x 3); a DELETE when there are none."""
    m = Marker(header=header, ns=ns, id=0, type=Marker.CUBE_LIST, action=Marker.ADD, color=color)
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = size
    m.points = [Point(*p) for p in np.asarray(centers, dtype=float).tolist()]
    if not m.points:
        m.action = Marker.DELETE
    return m


def frontier_cells(header, centers, resolution):
    return MarkerArray(markers=[cube_list(header, "frontier_cells", centers, resolution, RED)])


def goal(header, pose, resolution):
    """The goal: a yellow cube of twice a cell (it stands out among the cells) at its pose."""
    marker = cube_list(header, "frontier_goal", np.zeros((1, 3)), 2.0 * resolution, YELLOW)
    marker.type, marker.pose, marker.points = Marker.CUBE, pose, []
    return marker


def no_goal(header):
    return Marker(header=header, ns="frontier_goal", id=0, action=Marker.DELETE)


def candidates(header, centers, scores, resolution):
    """Orange spheres at the candidates, their scores as text above them."""
    markers = [Marker(header=header, action=Marker.DELETEALL)]
    for i, c in enumerate(np.asarray(centers, dtype=float).tolist()):
        sphere = Marker(
            header=header, ns="candidates", id=i, type=Marker.SPHERE, action=Marker.ADD, color=ORANGE
        )
        sphere.pose.position = Point(*c)
        sphere.pose.orientation.w = 1.0
        sphere.scale.x = sphere.scale.y = sphere.scale.z = 2.0 * resolution
        markers.append(sphere)
        if i < len(scores):
            text = Marker(
                header=header,
                ns="scores",
                id=i,
                type=Marker.TEXT_VIEW_FACING,
                action=Marker.ADD,
                color=WHITE,
                text="%.3f" % scores[i],
            )
            text.pose.position = Point(c[0], c[1], c[2] + 3.0 * resolution)
            text.pose.orientation.w = 1.0
            text.scale.z = 3.0 * resolution
            markers.append(text)
    return MarkerArray(markers=markers)
