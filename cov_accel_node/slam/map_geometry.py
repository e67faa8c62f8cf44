"""The map of the SLAM demo in XYZ, for showing it: inverse-depth features as points with
their 3-sigma uncertainty ellipsoids, and the camera as a pose. No ROS here (the ROS
messages are built in ``slam.markers``).

An inverse-depth feature y = (x, y, z, theta, phi, rho) (Civera's ``hinv``) is the point
p = (x, y, z) + m(theta, phi) / rho. Its 6x6 covariance block P_y maps to the point's 3x3
covariance C = J P_y J' through J = dp/dy (3 x 6):

    dp/d(x, y, z) = I,  dp/dtheta = dm/dtheta / rho,  dp/dphi = dm/dphi / rho,
    dp/drho = -m / rho^2.

The ellipsoid {p + d : d' C^-1 d <= 9} has semi-axes 3 sqrt(lambda_i) along the
eigenvectors v_i of C; its orientation is the rotation whose columns are (v_1, v_2, v_3)
(made proper), as a quaternion (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cov_accel_node.slam.inverse_depth import direction
from cov_accel_node.slam.quaternion import quat_mult
from fpga_sim.shapes import CAMERA_STATE, FEATURE_DIM

SIGMA = 3.0  # ellipsoids at 3 sigma
MIN_RHO = 1e-6  # features with rho below this (at or behind infinity) are not drawn


def point_of(y: np.ndarray) -> np.ndarray:
    """XYZ of inverse-depth features y (n, 6) -> (n, 3)."""
    y = np.atleast_2d(np.asarray(y, dtype=np.float64))
    return y[:, 0:3] + direction(y[:, 3], y[:, 4]) / y[:, 5:6]


def point_jacobian(y: np.ndarray) -> np.ndarray:
    """dp/dy of one inverse-depth feature y (6,) -> (3, 6)."""
    _, _, _, theta, phi, rho = (float(v) for v in y)
    m = direction(theta, phi)
    dm_dtheta = np.array([np.cos(phi) * np.cos(theta), 0.0, -np.cos(phi) * np.sin(theta)])
    dm_dphi = np.array([-np.sin(phi) * np.sin(theta), -np.cos(phi), -np.sin(phi) * np.cos(theta)])
    J = np.zeros((3, 6))
    J[:, 0:3] = np.eye(3)
    J[:, 3] = dm_dtheta / rho
    J[:, 4] = dm_dphi / rho
    J[:, 5] = -m / rho ** 2
    return J


def point_covariance(y: np.ndarray, P_y: np.ndarray) -> np.ndarray:
    """The 3x3 covariance of the point of feature y from its 6x6 block P_y (symmetric)."""
    J = point_jacobian(y)
    C = J @ np.asarray(P_y, dtype=np.float64) @ J.T
    return (C + C.T) / 2


def quaternion_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=np.float64)
    t = np.trace(R)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = [s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = s / 4
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.asarray(q)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def matrix_from_quaternion(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@dataclass(frozen=True)
class Ellipsoid:
    center: np.ndarray  # (3,)
    semi_axes: np.ndarray  # (3,) SIGMA sqrt(eigenvalues), ascending
    axes: np.ndarray  # (3, 3) columns: the unit axis directions (a proper rotation)
    orientation: np.ndarray  # (4,) quaternion (w, x, y, z) of ``axes``
    covariance: np.ndarray  # (3, 3) the point covariance it was made from


def ellipsoid(center: np.ndarray, C: np.ndarray, sigma: float = SIGMA) -> Ellipsoid:
    """The ``sigma`` ellipsoid of covariance C (3x3) around ``center``."""
    eigenvalues, vectors = np.linalg.eigh(C)
    eigenvalues = np.clip(eigenvalues, 0.0, None)  # rounding can make a flat axis negative
    if np.linalg.det(vectors) < 0:
        vectors[:, 2] = -vectors[:, 2]
    return Ellipsoid(np.asarray(center, dtype=np.float64), sigma * np.sqrt(eigenvalues),
                     vectors, quaternion_from_matrix(vectors), np.asarray(C, dtype=np.float64))


@dataclass(frozen=True)
class MapFeatureView:
    point_id: int
    age: int  # frames since the feature was initialised
    ellipsoid: Ellipsoid


def feature_views(x: np.ndarray, P: np.ndarray, point_ids, born, frame: int,
                  sigma: float = SIGMA) -> list[MapFeatureView]:
    """Every drawable feature of the state (x, P): features with rho < MIN_RHO (at or
    beyond infinity) are left out. ``point_ids`` and ``born`` are per feature in state
    order."""
    views = []
    for k, (pid, b) in enumerate(zip(point_ids, born, strict=True)):
        s = CAMERA_STATE + FEATURE_DIM * k
        y = x[s:s + FEATURE_DIM]
        if not (y[5] >= MIN_RHO and np.isfinite(y).all()):
            continue
        C = point_covariance(y, P[s:s + FEATURE_DIM, s:s + FEATURE_DIM])
        views.append(MapFeatureView(int(pid), int(frame - b),
                                    ellipsoid(point_of(y)[0], C, sigma)))
    return views


# The camera looks along its +z; an arrow (ROS marker, Foxglove) points along its +x:
# the arrow's orientation is q_wc (x) (rotation of -90 degrees about y), which takes x to z.
_X_TO_Z = np.array([np.cos(-np.pi / 4), 0.0, np.sin(-np.pi / 4), 0.0])


def camera_arrow_orientation(q_wc: np.ndarray) -> np.ndarray:
    """Orientation (w, x, y, z) of an arrow along the camera's optical axis."""
    return quat_mult(np.asarray(q_wc, dtype=np.float64) / np.linalg.norm(q_wc), _X_TO_Z)


def age_colour(age: int, oldest: int = 12) -> tuple[float, float, float]:
    """RGB of a feature by age: new ones yellow, fading to blue at ``oldest`` frames."""
    f = min(max(age, 0), oldest) / oldest
    return (1.0 - f, 1.0 - 0.6 * f, f)
