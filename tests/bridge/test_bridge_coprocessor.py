"""Random jobs through the Coprocessor, bit for bit against block_augment."""

from __future__ import annotations

import dataclasses
import threading

import numpy as np
import pytest
from bridge_jobs import SMALL_LIMITS, assert_bit_identical, random_job

from fpga_sim import ValidationError, profiles
from fpga_sim import engine_format as fmt
from fpga_sim.coprocessor import Coprocessor

LANES36 = "xczu7ev-l36"  # the 36-lane profile (an engine that is fast to simulate)


@pytest.mark.parametrize("m", [0, 1, 5, 20])
def test_random_jobs_small_config(small_cop, m):
    rng = np.random.default_rng(100 + m)
    for n in range(1, 17):
        job = random_job(rng, m, n, per_feature_padd=(n % 5 == 0))
        result = small_cop.compute(*job)
        assert_bit_identical(result.covariance, job)
        N = 13 + 6 * m
        # Civera's zero dv columns 7..12 are skipped by default (skip_zero_columns)
        assert result.dv_cols == fmt.CIVERA_COLS and result.skipped_columns == 6
        assert result.multiplications == fmt.multiplications_issued(N, n, 7)
        assert result.lanes == 6
        # packed stream: 7 of the 13 dv columns (42 of 78 words per feature)
        assert result.in_words == 13 * N + (69 * n if n % 5 == 0 else 60 * n + 9)
        assert result.out_words == 6 * n * N + 18 * n * (n - 1) + 21 * n


def test_skip_zero_columns_bit_exact_either_way(small_cop):
    """The same jobs with and without DV_COLS: identical bits, fewer multiplications and
    cycles with skipping; a dense job keeps every column; an all-zero dv keeps column 0."""
    rng = np.random.default_rng(77)
    with Coprocessor(lanes=6, limits=SMALL_LIMITS, timeout_s=20.0, log=lambda m: None,
                     skip_zero_columns=False) as dense_cop:
        for m, n in ((0, 3), (2, 5)):
            job = random_job(rng, m, n)
            job[1][:, 2, 7] = -0.0  # a signed zero still counts as zero
            sparse, dense = small_cop.compute(*job), dense_cop.compute(*job)
            assert_bit_identical(sparse.covariance, job)
            assert np.array_equal(sparse.covariance.view(np.uint64),
                                  dense.covariance.view(np.uint64))
            assert (sparse.dv_cols, dense.dv_cols) == (fmt.CIVERA_COLS, fmt.ALL_COLS)
            N = 13 + 6 * m
            assert dense.multiplications == fmt.multiplications_issued(N, n)
            assert dense.in_words == fmt.in_words(N, n, 0)
            assert sparse.in_words == fmt.in_words(N, n, 0, fmt.CIVERA_COLS)
            assert sparse.multiplications == fmt.multiplications_issued(N, n, 7)
            assert sparse.compute_cycles < dense.compute_cycles
        P, dv, dd, padd = random_job(rng, 1, 2)
        dv[:, :, 4] = 1.5  # column 4 nonzero too
        r = small_cop.compute(P, dv, dd, padd)
        assert r.dv_cols == fmt.CIVERA_COLS and r.skipped_columns == 6
        dv[:, :, 7] = 0.25
        r = small_cop.compute(P, dv, dd, padd)
        assert r.dv_cols == 0xFF and r.skipped_columns == 5
        assert_bit_identical(r.covariance, (P, dv, dd, padd))
        dv[:] = 0.0
        r = small_cop.compute(P, dv, dd, padd)
        assert r.dv_cols == 1 and r.multiplications == fmt.multiplications_issued(19, 2, 1)
        assert_bit_identical(r.covariance, (P, dv, dd, padd))


def test_result_fields(small_cop):
    job = random_job(np.random.default_rng(1), 1, 3)
    r = small_cop.compute(*job)
    profile = small_cop.profile
    assert r.clock_hz == small_cop.clock_hz == profile.clock_hz
    assert r.fpga_time_s == pytest.approx(r.total_cycles / profile.clock_hz)
    link = profile.link
    assert r.link_time_s == pytest.approx(8 * (r.in_words + r.out_words)
                                          / link.bandwidth_bytes_per_s + 2 * link.latency_s)
    assert r.device_time_s == pytest.approx(r.fpga_time_s + r.link_time_s)
    assert r.clock_source == f"profile {profile.name}: {profile.clock_source}"
    assert 0 < r.compute_cycles < r.total_cycles <= r.sim_cycles
    assert 0 < r.sim_wall_s <= r.wall_s
    assert r.covariance.dtype == np.float64 and r.covariance.shape == (37, 37)


def test_validation_before_sending(small_cop):
    P, dv, dd, padd = random_job(np.random.default_rng(2), 0, 2)
    bad = P.copy()
    bad[0, 1] += 1.0  # not symmetric
    with pytest.raises(ValidationError, match="symmetric"):
        small_cop.compute(bad, dv, dd, padd)
    big = random_job(np.random.default_rng(2), 0, 17)  # n above MAX_N = 16
    with pytest.raises(ValidationError, match="num_features"):
        small_cop.compute(*big)
    job = (P, dv, dd, padd)
    assert_bit_identical(small_cop.compute(*job).covariance, job)


