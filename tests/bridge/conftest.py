"""Fixtures of the bridge tests: small engine configurations (fast builds, cached
in $COV_ACCEL_SIM_CACHE or ~/.cache/cov_accel/sim) and random SLAM-like jobs."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from bridge_jobs import SMALL_LIMITS  # noqa: E402

from fpga_sim.coprocessor import Coprocessor  # noqa: E402


@pytest.fixture(scope="session")
def small_cop():
    """LANES=6, MAX_N=16, MAX_STATE=133, wide sim harness: shared by many tests."""
    with Coprocessor(lanes=6, limits=SMALL_LIMITS, timeout_s=20.0, log=lambda m: None) as cop:
        yield cop


@pytest.fixture
def rng(request):
    return np.random.default_rng(abs(hash(request.node.name)) % 2**32)
