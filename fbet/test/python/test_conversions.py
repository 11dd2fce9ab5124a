import numpy as np
from std_msgs.msg import Header

from fbet.nodes import conversions


def test_cloud_round_trip_keeps_nan_and_organisation():
    points = np.arange(24, dtype=np.float32).reshape(8, 3)
    points[3] = np.nan
    msg = conversions.xyz_to_cloud(points, Header(frame_id="cam"), width=4, height=2)
    assert (msg.width, msg.height, msg.point_step, msg.row_step, msg.is_dense) == (4, 2, 12, 48, False)
    np.testing.assert_array_equal(conversions.cloud_to_xyz(msg), points)


def test_reads_clouds_with_extra_fields():
    from sensor_msgs.msg import PointCloud2, PointField

    rows = np.zeros(3, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("rgb", "<f4")])
    rows["x"], rows["y"], rows["z"] = [1, 2, 3], [4, 5, 6], [7, 8, 9]
    msg = PointCloud2(
        width=3,
        height=1,
        point_step=16,
        row_step=48,
        data=rows.tobytes(),
        fields=[
            PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
            for i, n in enumerate(["x", "y", "z", "rgb"])
        ],
    )
    np.testing.assert_array_equal(conversions.cloud_to_xyz(msg), [[1, 4, 7], [2, 5, 8], [3, 6, 9]])


def test_yaw_quaternion():
    np.testing.assert_allclose(conversions.yaw_quaternion(np.pi), (0, 0, 1, 0), atol=1e-12)
