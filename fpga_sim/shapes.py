"""Array shapes and job limits shared by the models, the bridge, the node and the RTL build.

The one home of the camera-state size and of the limits: ``Limits.max_n`` and
``Limits.max_state`` carry the names of the engine's ``MAX_N`` and ``MAX_STATE``
parameters, and the node's ``max_n`` / ``max_state`` parameters set them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CAMERA_STATE = 13  # r_wc 3, q_wc 4, v_w 3, w_c 3
FEATURE_DIM = 6  # inverse-depth feature (x, y, z, theta, phi, rho)
MEASUREMENT_DIM = 3  # (u, v, rho): the columns of dydhd and the size of Padd

DEFAULT_MAX_N = 64  # new features in one job
DEFAULT_MAX_STATE = 613  # prior state dimension N: the camera and a 100-feature map


@dataclass(frozen=True)
class Limits:
    """What one job may hold; the engine is built with MAX_N = max_n, MAX_STATE = max_state."""

    max_n: int = DEFAULT_MAX_N  # n, new features
    max_state: int = DEFAULT_MAX_STATE  # N, prior state dimension
    symmetry_rtol: float = 1e-9  # |P - P'| allowed, relative to max |P|


def as_job_arrays(P, dydxv, dydhd, padd):
    """Return float64 arrays shaped (N, N), (n, 6, 13), (n, 6, 3) and Padd as
    (3, 3) when shared or (n, 3, 3) when per feature.

    Only reshapes; checking the values is the job of ``fpga_sim.validation``.
    """
    P = np.asarray(P, dtype=np.float64)
    dydxv = np.asarray(dydxv, dtype=np.float64)
    n = dydxv.size // (FEATURE_DIM * CAMERA_STATE)
    dydxv = dydxv.reshape(n, FEATURE_DIM, CAMERA_STATE)
    dydhd = np.asarray(dydhd, dtype=np.float64).reshape(n, FEATURE_DIM, MEASUREMENT_DIM)
    padd = np.asarray(padd, dtype=np.float64)
    if padd.size == MEASUREMENT_DIM * MEASUREMENT_DIM:
        padd = padd.reshape(MEASUREMENT_DIM, MEASUREMENT_DIM)
    else:
        padd = padd.reshape(n, MEASUREMENT_DIM, MEASUREMENT_DIM)
    if P.ndim == 1:
        side = int(round(np.sqrt(P.size)))
        P = P.reshape(side, side)
    return P, dydxv, dydhd, padd
