"""Inverse-depth feature initialisation (Civera, Davison, Montiel 2008) and its Jacobians.

For a distorted pixel ``h_d = (u_d, v_d)`` seen from the camera state
``x_v = (r_wc 3, q_wc 4, v_w 3, w_c 3)`` (quaternion scalar first, as in Civera's code),

    h_u   = undistort(h_d)                          (camera.Camera.undistort)
    h_c   = ((u_u - Cx) / fku, (v_u - Cy) / fkv, 1)  (ray in the camera frame)
    g_w   = R(q_wc) h_c                              (ray in the world frame)
    theta = atan2(g_x, g_z),  phi = atan2(-g_y, sqrt(g_x^2 + g_z^2))
    y     = (r_wc, theta, phi, rho0)

``R(q)`` is the rotation matrix written as the quadratic form of the quaternion
*without* normalising it (``q2r`` in Civera's code), so ``dy/dq`` is the derivative of
that expression (``dRq_times_a_by_dq``), valid for any q, unit or not.

This is ``hinv`` and the Jacobians of ``add_a_feature_covariance_inverse_depth``,
vectorised over the n features of one frame.
"""

from __future__ import annotations

import numpy as np

from cov_accel_node.slam.camera import Camera
from fpga_sim.shapes import CAMERA_STATE, FEATURE_DIM


def q2r(q) -> np.ndarray:
    """Rotation matrix of the quaternion (q0, qx, qy, qz), not normalised (Civera's q2r)."""
    q0, qx, qy, qz = (float(v) for v in q)
    return np.array([
        [q0 * q0 + qx * qx - qy * qy - qz * qz, 2 * (qx * qy - q0 * qz), 2 * (qz * qx + q0 * qy)],
        [2 * (qx * qy + q0 * qz), q0 * q0 - qx * qx + qy * qy - qz * qz, 2 * (qy * qz - q0 * qx)],
        [2 * (qz * qx - q0 * qy), 2 * (qy * qz + q0 * qx), q0 * q0 - qx * qx - qy * qy + qz * qz],
    ])


def dR_by_dq(q) -> np.ndarray:
    """dR/dq_i for i = 0..3: shape (4, 3, 3). R is linear in each q_i's square and products,
    so these are the matrices of Civera's dR_by_dq0 .. dR_by_dqz."""
    q0, qx, qy, qz = (float(v) for v in q)
    return 2.0 * np.array([
        [[q0, -qz, qy], [qz, q0, -qx], [-qy, qx, q0]],
        [[qx, qy, qz], [qy, -qx, -q0], [qz, q0, -qx]],
        [[-qy, qx, q0], [qx, qy, qz], [-q0, qz, -qy]],
        [[-qz, -q0, qx], [q0, -qz, qy], [qx, qy, qz]],
    ])


def dRq_times_a_by_dq(q, a) -> np.ndarray:
    """d(R(q) a)/dq for each vector a (n, 3): shape (n, 3, 4)."""
    a = np.atleast_2d(np.asarray(a, dtype=np.float64))
    dR = dR_by_dq(q)  # (4, 3, 3)
    # out[k, i, j] = sum_l dR[j, i, l] a[k, l]
    return np.einsum("jil,kl->kij", dR, a)


def _angles_and_derivatives(g_w: np.ndarray):
    """theta, phi of world rays g_w (n, 3) and d(theta, phi)/d g_w, shape (n, 2, 3)."""
    gx, gy, gz = g_w[:, 0], g_w[:, 1], g_w[:, 2]
    theta = np.arctan2(gx, gz)
    rxz2 = gx * gx + gz * gz
    rxz = np.sqrt(rxz2)
    phi = np.arctan2(-gy, rxz)
    norm2 = rxz2 + gy * gy
    d = np.zeros((g_w.shape[0], 2, 3))
    d[:, 0, 0] = gz / rxz2
    d[:, 0, 2] = -gx / rxz2
    d[:, 1, 0] = gx * gy / (norm2 * rxz)
    d[:, 1, 1] = -rxz / norm2
    d[:, 1, 2] = gz * gy / (norm2 * rxz)
    return theta, phi, d


