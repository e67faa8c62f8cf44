"""CPU baselines of the benchmark, the timing summary and the BLAS report.

* ``conventional_augment`` (fpga_sim.reference): Civera's sequential J P J' in numpy;
* ``block_augment`` (fpga_sim.golden): the block form, elementwise numpy in the RTL's
  exact evaluation order (bit-identical to the engine);
* ``blas_block_augment`` (here): the same block form with BLAS products (``@`` and
  ``np.einsum``); the fastest way to do this job on a CPU with numpy, and only a
  tolerance reference (other summation order, FMA).
"""

from __future__ import annotations

import os
import statistics

import numpy as np

from fpga_sim.shapes import CAMERA_STATE, FEATURE_DIM


def blas_block_augment(P: np.ndarray, dydxv: np.ndarray, dydhd: np.ndarray,
                       padd: np.ndarray) -> np.ndarray:
    """Block form of docs/design.md §1 with BLAS: L = dv Pv, F = (dv P_vv) dv', D = dd Padd dd'."""
    N = P.shape[0]
    n = dydxv.shape[0]
    m = FEATURE_DIM * n
    dv = dydxv.reshape(m, CAMERA_STATE)
    L = dv @ P[:CAMERA_STATE]  # (6n, N)
    F = L[:, :CAMERA_STATE] @ dv.T  # (6n, 6n), every block k, j
    padd_k = np.broadcast_to(padd.reshape(-1, 3, 3), (n, 3, 3))
    D = np.einsum("kij,kjc,klc->kil", dydhd, padd_k, dydhd, optimize=True)
    F4 = F.reshape(n, FEATURE_DIM, n, FEATURE_DIM)
    k = np.arange(n)
    F4[k, :, k, :] += D
    out = np.empty((N + m, N + m))
    out[:N, :N] = P
    out[N:, :N] = L
    out[:N, N:] = L.T
    out[N:, N:] = F
    return out


def summarize_times(times: list[float]) -> dict:
    """Median and spread (min, max, quartiles) of a list of seconds."""
    ts = sorted(times)
    q = statistics.quantiles(ts, n=4) if len(ts) >= 2 else [ts[0]] * 3
    return {"median_s": statistics.median(ts), "min_s": ts[0], "max_s": ts[-1],
            "q1_s": q[0], "q3_s": q[2], "runs": len(ts)}


def blas_info() -> dict:
    """Which BLAS numpy runs here, its threads, and the OpenBLAS variables."""
    info: dict = {"numpy": np.__version__,
                  "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
                  "OPENBLAS_L2_SIZE": os.environ.get("OPENBLAS_L2_SIZE"),
                  "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
                  "cpu_count": os.cpu_count()}
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        info["threadpools"] = "threadpoolctl not installed"
    else:
        info["threadpools"] = [
            {k: p.get(k) for k in ("user_api", "internal_api", "version", "num_threads",
                                   "threading_layer", "architecture")}
            for p in threadpool_info()]
    return info
