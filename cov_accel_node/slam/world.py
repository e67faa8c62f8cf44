"""The simulated world of the SLAM demo: random 3D points and a camera that moves
forward with a gentle sway, observed through Civera's camera model."""

from __future__ import annotations

import math

import numpy as np

from cov_accel_node.slam.camera import Camera
from cov_accel_node.slam.inverse_depth import q2r
from cov_accel_node.slam.quaternion import quat_mult


class World:
    """Random points in a box ahead of a camera that moves forward with a gentle sway.
    Camera frame as Civera's: z forward, x right, y down; world y is down too."""

    def __init__(self, seed: int = 0, points: int = 6000, speed: float = 1.0):
        rng = np.random.default_rng(seed)
        self.speed = speed
        self.points = np.column_stack([rng.uniform(-4, 4, points), rng.uniform(-3, 3, points),
                                       rng.uniform(1.0, 25.0, points)])

    def pose(self, t: float):
        """True camera state x_v (13) at time t: position, quaternion, v_w, w_c."""
        def position(s):
            return np.array([0.6 * math.sin(0.5 * s), 0.15 * math.sin(0.9 * s), self.speed * s])

        def yaw(s):
            return 0.12 * math.sin(0.4 * s)

        def roll(s):
            return 0.05 * math.sin(0.7 * s)

        def quat(s):
            qy = np.array([math.cos(yaw(s) / 2), 0.0, math.sin(yaw(s) / 2), 0.0])
            qz = np.array([math.cos(roll(s) / 2), 0.0, 0.0, math.sin(roll(s) / 2)])
            return quat_mult(qy, qz)

        h = 1e-5
        v = (position(t + h) - position(t - h)) / (2 * h)
        q = quat(t)
        dq = (quat(t + h) - quat(t - h)) / (2 * h)
        # q_dot = 1/2 q (x) (0, w_c)  =>  w_c = 2 vec(conj(q) (x) q_dot)
        conj = q * np.array([1.0, -1.0, -1.0, -1.0])
        w = 2 * quat_mult(conj, dq)[1:]
        return np.concatenate([position(t), q, v, w])

    def observe(self, x_v: np.ndarray, camera: Camera, margin: float = 8.0,
                min_depth: float = 0.5):
        """Distorted pixels of the visible points from the true pose: (ids, uvd)."""
        R = q2r(x_v[3:7])
        p_c = (self.points - x_v[0:3]) @ R  # R' (p - r), row by row
        ahead = p_c[:, 2] > min_depth
        ids = np.flatnonzero(ahead)
        uvu = camera.project(p_c[ids])
        # keep away from where the distortion model folds over: the undistorted point must
        # stay within a generous box before distorting
        sane = ((np.abs(uvu[:, 0] - camera.cx) < 2 * camera.n_cols)
                & (np.abs(uvu[:, 1] - camera.cy) < 2 * camera.n_rows))
        ids, uvu = ids[sane], uvu[sane]
        uvd = camera.distort(uvu)
        inside = camera.in_image(uvd, margin)
        return ids[inside], uvd[inside]
