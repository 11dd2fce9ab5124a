"""The error of a MAV's pose estimate, for simulating a SLAM or odometry front end: the estimate
is the true pose plus an offset that drifts (a random walk in x, y, z and yaw) and, in what is
published, a white jitter per frame. The map is built from the estimate; the MAV flies, sees and
collides where it truly is. numpy in, numpy out."""
import numpy as np


class PoseError:
    def __init__(
        self, drift_m=0.0, drift_yaw_rad=0.0, noise_m=0.0, noise_yaw_rad=0.0, seed=0, drift_z_m=None
    ):
        """drift_*: standard deviation of the random walk per square root of a second (m/sqrt(s),
        rad/sqrt(s)), drift_m in x and y, and in z too unless drift_z_m is given (0: an estimate
        whose height does not drift, as with a range finder or barometer fused in); noise_*:
        standard deviation of the jitter (m, rad)."""
        drift_z_m = drift_m if drift_z_m is None else drift_z_m
        values = np.array([drift_m, drift_z_m, drift_yaw_rad, noise_m, noise_yaw_rad], dtype=float)
        if not np.all(np.isfinite(values)) or np.any(values < 0.0):
            raise ValueError(
                "pose error standard deviations must be finite and >= 0, got %s" % values.tolist()
            )
        self.drift = np.array([drift_m, drift_m, drift_z_m, drift_yaw_rad])
        self.noise = np.array([noise_m] * 3 + [noise_yaw_rad])
        self.rng = np.random.default_rng([seed, 1])  # a stream apart from the depth noise's
        self.offset = np.zeros(4)  # estimate - truth: x, y, z (m), yaw (rad)

    def step(self, dt):
        """Lets the offset drift for dt seconds."""
        if self.drift.any():
            self.offset += self.rng.normal(0.0, 1.0, 4) * self.drift * np.sqrt(dt)

    def true_pose(self, estimate):
        return np.asarray(estimate, dtype=float) - self.offset

    def published(self, estimate):
        """The estimate as reported, with this frame's jitter."""
        estimate = np.asarray(estimate, dtype=float)
        return estimate + self.rng.normal(0.0, 1.0, 4) * self.noise if self.noise.any() else estimate
