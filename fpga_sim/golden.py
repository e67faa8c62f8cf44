"""Golden model of the coprocessor: the block form of docs/design.md §1 in the exact
floating-point evaluation order of docs/design.md §3.

Every dot product starts from +0.0 and adds its terms in increasing index order,
one separately rounded multiply and one separately rounded add per term. numpy's
elementwise float64 ``*`` and ``+`` round exactly like that (no FMA), so this
model is bit-identical to the RTL. Never replace the loops below by ``@``,
``np.dot`` or ``einsum``: those use another order and fused operations.
"""

from __future__ import annotations

import numpy as np

from fpga_sim.shapes import CAMERA_STATE, FEATURE_DIM, as_job_arrays


def _chain(left: np.ndarray, right: np.ndarray, terms: int) -> np.ndarray:
    """sum_t left[..., t] * right[..., t] in index order, starting from +0.0.

    ``left`` and ``right`` are already broadcast so that their last axis is the
    summation index; the result has the broadcast shape without that axis.
    """
    acc = np.zeros(np.broadcast_shapes(left.shape[:-1], right.shape[:-1]), dtype=np.float64)
    for t in range(terms):
        acc = acc + left[..., t] * right[..., t]
    return acc


def feature_rows(P: np.ndarray, dydxv: np.ndarray) -> np.ndarray:
    """L_k = dv_k * Pv for every feature: shape (n, 6, N)."""
    pv = P[:CAMERA_STATE, :]  # (13, N)
    # L[k, i, c] = sum_j dv[k, i, j] * Pv[j, c]
    return _chain(dydxv[:, :, None, :], pv.T[None, None, :, :], CAMERA_STATE)


def new_feature_block(L: np.ndarray, dydxv: np.ndarray, dydhd: np.ndarray,
                      padd: np.ndarray) -> np.ndarray:
    """The (6n, 6n) block of the new features, lower triangle computed, mirrored."""
    n = dydxv.shape[0]
    lv = L[:, :, :CAMERA_STATE]  # dv_k * P_vv, (n, 6, 13)
    # F[k, i, j, l] = sum_c L_k[i, c] * dv_j[l, c]
    F = _chain(lv[:, :, None, None, :], dydxv[None, None, :, :, :], CAMERA_STATE)
    # T_k[i, c] = sum_j dd_k[i, j] * Padd_k[j, c];  D_k[i, l] = sum_c T_k[i, c] * dd_k[l, c]
    padd_k = np.broadcast_to(padd, (n, 3, 3))
    T = _chain(dydhd[:, :, None, :], np.swapaxes(padd_k, 1, 2)[:, None, :, :], 3)
    D = _chain(T[:, :, None, :], dydhd[:, None, :, :], 3)
    k = np.arange(n)
    F[k, :, k, :] = F[k, :, k, :] + D
    block = F.reshape(6 * n, 6 * n)
    # Only the lower triangle is computed by the hardware; the upper one is its
    # mirror, so the result is exactly symmetric. np.where, not tril + tril.T,
    # because adding the zero triangle would turn -0.0 into +0.0.
    rows, cols = np.indices(block.shape)
    return np.where(rows >= cols, block, block.T)


def block_augment(P, dydxv, dydhd, padd) -> np.ndarray:
    """Augmented covariance (N+6n, N+6n), bit-identical to the RTL engine.

    P (N, N); dydxv (n, 6, 13); dydhd (n, 6, 3); padd (3, 3) shared or (n, 3, 3)
    per feature (flat arrays of 9 or 9n values accepted too).
    """
    P, dydxv, dydhd, padd = as_job_arrays(P, dydxv, dydhd, padd)
    N = P.shape[0]
    n = dydxv.shape[0]
    out = np.empty((N + FEATURE_DIM * n, N + FEATURE_DIM * n), dtype=np.float64)
    out[:N, :N] = P
    L = feature_rows(P, dydxv).reshape(FEATURE_DIM * n, N)
    out[N:, :N] = L
    out[:N, N:] = L.T
    out[N:, N:] = new_feature_block(L.reshape(n, FEATURE_DIM, N), dydxv, dydhd, padd)
    return out
