"""Random inputs shaped like monocular EKF SLAM jobs, shared by the model tests."""

import numpy as np


def spd_prior(rng: np.random.Generator, state_dim: int) -> np.ndarray:
    """A random symmetric positive-definite covariance, exactly symmetric."""
    a = rng.standard_normal((state_dim, state_dim))
    p = a @ a.T / state_dim + 0.1 * np.eye(state_dim)
    return (p + p.T) / 2


def civera_jacobians(rng: np.random.Generator, n: int):
    """dydxv with Civera's zero columns (v and w), dydhd, and a shared Padd."""
    dydxv = rng.standard_normal((n, 6, 13))
    dydxv[:, :, 7:] = 0.0
    dydhd = rng.standard_normal((n, 6, 3))
    padd = np.diag([1.0, 1.0, 1.0])
    return dydxv, dydhd, padd
