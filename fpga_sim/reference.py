"""Civera's conventional feature initialisation, the tolerance reference.

Per feature k: J = [[I_N, 0], [dv_k 0 ... 0, dd_k]] and P <- J blkdiag(P, Padd_k) J'.
Plain numpy products (BLAS); it shares no code with the golden model on purpose.
"""

from __future__ import annotations

import numpy as np

from fpga_sim.shapes import CAMERA_STATE, FEATURE_DIM, MEASUREMENT_DIM, as_job_arrays


def conventional_augment(P, dydxv, dydhd, padd) -> np.ndarray:
    """Sequential J P J' over the new features: the (N+6n, N+6n) result."""
    P, dydxv, dydhd, padd = as_job_arrays(P, dydxv, dydhd, padd)
    n = dydxv.shape[0]
    padd_k = np.broadcast_to(padd, (n, MEASUREMENT_DIM, MEASUREMENT_DIM))
    cov = P.copy()
    for k in range(n):
        size = cov.shape[0]
        J = np.zeros((size + FEATURE_DIM, size + MEASUREMENT_DIM))
        J[:size, :size] = np.eye(size)
        J[size:, :CAMERA_STATE] = dydxv[k]
        J[size:, size:] = dydhd[k]
        extended = np.zeros((size + MEASUREMENT_DIM, size + MEASUREMENT_DIM))
        extended[:size, :size] = cov
        extended[size:, size:] = padd_k[k]
        cov = J @ extended @ J.T
    return cov