def _run_threads(cop, jobs, threads=4):
    results: dict[int, object] = {}
    errors = []

    def work(indices):
        try:
            for i in indices:
                results[i] = cop.compute(*jobs[i])
        except Exception as exc:  # noqa: BLE001
            errors.append(exc)

    pool = [threading.Thread(target=work, args=(range(t, len(jobs), threads),))
            for t in range(threads)]
    for t in pool:
        t.start()
    for t in pool:
        t.join()
    assert not errors, errors
    for i, job in enumerate(jobs):
        assert_bit_identical(results[i].covariance, job)
    return results


def test_pool_of_two_threads():
    """The same grid as above (m in {0, 1, 5, 20}, n in 1..16) through a pool of 2,
    from 4 threads."""
    rng = np.random.default_rng(7)
    jobs = [random_job(rng, m, n) for m in (0, 1, 5, 20) for n in range(1, 17)]
    with Coprocessor(lanes=6, limits=SMALL_LIMITS, pool_size=2, log=lambda m: None) as cop:
        assert len(set(cop.pids)) == 2
        results = _run_threads(cop, jobs)
    assert len({r.simulator_pid for r in results.values()}) == 2


def test_direct_stream_drivers(small_cop):
    """Without the sim harness: one Python int per beat on the engine's own ports, cocotb's
    clock. Both are ideal buses, so the engine computes in the same cycles as in the harness
    (its own clock, DMA and AXI4-Lite master); the harness's DMA is armed before START, the
    direct driver starts its input after START and the STATUS read (a few cycles later)."""
    rng = np.random.default_rng(11)
    with Coprocessor(lanes=6, limits=SMALL_LIMITS, harness=False, log=lambda m: None) as cop:
        for m, n in [(0, 1), (1, 7), (20, 16)]:
            job = random_job(rng, m, n, per_feature_padd=(n == 7))
            direct = cop.compute(*job)
            assert_bit_identical(direct.covariance, job)
            harness = small_cop.compute(*job)
            assert (direct.compute_cycles, direct.in_words) == (
                harness.compute_cycles, harness.in_words)
            assert harness.total_cycles <= direct.total_cycles <= harness.total_cycles + 4
            # the per-beat driver is woken at least once per input word
            assert direct.driver_wakeups > direct.in_words > 10 * harness.driver_wakeups


def test_default_profile():
    """Coprocessor() is the default profile's engine (MAX_N=64, MAX_STATE=613), and warns
    at start when the profile's clock was measured on other RTL."""
    profile = profiles.default()
    rng = np.random.default_rng(1)
    warnings = []
    with Coprocessor(log=lambda m: None, warn=warnings.append) as cop:
        for m, n in [(0, 1), (2, 5)]:
            job = random_job(rng, m, n)
            r = cop.compute(*job)
            assert_bit_identical(r.covariance, job)
            assert (r.lanes, r.clock_hz) == (profile.lanes, profile.clock_hz)
    mismatch = profiles.rtl_mismatch(profile)
    assert warnings == ([mismatch] if mismatch else [])


def test_profile_warnings_at_start():
    """A profile made from other RTL and for another configuration: both said at start."""
    here = profiles.rtl_hash()
    other = dataclasses.replace(profiles.default(), rtl_sha256="cd" * 32)
    warnings = []
    lanes = 6 if other.lanes != 6 else 1  # another configuration than the profile's
    with Coprocessor(lanes=lanes, limits=SMALL_LIMITS, profile=other, log=lambda m: None,
                     warn=warnings.append) as cop:
        r = cop.compute(*random_job(np.random.default_rng(3), 0, 2))
        assert r.clock_hz == other.clock_hz
    assert len(warnings) == 2, warnings
    assert here[:12] in warnings[0] and "cdcdcdcdcdcd" in warnings[0]
    assert f"LANES {lanes} (profile" in warnings[1] and "MAX_N 16 (profile" in warnings[1]


def test_lanes36_profile_up_to_n64():
    """The LANES=36 profile's engine (MAX_N=64, MAX_STATE=613), alone and as a pool of 2,
    with one n = 64 job each."""
    rng = np.random.default_rng(36)
    jobs = [random_job(rng, m, n) for m, n in [(0, 1), (1, 6), (5, 13), (20, 16), (0, 64)]]
    with Coprocessor(profile=LANES36, log=lambda m: None) as cop:
        for job in jobs:
            r = cop.compute(*job)
            assert_bit_identical(r.covariance, job)
            assert r.lanes == 36
    with Coprocessor(profile=LANES36, pool_size=2, log=lambda m: None) as cop:
        _run_threads(cop, jobs + [random_job(rng, 1, 64)], threads=2)


def test_lanes36_profile_large_jobs():
    """Up to the node's limits: N = 613 (a 100-feature map), n = 64."""
    rng = np.random.default_rng(613)
    with Coprocessor(profile=LANES36, log=lambda m: None) as cop:
        for m, n in [(100, 64), (50, 64), (20, 40)]:
            job = random_job(rng, m, n, per_feature_padd=(m == 50))
            assert_bit_identical(cop.compute(*job).covariance, job)
