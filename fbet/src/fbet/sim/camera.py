"""A pinhole depth camera that renders a box world by ray casting, and the frame conventions."""
import math

import numpy as np

from fbet.sim import world as world_mod

# Rotation from the optical frame (REP-103: z forward, x right, y down) to the body frame
# (x forward, y left, z up): body = R_BODY_OPTICAL @ optical.
R_BODY_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
# The same rotation as a quaternion (x, y, z, w).
Q_BODY_OPTICAL = (-0.5, 0.5, -0.5, 0.5)


def quaternion_matrix(q):
    """Rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def yaw_matrix(yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class DepthCamera:
    """Asus Xtion defaults: 640 x 480, 58 x 45 degrees, 0.5 to 4.0 m. Depth noise: standard
    deviation `noise_stddev` (m) at 1 m, growing with the square of the depth."""

    def __init__(
        self,
        width=640,
        height=480,
        hfov_deg=58.0,
        vfov_deg=45.0,
        min_range=0.5,
        max_range=4.0,
        noise_stddev=0.0,
        seed=0,
    ):
        if width < 1 or height < 1:
            raise ValueError("width and height must be >= 1")
        if not (0.0 < hfov_deg < 180.0 and 0.0 < vfov_deg < 180.0):
            raise ValueError("hfov_deg and vfov_deg must be in (0, 180)")
        if not (0.0 <= min_range < max_range):
            raise ValueError("need 0 <= min_range < max_range")
        if noise_stddev < 0.0:
            raise ValueError("noise_stddev must be >= 0")
        self.width, self.height = int(width), int(height)
        self.min_range, self.max_range, self.noise_stddev = min_range, max_range, noise_stddev
        self.fx = self.width / 2.0 / math.tan(math.radians(hfov_deg) / 2.0)
        self.fy = self.height / 2.0 / math.tan(math.radians(vfov_deg) / 2.0)
        u, v = np.meshgrid(np.arange(self.width) + 0.5, np.arange(self.height) + 0.5)
        # Rays in the optical frame with unit z, so that the ray parameter is the depth.
        self.rays = np.stack(
            [(u - self.width / 2.0) / self.fx, (v - self.height / 2.0) / self.fy, np.ones_like(u)], axis=-1
        ).reshape(-1, 3)
        self.rng = np.random.default_rng(seed)

    def intrinsics(self):
        """(fx, fy, cx, cy) in pixels, in ROS's convention (the first pixel's centre is 0): the rays
        go through the pixels' centres."""
        return self.fx, self.fy, self.width / 2.0 - 0.5, self.height / 2.0 - 0.5

    def render(self, world, position, yaw):
        """Points (height*width x 3, float32, optical frame) seen from the body pose; NaN where there
        is no return within [min_range, max_range], as an RGB-D driver reports it."""
        position = np.asarray(position, dtype=float)
        r_world_optical = yaw_matrix(yaw) @ R_BODY_OPTICAL
        directions = (self.rays @ r_world_optical.T).astype(np.float32)
        inv = [1.0 / world_mod._nonzero(directions[:, a]).reshape(self.height, self.width) for a in range(3)]
        slant_max = float(np.linalg.norm(self.rays, axis=1).max())
        depth = np.full((self.height, self.width), np.inf, dtype=np.float32)
        for box in world.boxes_near(position, self.max_range * slant_max):
            rows, cols = self._image_window(box, position, r_world_optical)
            if rows.start < rows.stop and cols.start < cols.stop:
                world_mod.first_hit(box, position, [i[rows, cols] for i in inv], depth[rows, cols])
        depth = depth.reshape(-1)
        finite = np.isfinite(depth)
        if self.noise_stddev > 0.0:
            depth[finite] += self.rng.normal(0.0, self.noise_stddev, finite.sum()) * depth[finite] ** 2
        slant = depth * np.linalg.norm(self.rays, axis=1)
        depth[~finite | (slant < self.min_range) | (slant > self.max_range)] = np.nan
        return (self.rays * depth[:, None]).astype(np.float32)

    def _image_window(self, box, position, r_world_optical):
        """The pixel rows and columns that can see `box` (all of them when it spans the image plane)."""
        corners = np.array(
            [[box[3 * (i & 1)], box[1 + 3 * ((i >> 1) & 1)], box[2 + 3 * ((i >> 2) & 1)]] for i in range(8)]
        )
        optical = (corners - position) @ r_world_optical
        z = optical[:, 2]
        if np.all(z <= 0.0):
            return slice(0, 0), slice(0, 0)
        if np.any(z <= 1e-3):
            return slice(0, self.height), slice(0, self.width)
        u = optical[:, 0] / z * self.fx + self.width / 2.0
        v = optical[:, 1] / z * self.fy + self.height / 2.0
        cols = slice(max(0, int(np.floor(u.min()))), min(self.width, int(np.ceil(u.max())) + 1))
        rows = slice(max(0, int(np.floor(v.min()))), min(self.height, int(np.ceil(v.max())) + 1))
        return rows, cols