def inverse_depth_features(uv, x_v, camera: Camera | None = None, rho0: float | None = None):
    """Initialise n inverse-depth features from n distorted pixels seen in one frame.

    uv: (n, 2) distorted pixel measurements (u_d, v_d); x_v: the 13-value camera state;
    camera: a ``Camera`` (Civera's defaults when None); rho0: the initial inverse depth
    (``camera.rho0`` when None).

    Returns ``(y, dydxv, dydhd)``: y (n, 6) = (r_wc, theta, phi, rho0) per feature,
    dydxv (n, 6, 13) = dy/dx_v (columns of v_w and w_c are zero), and
    dydhd (n, 6, 3) = dy/d(u_d, v_d, rho) through the undistortion Jacobian.
    """
    camera = Camera() if camera is None else camera
    rho0 = camera.rho0 if rho0 is None else float(rho0)
    uv = np.asarray(uv, dtype=np.float64)
    if uv.ndim != 2 or uv.shape[1] != 2:
        raise ValueError(f"uv must have shape (n, 2), got {uv.shape}")
    x_v = np.asarray(x_v, dtype=np.float64).reshape(-1)
    if x_v.shape[0] != CAMERA_STATE:
        raise ValueError(f"x_v must hold {CAMERA_STATE} values, got {x_v.shape[0]}")
    n = uv.shape[0]
    r_wc, q_wc = x_v[0:3], x_v[3:7]

    h_u = camera.undistort(uv)
    h_c = camera.ray(h_u)  # (n, 3)
    R = q2r(q_wc)
    g_w = h_c @ R.T  # row k is R h_c[k]
    theta, phi, dangles_dgw = _angles_and_derivatives(g_w)

    y = np.empty((n, FEATURE_DIM))
    y[:, 0:3] = r_wc
    y[:, 3] = theta
    y[:, 4] = phi
    y[:, 5] = rho0

    # dy/dx_v: identity on r_wc, the angles through R(q) h_c, zeros for v_w and w_c.
    dydxv = np.zeros((n, FEATURE_DIM, CAMERA_STATE))
    dydxv[:, 0:3, 0:3] = np.eye(3)
    dgw_dq = dRq_times_a_by_dq(q_wc, h_c)  # (n, 3, 4)
    dydxv[:, 3:5, 3:7] = np.matmul(dangles_dgw, dgw_dq)

    # dy/dh_d: angles <- g_w <- h_c (R) <- h_u (1/fku, 1/fkv) <- h_d (undistortion); rho direct.
    dgc_dhu = np.array([[1.0 / camera.fku, 0.0], [0.0, 1.0 / camera.fkv], [0.0, 0.0]])
    dhu_dhd = camera.undistort_jacobian(uv)  # (n, 2, 2)
    dydhd = np.zeros((n, FEATURE_DIM, 3))
    dydhd[:, 3:5, 0:2] = np.matmul(np.matmul(dangles_dgw, R @ dgc_dhu), dhu_dhd)
    dydhd[:, 5, 2] = 1.0
    return y, dydxv, dydhd


def feature_points(y: np.ndarray) -> np.ndarray:
    """World points of inverse-depth features (n, 6): r + m(theta, phi) / rho, shape (n, 3)."""
    y = np.atleast_2d(y)
    return y[:, 0:3] + direction(y[:, 3], y[:, 4]) / y[:, 5:6]


def direction(theta, phi) -> np.ndarray:
    """Unit ray m(theta, phi) = (cos phi sin theta, -sin phi, cos phi cos theta): (n, 3)."""
    theta, phi = np.asarray(theta), np.asarray(phi)
    return np.stack([np.cos(phi) * np.sin(theta), -np.sin(phi), np.cos(phi) * np.cos(theta)],
                    axis=-1)
