"""The SLAM client without ROS: map bookkeeping, deletion bound, its own J P J'."""

import numpy as np
import pytest

from cov_accel_node.client import DirectCaller
from cov_accel_node.slam.ekf import SlamConfig
from cov_accel_node.slam.run import ClientBlas, own_jpj, run_slam
from fpga_sim import conventional_augment


def test_own_jpj_is_civera_sequential_jpj():
    rng = np.random.default_rng(4)
    a = rng.standard_normal((31, 31))
    P = a @ a.T
    dv = rng.standard_normal((4, 6, 13))
    dd = rng.standard_normal((4, 6, 3))
    padd = np.diag([1.0, 1.0, 1.0])
    want = conventional_augment(P, dv, dd, padd)
    assert np.max(np.abs(own_jpj(P, dv, dd, padd) - want)) <= 1e-12 * np.max(np.abs(want))


def test_own_jpj_per_feature_padd_and_every_block():
    """Per-feature Padd, N not 13 + 6m: every block (the computed top-right too) is J P J'."""
    rng = np.random.default_rng(5)
    a = rng.standard_normal((40, 40))
    P = a @ a.T
    dv = rng.standard_normal((3, 6, 13))
    dd = rng.standard_normal((3, 6, 3))
    b = rng.standard_normal((3, 3, 3))
    padd = b @ np.swapaxes(b, 1, 2)
    want = conventional_augment(P, dv, dd, padd)
    mine = own_jpj(P, dv, dd, padd)
    assert np.array_equal(mine[:40, :40], P)
    assert np.max(np.abs(mine - want)) <= 1e-12 * np.max(np.abs(want))
    assert np.max(np.abs(mine[:40, 40:] - want[:40, 40:])) <= 1e-12 * np.max(np.abs(want))


def test_client_blas_one_thread_and_back():
    threadpoolctl = pytest.importorskip("threadpoolctl")

    def blas_threads():
        return [p["num_threads"] for p in threadpoolctl.threadpool_info()
                if p["user_api"] == "blas"]

    before = blas_threads()
    blas = ClientBlas()
    with blas.own():
        assert set(blas_threads()) == {1}
        with blas.service():
            assert max(blas_threads()) == max(before)
        assert set(blas_threads()) == {1}
    assert blas_threads() == before


def test_direct_run_stays_bounded_and_matches():
    cfg = SlamConfig(frames=15, features_per_frame=8, first_frame_features=20, max_state=181,
                     seed=3)
    caller = DirectCaller("golden")
    try:
        stats = run_slam(cfg, caller)
    finally:
        caller.close()
    assert stats["ok"], stats
    assert stats["requests"] == 15
    assert stats["max_state_dim"] == 181 and stats["final_state_dim"] <= 181
    assert stats["features_deleted"] > 0
    assert stats["features_initialised"] - stats["features_deleted"] == stats["map_features"]
    assert (stats["final_state_dim"] - 13) // 6 == stats["map_features"]
    assert stats["golden_mismatches"] == 0 and stats["golden_compared"] == 15
    assert stats["updates_used"] > 0
    assert stats["max_rel_error"] <= 1e-12


def test_direct_run_conventional_backend_within_tolerance():
    cfg = SlamConfig(frames=5, features_per_frame=4, max_state=97, seed=1)
    caller = DirectCaller("conventional")
    try:
        stats = run_slam(cfg, caller)
    finally:
        caller.close()
    assert stats["ok"] and stats["backends"] == ["conventional"]
    assert stats["golden_compared"] == 0
