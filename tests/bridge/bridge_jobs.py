"""Random jobs and exact comparison for the bridge tests."""

from __future__ import annotations

import numpy as np

from fpga_sim import Limits, block_augment
from fpga_sim.scenarios import bridge_job

SMALL_LIMITS = Limits(max_n=16, max_state=133)


def random_job(rng: np.random.Generator, m: int, n: int, per_feature_padd: bool = False):
    return bridge_job(rng, 13 + 6 * m, n, per_feature_padd)


def assert_bit_identical(result_cov: np.ndarray, job) -> None:
    golden = block_augment(*job)
    assert result_cov.shape == golden.shape
    same = result_cov.view(np.uint64) == golden.view(np.uint64)
    if not same.all():
        bad = np.argwhere(~same)
        raise AssertionError(f"{len(bad)} of {same.size} words differ from block_augment, "
                             f"first at {bad[:5].tolist()}")
