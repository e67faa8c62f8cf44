"""Random jobs and exact comparison for the bridge tests."""

from __future__ import annotations

import numpy as np

from fpga_sim import Limits, block_augment

SMALL_LIMITS = Limits(max_features=16, max_state_dim=133)


def random_job(rng: np.random.Generator, m: int, n: int, per_feature_padd: bool = False):
    N = 13 + 6 * m
    a = rng.standard_normal((N, N))
    P = a @ a.T / N + 0.1 * np.eye(N)
    P = (P + P.T) / 2
    dydxv = rng.standard_normal((n, 6, 13))
    dydxv[:, :, 7:] = 0.0
    dydhd = rng.standard_normal((n, 6, 3))
    if per_feature_padd:
        d = rng.uniform(0.5, 2.0, size=(n, 3))
        padd = np.stack([np.diag(v) for v in d])
    else:
        padd = np.diag([1.0, 1.0, 0.25])
    return P, dydxv, dydhd, padd


def assert_bit_identical(result_cov: np.ndarray, job) -> None:
    golden = block_augment(*job)
    assert result_cov.shape == golden.shape
    same = result_cov.view(np.uint64) == golden.view(np.uint64)
    if not same.all():
        bad = np.argwhere(~same)
        raise AssertionError(f"{len(bad)} of {same.size} words differ from block_augment, "
                             f"first at {bad[:5].tolist()}")
