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
from node_harness import alive, bits_equal, connect, descendants

from cov_accel_node.timing_log import read_timings
from fpga_sim import block_augment, conventional_augment
from fpga_sim.scenarios import random_scenario

DOMAIN_ID = 64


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
        assert t.backend == "rtl" and t.lanes == 36 and t.success
        assert 0 < t.compute_cycles <= t.total_cycles and t.multiplications > 0
        assert t.fpga_time_s == pytest.approx(t.total_cycles / 125e6)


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
    future = client.call_async(request)
    client.executor.spin_until_future_complete(future, timeout_sec=0.6)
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
