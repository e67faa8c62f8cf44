"""The node on the rtl backend (the Verilator simulation): answers bit for bit
equal to block_augment, the simulator a child of the node that survives being
killed (the request answers with the error, the next one works) and is gone
after SIGINT.

Skipped only while ``fpga_sim.Coprocessor`` does not import.
"""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest
from node_harness import alive, bits_equal, connect, descendants, proc_stat

from cov_accel_node.timing_log import read_timings
from fpga_sim import block_augment, conventional_augment, profiles
from fpga_sim.engine_format import ALL_COLS, CIVERA_COLS, multiplications_issued
from fpga_sim.scenarios import random_scenario

DOMAIN_ID = 64
PROFILE = profiles.default()  # the node on its defaults


@pytest.fixture(scope="module")
def rtl(start_node, ros_context):
    node = start_node("rtl", request_timeout_s=20.0)
    client = connect(node, ros_context, "rtl_client")  # waits through a model build
    yield node, client
    client.close()


@pytest.mark.parametrize("m", [0, 5])
@pytest.mark.parametrize("n", [1, 4, 16])
def test_rtl_bit_exact(rtl, m, n):
    node, client = rtl
    rng = np.random.default_rng(31 * m + n)
    for dense, per_feature in ((False, False), (True, True)):
        job = random_scenario(rng, m, n, per_feature_padd=per_feature, dense=dense)
        response, matrix, _ = client.compute(job.P, job.dydxv, job.dydhd, job.padd,
                                             timeout_s=120)
        assert response.success, response.message
        assert bits_equal(matrix, block_augment(job.P, job.dydxv, job.dydhd, job.padd))
        reference = conventional_augment(job.P, job.dydxv, job.dydhd, job.padd)
        assert np.max(np.abs(matrix - reference)) <= 1e-12 * np.max(np.abs(reference))
        t = response.timing
        assert t.backend == "rtl" and t.lanes == PROFILE.lanes and t.success
        assert 0 < t.compute_cycles <= t.total_cycles and t.multiplications > 0
        assert t.fpga_time_s == pytest.approx(t.total_cycles / PROFILE.clock_hz)
        assert t.clock_source == f"profile {PROFILE.name}: {PROFILE.clock_source}"
        assert t.device_time_s == pytest.approx(t.fpga_time_s + t.link_time_s)
        assert t.link_time_s > 2 * PROFILE.link.latency_s
        # skip_zero_columns (default): Civera's zero v, w columns 7..12 left out, bit-exact;
        # a dense dydxv runs all 13
        assert (t.dv_cols, t.dv_cols_skipped) == ((ALL_COLS, 0) if dense else (CIVERA_COLS, 6))
        assert t.multiplications == multiplications_issued(job.state_dim, n,
                                                           13 - t.dv_cols_skipped)


def _warnings(output: str) -> list[str]:
    return [line for line in output.splitlines() if "[WARN]" in line]


def test_start_log_names_the_profile_and_warns_on_other_rtl(rtl):
    """The start-up log says which profile and where the clock comes from; the node
    warns, naming both hashes, when the simulated RTL is not the profile's."""
    node, _ = rtl
    out = node.output()
    assert f"profile {PROFILE.name}: {PROFILE.device}, LANES {PROFILE.lanes}" in out
    assert f"{PROFILE.lanes} lanes from the profile; " in out
    assert f"MHz from the profile: {PROFILE.clock_source}" in out
    mismatch = profiles.rtl_mismatch(PROFILE)
    warned = [w for w in _warnings(out) if "was measured on other RTL" in w]
    if mismatch is None:
        assert warned == [], warned
    else:
        assert len(warned) == 1 and mismatch in warned[0], out
        assert profiles.rtl_hash()[:12] in warned[0]


