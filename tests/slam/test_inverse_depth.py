"""Inverse-depth initialisation: Jacobians against central finite differences, the camera
model (undistortion Jacobian, distortion as its inverse) and Civera's formulas."""

import numpy as np
import pytest

from cov_accel_node.slam.camera import Camera
from cov_accel_node.slam.inverse_depth import (
    feature_points,
    inverse_depth_features,
    q2r,
)

CAM = Camera()


def _relative_error(analytic, numeric):
    """max |A - N| / max |A|: the relative error of a Jacobian block."""
    scale = np.max(np.abs(analytic))
    return float(np.max(np.abs(analytic - numeric)) / scale)


def _central(fun, x, step):
    """Central differences of fun (returns an array) with respect to each entry of x."""
    x = np.asarray(x, dtype=np.float64)
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e.flat[i] = step
        cols.append((fun(x + e) - fun(x - e)) / (2 * step))
    return np.stack(cols, axis=-1)


def _sample(rng, n, unit_quaternion=True):
    uv = np.column_stack([rng.uniform(5, CAM.n_cols - 5, n), rng.uniform(5, CAM.n_rows - 5, n)])
    q = rng.standard_normal(4)
    q /= np.linalg.norm(q)
    if not unit_quaternion:
        q *= rng.uniform(0.5, 2.0)
    x_v = np.concatenate([rng.uniform(-2, 2, 3), q, rng.standard_normal(6)])
    return uv, x_v


@pytest.mark.parametrize("unit", [True, False], ids=["unit-q", "non-unit-q"])
@pytest.mark.parametrize("seed", range(5))
def test_dydxv_matches_finite_differences(seed, unit):
    rng = np.random.default_rng(seed)
    uv, x_v = _sample(rng, 12, unit_quaternion=unit)
    _, dydxv, _ = inverse_depth_features(uv, x_v, CAM, 1.0)
    numeric = _central(lambda x: inverse_depth_features(uv, x, CAM, 1.0)[0], x_v, 1e-6)
    assert numeric.shape == dydxv.shape == (12, 6, 13)
    for k in range(12):
        assert _relative_error(dydxv[k], numeric[k]) < 1e-6
    assert np.all(dydxv[:, :, 7:] == 0.0), "v_w and w_c do not enter a new feature"


@pytest.mark.parametrize("seed", range(5))
def test_dydhd_matches_finite_differences(seed):
    rng = np.random.default_rng(100 + seed)
    uv, x_v = _sample(rng, 12)
    _, _, dydhd = inverse_depth_features(uv, x_v, CAM, 1.0)
    for k in range(12):
        def fun(h, k=k):
            return inverse_depth_features(h[None, 0:2], x_v, CAM, h[2])[0][0]
        numeric = _central(fun, np.array([uv[k, 0], uv[k, 1], 1.0]), 1e-4)
        assert _relative_error(dydhd[k], numeric) < 1e-6
        assert _relative_error(dydhd[k, 3:5, 0:2], numeric[3:5, 0:2]) < 1e-6


def test_undistortion_jacobian_and_distortion_inverse():
    rng = np.random.default_rng(3)
    uvd = np.column_stack([rng.uniform(0, 319, 50), rng.uniform(0, 239, 50)])
    jac = CAM.undistort_jacobian(uvd)
    for k in range(50):
        numeric = _central(lambda h: CAM.undistort(h[None])[0], uvd[k], 1e-4)
        assert _relative_error(jac[k], numeric) < 1e-6
    # distort is the inverse of undistort (Newton on the radius, as distort_fm)
    assert np.max(np.abs(CAM.distort(CAM.undistort(uvd)) - uvd)) < 1e-9


def test_civera_camera_defaults():
    assert (CAM.n_cols, CAM.n_rows) == (320, 240)
    assert CAM.fku == pytest.approx(2.1735 / 0.0112)
    assert CAM.cx == pytest.approx(1.7945 / 0.0112) and CAM.cy == pytest.approx(1.4433 / 0.0112)
    assert (CAM.k1, CAM.k2) == (0.06333, 0.0139)
    assert np.array_equal(CAM.padd(), np.diag([1.0, 1.0, 1.0]))
    # the undistortion formula of the issue, at one point, by hand
    ud, vd = 300.0, 20.0
    r = 0.0112 * np.hypot(ud - CAM.cx, vd - CAM.cy)
    factor = 1 + 0.06333 * r ** 2 + 0.0139 * r ** 4
    assert np.allclose(CAM.undistort([[ud, vd]]),
                       [[CAM.cx + (ud - CAM.cx) * factor, CAM.cy + (vd - CAM.cy) * factor]])


def test_feature_lies_on_the_observed_ray():
    """The point r + m / rho projects back onto the measured (distorted) pixel for any rho."""
    rng = np.random.default_rng(11)
    uv, x_v = _sample(rng, 20)
    for rho in (0.1, 1.0, 3.0):
        y, _, _ = inverse_depth_features(uv, x_v, CAM, rho)
        assert np.all(y[:, 5] == rho) and np.all(y[:, 0:3] == x_v[0:3])
        p_w = feature_points(y)
        R = q2r(x_v[3:7])
        p_c = (p_w - x_v[0:3]) @ R  # R' (p - r) for each row (R is a rotation for unit q)
        assert np.all(p_c[:, 2] > 0)
        back = CAM.distort(CAM.project(p_c))
        assert np.max(np.abs(back - uv)) < 1e-6


def test_rejects_bad_shapes():
    with pytest.raises(ValueError):
        inverse_depth_features(np.zeros((3, 3)), np.zeros(13))
    with pytest.raises(ValueError):
        inverse_depth_features(np.zeros((3, 2)), np.zeros(12))
