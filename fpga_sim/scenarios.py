"""Realistic random feature-initialisation jobs (docs/design.md §1), for the demo
client, the benchmarks and the tests.

* the prior P is symmetric positive definite, camera block first, with m
  features already in the map;
* each dydxv block follows Civera's inverse-depth model: columns 0..6 (position
  and quaternion) are non-zero, columns 7..12 (v and w) are exactly zero;
* dydhd is dense; Padd is diag(1, 1, 1) (pixel variance 1 px^2, unit inverse
  depth variance) shared by all features unless asked otherwise.
"""

from __future__ import annotations

import numpy as np

from fpga_sim.shapes import CAMERA_STATE, FEATURE_DIM, MEASUREMENT_DIM
from fpga_sim.validation import Job


def spd_prior(rng: np.random.Generator, state_dim: int) -> np.ndarray:
    """A well-conditioned symmetric positive definite covariance, exactly symmetric."""
    a = rng.standard_normal((state_dim, state_dim)) / np.sqrt(state_dim)
    p = a @ a.T + 0.1 * np.eye(state_dim)
    return 0.5 * (p + p.T)


def civera_jacobians(rng: np.random.Generator, num_features: int):
    """dydxv (n, 6, 13) with columns 7..12 zero and dydhd (n, 6, 3)."""
    dydxv = np.zeros((num_features, FEATURE_DIM, CAMERA_STATE))
    # position rows: identity on r_wc; angles and inverse depth depend on q_wc
    dydxv[:, 0:3, 0:3] = np.eye(3)
    dydxv[:, 3:5, 3:7] = rng.standard_normal((num_features, 2, 4))
    dydhd = np.zeros((num_features, FEATURE_DIM, MEASUREMENT_DIM))
    dydhd[:, 3:5, 0:2] = rng.standard_normal((num_features, 2, 2)) * 1e-3  # rad per pixel
    dydhd[:, 5, 2] = 1.0  # rho is the initial inverse depth itself
    return dydxv, dydhd


def random_scenario(rng: np.random.Generator, map_features: int, num_features: int,
                    per_feature_padd: bool = False, dense: bool = False) -> Job:
    """A job with ``map_features`` features already in P and ``num_features`` new ones.

    ``dense`` fills every entry of the Jacobians (all 13 columns of dydxv), which
    exercises every multiplication of the engine rather than Civera's sparsity.
    """
    state_dim = CAMERA_STATE + FEATURE_DIM * map_features
    P = spd_prior(rng, state_dim)
    if dense:
        dydxv = rng.standard_normal((num_features, FEATURE_DIM, CAMERA_STATE))
        dydhd = rng.standard_normal((num_features, FEATURE_DIM, MEASUREMENT_DIM))
    else:
        dydxv, dydhd = civera_jacobians(rng, num_features)
    if per_feature_padd:
        d = rng.uniform(0.5, 2.0, (num_features, 3))
        padd = np.zeros((num_features, 3, 3))
        padd[:, [0, 1, 2], [0, 1, 2]] = d
    else:
        padd = np.eye(3)
    return Job(P, dydxv, dydhd, padd)


def bridge_job(rng: np.random.Generator, state_dim: int, num_features: int,
               per_feature_padd: bool = False):
    """(P, dydxv, dydhd, padd) for the bridge benchmark and tests: an SPD prior, dense
    Jacobians with Civera's zero dv columns 7..12, Padd diag(1, 1, 0.25) or per feature."""
    N, n = state_dim, num_features
    a = rng.standard_normal((N, N))
    P = a @ a.T / N + 0.1 * np.eye(N)
    P = (P + P.T) / 2
    dydxv = rng.standard_normal((n, FEATURE_DIM, CAMERA_STATE))
    dydxv[:, :, 7:] = 0.0
    dydhd = rng.standard_normal((n, FEATURE_DIM, MEASUREMENT_DIM))
    if per_feature_padd:
        d = rng.uniform(0.5, 2.0, size=(n, MEASUREMENT_DIM))
        padd = np.stack([np.diag(v) for v in d])
    else:
        padd = np.diag([1.0, 1.0, 0.25])
    return P, dydxv, dydhd, padd
