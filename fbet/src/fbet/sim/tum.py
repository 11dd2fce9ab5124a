"""Reading a TUM RGB-D sequence: depth PNGs, their timestamps, ground-truth poses, intrinsics."""
import os
import re

import numpy as np
from PIL import Image


class TumSequence:
    """Frames of a TUM RGB-D sequence, each with the ground-truth pose of its optical frame."""

    def __init__(self, directory, intrinsics_file=None):
        self.directory = directory
        self.intrinsics = read_intrinsics(intrinsics_file or _find_intrinsics(directory))
        depth = _read_table(os.path.join(directory, "depth.txt"))
        poses = _read_table(os.path.join(directory, "groundtruth.txt"))
        if not depth:
            raise ValueError("%s: depth.txt lists no frames" % directory)
        if not poses:
            raise ValueError("%s: groundtruth.txt has no poses" % directory)
        pose_times = np.array([float(p[0]) for p in poses])
        pose_values = np.array([[float(v) for v in p[1:8]] for p in poses])
        self.frames = []
        for stamp, name in ((float(d[0]), d[1]) for d in depth):
            i = int(np.argmin(np.abs(pose_times - stamp)))
            if abs(pose_times[i] - stamp) <= 0.05:  # a pose within 50 ms, as TUM's associate.py
                self.frames.append((stamp, os.path.join(directory, name), pose_values[i]))
        if not self.frames:
            raise ValueError("%s: no depth frame has a ground-truth pose within 50 ms" % directory)

    def __len__(self):
        return len(self.frames)

    def points(self, index, step=1):
        """Points (N x 3 float32, optical frame, NaN for no reading) of frame `index`, every
        `step`-th pixel in each direction; and the image size (width, height) of that cloud."""
        _, path, _ = self.frames[index]
        depth = np.asarray(Image.open(path), dtype=np.float64)[::step, ::step]
        k = self.intrinsics
        h, w = depth.shape
        v, u = np.mgrid[0:h, 0:w] * step
        z = depth / k["depth_factor"]
        z[depth == 0] = np.nan
        xyz = np.stack([(u - k["cx"]) * z / k["fx"], (v - k["cy"]) * z / k["fy"], z], axis=-1)
        return xyz.reshape(-1, 3).astype(np.float32), (w, h)

    def intrinsics_of(self, step=1):
        """(fx, fy, cx, cy) in pixels of the images points() reads with step."""
        k = self.intrinsics
        return k["fx"] / step, k["fy"] / step, k["cx"] / step, k["cy"] / step

    def pose(self, index):
        """(stamp, translation xyz, quaternion xyzw) of the optical frame in the world frame."""
        stamp, _, p = self.frames[index]
        return stamp, p[:3], p[3:7]


def read_intrinsics(path):
    """fx, fy, cx, cy and the depth factor from an OpenCV-style YAML (as TUM3.yaml)."""
    with open(path) as f:
        text = f.read()
    values = {}
    for key, name in (
        ("fx", "Camera.fx"),
        ("fy", "Camera.fy"),
        ("cx", "Camera.cx"),
        ("cy", "Camera.cy"),
        ("depth_factor", "DepthMapFactor"),
    ):
        m = re.search(r"^\s*%s\s*:\s*([-+0-9.eE]+)" % re.escape(name), text, re.M)
        if m is None:
            raise ValueError("%s: no %s" % (path, name))
        values[key] = float(m.group(1))
    return values


def _find_intrinsics(directory):
    names = sorted(n for n in os.listdir(directory) if re.match(r"TUM\d\.yaml$", n))
    if not names:
        raise ValueError("%s: no TUM?.yaml intrinsics file; give one" % directory)
    return os.path.join(directory, names[0])


def _read_table(path):
    with open(path) as f:
        return [line.split() for line in f if line.strip() and not line.startswith("#")]
