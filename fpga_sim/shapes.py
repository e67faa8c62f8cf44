"""Array shapes shared by the models, the bridge and the node."""

from __future__ import annotations

import numpy as np

CAMERA_STATE = 13  # r_wc 3, q_wc 4, v_w 3, w_c 3
FEATURE_DIM = 6  # inverse-depth feature (x, y, z, theta, phi, rho)
MEASUREMENT_DIM = 3  # (u, v, rho): the columns of dydhd and the size of Padd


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
