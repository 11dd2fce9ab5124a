"""numpy <-> ROS message conversions (clouds, poses). The only module besides the nodes that
knows ROS message types."""
import io

import numpy as np
from geometry_msgs.msg import TransformStamped
from rospy.numpy_msg import numpy_msg
from sensor_msgs.msg import PointCloud2, PointField

_XYZ_FIELDS = [
    PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, n in enumerate("xyz")
]


def xyz_to_cloud(points, header, width=None, height=1):
    """A PointCloud2 of float32 x, y, z from an N x 3 array (organised when width*height == N)."""
    points = np.ascontiguousarray(points, dtype=np.float32).reshape(-1, 3)
    msg = PointCloud2()
    msg.header = header
    msg.width = len(points) if width is None else int(width)
    msg.height = int(height) if width is not None else 1
    msg.fields = _XYZ_FIELDS
    msg.is_bigendian = False
    msg.point_step = 12
    msg.row_step = 12 * msg.width
    msg.is_dense = bool(np.all(np.isfinite(points)))
    msg.data = points.tobytes()
    return msg


def cloud_to_xyz(msg):
    """N x 3 float32 array of a cloud's x, y, z fields (any point layout, little-endian floats)."""
    offsets = {f.name: f.offset for f in msg.fields if f.datatype == PointField.FLOAT32}
    if not all(n in offsets for n in "xyz"):
        raise ValueError("cloud has no float32 x, y, z fields")
    n = msg.width * msg.height
    raw = np.frombuffer(msg.data, dtype=np.uint8)
    if n == 0:
        return np.zeros((0, 3), np.float32)
    rows = np.lib.stride_tricks.as_strided(raw, shape=(n, msg.point_step), strides=(msg.point_step, 1))
    if msg.height > 1 and msg.row_step != msg.width * msg.point_step:
        rows = raw.reshape(msg.height, msg.row_step)[:, : msg.width * msg.point_step].reshape(
            n, msg.point_step
        )
    return np.stack([rows[:, offsets[c] : offsets[c] + 4].copy().view("<f4")[:, 0] for c in "xyz"], axis=1)


def serialized_size(msg):
    """Bytes of a message on the wire (without the 4 of its length)."""
    buf = io.BytesIO()
    msg.serialize(buf)
    return buf.tell()


def transform(parent, child, stamp, translation, quaternion):
    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id = parent
    t.child_frame_id = child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (
        float(v) for v in translation
    )
    q = t.transform.rotation
    q.x, q.y, q.z, q.w = (float(v) for v in quaternion)
    return t


def yaw_quaternion(yaw):
    return (0.0, 0.0, float(np.sin(yaw / 2.0)), float(np.cos(yaw / 2.0)))


def numpy_service(srv_class):
    """srv_class whose requests and responses carry their arrays as numpy arrays: a large answer
    of fbet_server decodes in a fraction of the time genpy's tuples take."""
    return type(
        srv_class.__name__ + "Numpy",
        (),
        {
            "_type": srv_class._type,
            "_md5sum": srv_class._md5sum,
            "_request_class": numpy_msg(srv_class._request_class),
            "_response_class": numpy_msg(srv_class._response_class),
        },
    )
