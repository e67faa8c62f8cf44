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


def _run(cfg, caller, **kw):
    finals = {}

    def on_frame(frame, slam, answer):
        finals["P"], finals["x"] = slam.P.copy(), slam.x.copy()

    stats = run_slam(cfg, caller, on_frame=on_frame, **kw)
    return stats, finals


TIMING_KEYS = {"latency_p50_s", "latency_p95_s", "latency_max_s", "frame_cpu_s", "check_cpu_s",
               "checks_overlapped"}


def test_overlapped_checks_run_the_same_filter():
    """Checks in the worker thread (while the next request is out) and the look-ahead of
    the next observation and motion Jacobians: the same run, bit for bit, as inline."""
    cfg = SlamConfig(frames=12, features_per_frame=8, first_frame_features=20, max_state=133,
                     seed=7)
    out = {}
    for overlap in (False, True):
        caller = DirectCaller("golden")
        try:
            out[overlap] = _run(cfg, caller, overlap_checks=overlap)
        finally:
            caller.close()
    (a, fa), (b, fb) = out[False], out[True]
    assert a["checks_overlapped"] is False and b["checks_overlapped"] is True
    assert {k: v for k, v in a.items() if k not in TIMING_KEYS} == \
        {k: v for k, v in b.items() if k not in TIMING_KEYS}
    assert a["ok"] and a["golden_compared"] == 12 and len(b["check_cpu_s"]) == 12
    assert np.array_equal(fa["P"], fb["P"]) and np.array_equal(fa["x"], fb["x"])


class CorruptingCaller:
    """A direct golden caller whose answer to one request has one value changed."""

    def __init__(self, request_no: int, change):
        self.inner = DirectCaller("golden")
        self.backend = self.inner.backend
        self.request_no, self.change, self.calls = request_no, change, 0

    def call_request(self, request):
        response, latency = self.inner.call_request(request)
        self.calls += 1
        if self.calls == self.request_no:
            N, side = int(request.state_dim), int(response.state_dim)
            flat = (N + 2) * side + 5  # a new row's entry, mirrored: keep P symmetric
            mirror = 5 * side + N + 2
            response.p[flat] = response.p[mirror] = self.change(response.p[flat])
        return response, latency

    def close(self):
        self.inner.close()


def _one_ulp_more(value):
    return float(np.nextafter(value, np.inf))


@pytest.mark.parametrize("overlap", [False, True])
def test_an_answer_one_ulp_off_is_caught(overlap):
    """One bit of one answer changed: the bit-for-bit check fails the run (it stays
    within the own J P J' tolerance), whether the checks overlap the next request or not,
    and also when it is the last answer (checked after the loop)."""
    cfg = SlamConfig(frames=6, features_per_frame=4, max_state=97, seed=2)
    for request_no in (3, 6):
        caller = CorruptingCaller(request_no, _one_ulp_more)
        try:
            stats = run_slam(cfg, caller, overlap_checks=overlap)
        finally:
            caller.close()
        assert stats["requests"] == 6 and stats["golden_compared"] == 6
        assert stats["golden_mismatches"] == 1 and not stats["ok"]
        assert stats["max_rel_error"] <= 1e-12


def test_a_wrong_answer_is_caught_by_the_own_jpj():
    cfg = SlamConfig(frames=5, features_per_frame=4, max_state=97, seed=2)
    caller = CorruptingCaller(2, lambda v: v * 1.001 + 1e-3)
    try:
        stats = run_slam(cfg, caller, check_golden=False, overlap_checks=True)
    finally:
        caller.close()
    assert stats["golden_compared"] == 0 and stats["max_rel_error"] > 1e-12 and not stats["ok"]


def test_predict_is_the_in_place_update_symmetrised_and_leaves_the_prior():
    """predict() makes a new P, bit for bit P_vv <- F P_vv F' + G Q G', P_vy <- F P_vy
    written into P, then (P + P') / 2; the prior (a read-only answer) is not written."""
    from cov_accel_node.slam.ekf import MonoSlam
    from cov_accel_node.slam.world import World

    cfg = SlamConfig(seed=4)
    slam = MonoSlam(cfg, World(4))
    rng = np.random.default_rng(8)
    a = rng.standard_normal((61, 61))
    prior = a @ a.T
    prior.flags.writeable = False
    slam.P = prior
    slam.x = np.concatenate([slam.x, rng.standard_normal(48)])
    xv = slam.x[:13].copy()
    _, F, G = slam.motion_jacobians(xv)
    dt = cfg.dt
    Q = np.diag([(cfg.sigma_a * dt) ** 2] * 3 + [(cfg.sigma_alpha * dt) ** 2] * 3)
    want = prior.copy()
    want[:13, :13] = F @ want[:13, :13] @ F.T + G @ Q @ G.T
    want[:13, 13:] = F @ want[:13, 13:]
    want[13:, :13] = want[:13, 13:].T
    want = (want + want.T) / 2
    slam.predict(slam.motion_jacobians(xv))
    assert np.array_equal(slam.P.view(np.uint64), want.view(np.uint64))
    assert slam.P is not prior and np.array_equal(prior, a @ a.T)


def test_batched_measurement_model_is_the_one_feature_model():
    from cov_accel_node.slam.ekf import MonoSlam
    from cov_accel_node.slam.world import World

    slam = MonoSlam(SlamConfig(seed=1), World(1))
    rng = np.random.default_rng(2)
    xv = slam.x[:13]
    ys = np.column_stack([rng.uniform(-1, 1, (9, 3)), rng.uniform(-0.3, 0.3, (9, 2)),
                          rng.uniform(0.05, 1.0, 9)])
    hs, jacs = slam._h_and_jacobians(xv, ys)
    assert hs.shape == (9, 2) and jacs.shape == (9, 2, 19)
    for i in range(9):
        h, jac = slam._h_and_jacobians(xv, ys[i:i + 1])
        assert np.array_equal(h[0], hs[i], equal_nan=True)
        assert np.array_equal(jac[0], jacs[i], equal_nan=True)
    # and against central differences of the point model itself
    k = 3
    base = np.concatenate([xv, ys[k]])
    step = 1e-7 * max(1.0, abs(base[15]))
    plus, minus = base.copy(), base.copy()
    plus[15] += step
    minus[15] -= step
    col = (slam._h(plus[None, :13], plus[None, 13:]) - slam._h(minus[None, :13],
                                                               minus[None, 13:]))[0] / (2 * step)
    assert np.array_equal(col, jacs[k][:, 15], equal_nan=True)
