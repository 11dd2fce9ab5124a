"""numpy <-> ROS message conversions (clouds, depth images, poses). The only module besides the nodes that
knows ROS message types."""
import io

import numpy as np
from geometry_msgs.msg import TransformStamped
from rospy.numpy_msg import numpy_msg
from sensor_msgs.msg import CameraInfo, Image, PointCloud2, PointField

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


def depth_image(depth_m, header, encoding="32FC1"):
    """A depth Image (H x W array of metres, NaN for no reading) as an RGB-D driver publishes it:
    32FC1 in metres with NaN, or 16UC1 in millimetres with 0 (REP 118)."""
    depth_m = np.asarray(depth_m, dtype=np.float64)
    if encoding == "32FC1":
        data = depth_m.astype("<f4")
    elif encoding == "16UC1":
        mm = np.rint(np.nan_to_num(depth_m, nan=0.0) * 1000.0)
        data = np.where((mm > 0) & (mm <= 65535), mm, 0).astype("<u2")
    else:
        raise ValueError("depth encoding must be 32FC1 or 16UC1, not %r" % encoding)
    msg = Image(header=header, height=depth_m.shape[0], width=depth_m.shape[1], encoding=encoding)
    msg.is_bigendian = False
    msg.step = data.dtype.itemsize * msg.width
    msg.data = data.tobytes()
    return msg


def camera_info(header, width, height, fx, fy, cx, cy):
    """The CameraInfo of an ideal pinhole camera (no distortion), cx, cy in ROS's pixel convention
    (the first pixel's centre is 0)."""
    msg = CameraInfo(header=header, width=int(width), height=int(height), distortion_model="plumb_bob")
    msg.D = [0.0] * 5
    msg.K = [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]
    msg.R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.P = [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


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
