"""The SLAM client without ROS: map bookkeeping, deletion bound, its own J P J'."""

import numpy as np

from cov_accel_node.client import DirectCaller
from cov_accel_node.slam.ekf import SlamConfig
from cov_accel_node.slam.run import own_jpj, run_slam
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
