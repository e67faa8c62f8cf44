"""Civera's monocular camera model (pinhole plus two-parameter radial distortion).

The defaults are those of Civera's EKF_monoSLAM_1pRANSAC MATLAB code
(``initialize_cam``): a 320 x 240 image, pixel size d = 0.0112 mm, focal length
f = 2.1735 mm, principal point (1.7945 / d, 1.4433 / d) px, k1 = 0.06333, k2 = 0.0139.

Distortion follows Davison, Gonzalez Cid and Kita (IAV 2004), as in that code:
the model is written as an *undistortion* of a distorted pixel (u_d, v_d),

    r   = d * sqrt((u_d - Cx)^2 + (v_d - Cy)^2)            (mm)
    u_u = Cx + (u_d - Cx) (1 + k1 r^2 + k2 r^4)            (same for v)

and distortion is its inverse, found by Newton iteration on the radius.
Camera frame: z along the optical axis, x to the right, y down the image.
All functions take and return arrays of n points, shape (n, 2) or (n, 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PIXEL_SIZE_MM = 0.0112


@dataclass(frozen=True)
class Camera:
    """Intrinsics, distortion and the feature-initialisation noise of Civera's code."""

    n_cols: int = 320
    n_rows: int = 240
    d: float = PIXEL_SIZE_MM  # pixel size (mm), same in x and y
    f: float = 2.1735  # focal length (mm)
    cx: float = 1.7945 / PIXEL_SIZE_MM  # principal point (px)
    cy: float = 1.4433 / PIXEL_SIZE_MM
    k1: float = 0.06333  # radial distortion (mm^-2)
    k2: float = 0.0139  # (mm^-4)
    std_pxl: float = 1.0  # image noise (px)
    rho0: float = 1.0  # initial inverse depth (1/m)
    std_rho: float = 1.0  # its standard deviation (1/m)

    @property
    def fku(self) -> float:
        """Focal length in pixels along u, K[0, 0]."""
        return self.f / self.d

    @property
    def fkv(self) -> float:
        """Focal length in pixels along v, K[1, 1]."""
        return self.f / self.d

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fku, 0.0, self.cx], [0.0, self.fkv, self.cy], [0.0, 0.0, 1.0]])

    def padd(self) -> np.ndarray:
        """Noise of (u, v, rho) for a new feature: diag(std_pxl^2, std_pxl^2, std_rho^2)."""
        return np.diag([self.std_pxl ** 2, self.std_pxl ** 2, self.std_rho ** 2])

    # -- distortion -----------------------------------------------------------------

    def undistort(self, uvd) -> np.ndarray:
        """Distorted pixels (n, 2) -> undistorted pixels (n, 2)."""
        uvd = np.atleast_2d(np.asarray(uvd, dtype=np.float64))
        du = uvd[:, 0] - self.cx
        dv = uvd[:, 1] - self.cy
        r2 = (self.d * du) ** 2 + (self.d * dv) ** 2
        factor = 1.0 + self.k1 * r2 + self.k2 * r2 * r2
        return np.stack([self.cx + du * factor, self.cy + dv * factor], axis=1)

    def undistort_jacobian(self, uvd) -> np.ndarray:
        """d(u_u, v_u) / d(u_d, v_d) for each point: shape (n, 2, 2) (jacob_undistor_fm)."""
        uvd = np.atleast_2d(np.asarray(uvd, dtype=np.float64))
        du = uvd[:, 0] - self.cx
        dv = uvd[:, 1] - self.cy
        r2 = (self.d * du) ** 2 + (self.d * dv) ** 2
        factor = 1.0 + self.k1 * r2 + self.k2 * r2 * r2
        dfactor_dr2 = self.k1 + 2.0 * self.k2 * r2
        # d r2 / d u_d = 2 d^2 du,  d r2 / d v_d = 2 d^2 dv
        dr2_du = 2.0 * self.d * self.d * du
        dr2_dv = 2.0 * self.d * self.d * dv
        jac = np.empty((uvd.shape[0], 2, 2))
        jac[:, 0, 0] = factor + du * dfactor_dr2 * dr2_du
        jac[:, 0, 1] = du * dfactor_dr2 * dr2_dv
        jac[:, 1, 0] = dv * dfactor_dr2 * dr2_du
        jac[:, 1, 1] = factor + dv * dfactor_dr2 * dr2_dv
        return jac

    def distort(self, uvu, iterations: int = 10) -> np.ndarray:
        """Undistorted pixels (n, 2) -> distorted pixels (n, 2) (distort_fm: Newton on r_d)."""
        uvu = np.atleast_2d(np.asarray(uvu, dtype=np.float64))
        xu = (uvu[:, 0] - self.cx) * self.d
        yu = (uvu[:, 1] - self.cy) * self.d
        ru = np.sqrt(xu * xu + yu * yu)
        rd = ru / (1.0 + self.k1 * ru ** 2 + self.k2 * ru ** 4)
        for _ in range(iterations):
            f = rd + self.k1 * rd ** 3 + self.k2 * rd ** 5 - ru
            f_prime = 1.0 + 3.0 * self.k1 * rd ** 2 + 5.0 * self.k2 * rd ** 4
            rd = rd - f / f_prime
        factor = 1.0 + self.k1 * rd ** 2 + self.k2 * rd ** 4
        return np.stack([xu / factor / self.d + self.cx, yu / factor / self.d + self.cy], axis=1)

    # -- projection -----------------------------------------------------------------

    def project(self, points_c) -> np.ndarray:
        """Points in the camera frame (n, 3), z > 0 -> undistorted pixels (n, 2)."""
        p = np.atleast_2d(np.asarray(points_c, dtype=np.float64))
        return np.stack([self.cx + self.fku * p[:, 0] / p[:, 2],
                         self.cy + self.fkv * p[:, 1] / p[:, 2]], axis=1)

    def ray(self, uvu) -> np.ndarray:
        """Undistorted pixels (n, 2) -> camera-frame rays (x, y, 1), shape (n, 3)."""
        uvu = np.atleast_2d(np.asarray(uvu, dtype=np.float64))
        return np.stack([(uvu[:, 0] - self.cx) / self.fku, (uvu[:, 1] - self.cy) / self.fkv,
                         np.ones(uvu.shape[0])], axis=1)

    def in_image(self, uvd, margin: float = 0.0) -> np.ndarray:
        """Boolean mask of the distorted pixels that fall inside the image (with a margin)."""
        uvd = np.atleast_2d(np.asarray(uvd, dtype=np.float64))
        return ((uvd[:, 0] >= margin) & (uvd[:, 0] <= self.n_cols - 1 - margin)
                & (uvd[:, 1] >= margin) & (uvd[:, 1] <= self.n_rows - 1 - margin))