def test_rtl_large(rtl):
    """n = 64 on a 100-feature map (N = 613): an 8 MB answer through the simulator."""
    _, client = rtl
    job = random_scenario(np.random.default_rng(613), 100, 64)
    response, matrix, _ = client.compute(job.P, job.dydxv, job.dydhd, job.padd, timeout_s=300)
    assert response.success, response.message
    assert matrix.shape == (997, 997)
    assert bits_equal(matrix, block_augment(job.P, job.dydxv, job.dydhd, job.padd))


def test_simulator_is_a_child(rtl):
    node, _ = rtl
    assert node.remember_descendants(), "the rtl backend started no simulator process"


def kill_simulators(node) -> None:
    """SIGKILL every process the node started (its simulators); they are expected gone."""
    victims = descendants(node.pid)
    node.known_descendants |= victims
    for pid in victims:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def cpu_ticks(pids) -> int:
    """User + system CPU of ``pids`` in clock ticks (gone ones count 0)."""
    total = 0
    for pid in pids:
        try:
            total += proc_stat(pid)["cpu_ticks"]
        except OSError:
            continue
    return total


def test_survives_simulator_death(rtl):
    """Kill the idle simulator: the next request is answered (an error sentence, or
    a result if the coprocessor restarts it first) and the one after succeeds."""
    node, client = rtl
    kill_simulators(node)
    time.sleep(0.5)
    rng = np.random.default_rng(5)
    job = random_scenario(rng, 0, 4)
    response, _, _ = client.compute(job.P, job.dydxv, job.dydhd, job.padd, timeout_s=180)
    if not response.success:
        assert response.message.startswith("the rtl backend failed: "), response.message
    response, matrix, _ = client.compute(job.P, job.dydxv, job.dydhd, job.padd, timeout_s=180)
    assert response.success, response.message
    assert bits_equal(matrix, block_augment(job.P, job.dydxv, job.dydhd, job.padd))
    assert node.proc.poll() is None


def test_simulator_killed_mid_job(rtl):
    """Kill the simulator while it computes a large job: that request is answered
    success = false with the coprocessor's sentence; the next one succeeds."""
    from cov_accel_msgs.srv import ComputeCovariance

    from cov_accel_node.conversions import fill_request

    node, client = rtl
    job = random_scenario(np.random.default_rng(77), 100, 64)
    request = fill_request(ComputeCovariance.Request(), job.P, job.dydxv, job.dydhd, job.padd)
    simulators = descendants(node.pid)
    before = cpu_ticks(simulators)
    future = client.call_async(request)
    # kill once the simulators have computed for 50 ms of CPU (they sleep while idle): the
    # job is under way then, however fast the default profile's engine is
    deadline = time.monotonic() + 60
    while cpu_ticks(simulators) - before < 5 and time.monotonic() < deadline:
        client.executor.spin_until_future_complete(future, timeout_sec=0.01)
    kill_simulators(node)
    client.executor.spin_until_future_complete(future, timeout_sec=180)
    assert future.done()
    response = future.result()
    assert not response.success, "the job finished before the kill; make it longer"
    assert response.message.startswith("the rtl backend failed: "), response.message
    assert response.timing.success is False
    small = random_scenario(np.random.default_rng(78), 5, 4)
    response, matrix, _ = client.compute(small.P, small.dydxv, small.dydhd, small.padd,
                                         timeout_s=180)
    assert response.success, response.message
    assert bits_equal(matrix, block_augment(small.P, small.dydxv, small.dydhd, small.padd))


def test_sigint_stops_simulator(rtl):
    node, _ = rtl
    children = node.remember_descendants()
    assert node.stop(signal.SIGINT, timeout_s=60) == 0
    deadline = time.monotonic() + 10
    while any(alive(pid) for pid in children) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [pid for pid in children if alive(pid)], "simulator processes survived"
    records = read_timings(node.timing_log)
    assert len(records) == 2 * 6 + 1 + 2 + 2  # bit-exact, large, the two kill tests
    assert {r.backend for r in records} == {"rtl"}
    # the log carries the new fields as the responses did
    assert {r.clock_source for r in records} == {f"profile {PROFILE.name}: "
                                                 f"{PROFILE.clock_source}"}
    done = [r for r in records if r.success]
    assert done and all(r.device_time_s > 0 and
                        r.device_time_s == pytest.approx(r.fpga_time_s + r.link_time_s)
                        for r in done)
    # and the DV_COLS each ran with: Civera's requests skip 6 columns, dense ones none;
    # the request cut by the kill reports none
    assert {(r.dv_cols, r.dv_cols_skipped) for r in done} == {(CIVERA_COLS, 6), (ALL_COLS, 0)}
    assert sum(r.dv_cols == ALL_COLS for r in done) == 6  # the dense half of the bit-exact test
    assert {(r.dv_cols, r.dv_cols_skipped) for r in records if not r.success} <= {(0, 0)}


def test_no_warning_when_the_profile_is_this_rtl(start_node, ros_context, tmp_path,
                                                 monkeypatch):
    """A profile table ($COV_ACCEL_PROFILES) whose default was made from this RTL: no
    warning; an explicit clock_hz wins over the profile's and the log says so."""
    import dataclasses
    import json

    table = json.loads(profiles.PROFILES_JSON.read_text())
    for row in table["profiles"]:
        row["rtl_sha256"] = profiles.rtl_hash()
    path = tmp_path / "profiles.json"
    path.write_text(json.dumps(table))
    monkeypatch.setenv(profiles.PROFILES_ENV, str(path))
    assert dataclasses.replace(PROFILE, rtl_sha256=profiles.rtl_hash()) == profiles.load(path) \
        .profiles[PROFILE.name]
    node = start_node("rtl", namespace="same_rtl", clock_hz=100e6, timing_log="none")
    client = connect(node, ros_context, "same_rtl_client")
    try:
        job = random_scenario(np.random.default_rng(9), 0, 2)
        response, _, _ = client.compute(job.P, job.dydxv, job.dydhd, job.padd, timeout_s=120)
        assert response.success, response.message
        t = response.timing
        assert t.clock_hz == 100e6 and t.fpga_time_s == pytest.approx(t.total_cycles / 100e6)
        assert t.clock_source.startswith(f"clock_hz 100 MHz given, overriding profile "
                                         f"{PROFILE.name}")
    finally:
        client.close()
    out = node.output()
    assert "100 MHz from the clock_hz parameter, which overrides the profile's" in out
    assert _warnings(out) == [], out


def test_skip_zero_columns_off_runs_every_column(start_node, ros_context):
    """skip_zero_columns:=false: a Civera-sparse request runs all 13 dv columns (DV_COLS
    0x1FFF, none skipped, every multiplication of the dense chains issued), and the answer
    is bit for bit the one the default node gives with 6 columns skipped."""
    node = start_node("rtl", namespace="all_cols", skip_zero_columns=False, timing_log="none")
    client = connect(node, ros_context, "all_cols_client")
    try:
        job = random_scenario(np.random.default_rng(12), 2, 3)
        response, matrix, _ = client.compute(job.P, job.dydxv, job.dydhd, job.padd,
                                             timeout_s=120)
        assert response.success, response.message
        assert bits_equal(matrix, block_augment(job.P, job.dydxv, job.dydhd, job.padd))
        t = response.timing
        assert (t.dv_cols, t.dv_cols_skipped) == (ALL_COLS, 0)
        assert t.multiplications == multiplications_issued(job.state_dim, 3, 13)
    finally:
        client.close()


def test_sigint_during_start(start_node):
    """SIGINT 3 s after start (for a lane count not built before, in the middle of the
    Verilator build): the node exits 0 promptly and none of its processes survive."""
    node = start_node("rtl", namespace="abort", lanes=5)
    time.sleep(3.0)
    seen = node.remember_descendants()
    assert node.proc.poll() is None, node.output()
    assert node.stop(signal.SIGINT, timeout_s=45) == 0, node.output()
    deadline = time.monotonic() + 10
    while any(alive(pid) for pid in seen) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [pid for pid in seen if alive(pid)], node.output()
