"""Faults of the simulator under a running node (rtl backend, the small engine
configuration the bridge tests build: LANES 6, MAX_N 16, MAX_STATE 133), and the
privacy of its socket.

The simulator is killed (SIGKILL) or frozen (SIGSTOP) while it computes a request
(detected from its CPU time: idle it blocks on its socket): that request is answered
``success = false`` with the coprocessor's sentence, the next request is correct bit
for bit, the node's log says what happened, and every request has its record in the
timing log.
"""

from __future__ import annotations

import os
import signal
import stat
import time

import numpy as np
import pytest
from bridge_jobs import random_job
from cov_accel_msgs.srv import ComputeCovariance
from node_harness import bits_equal, connect
from rel_helpers import SMALL_RTL, report, simulator_pids, simulator_socket, wait_busy

from cov_accel_node.conversions import fill_request, response_matrix
from cov_accel_node.timing_log import read_timings
from fpga_sim import block_augment

DOMAIN_ID = 81
BIG = (20, 16)  # m, n: the longest job of the small configuration
REQUESTS = []  # (request id, success) of every request sent


@pytest.fixture(scope="module")
def rtl(start_node, ros_context):
    node = start_node("rtl", request_timeout_s=2.0, **SMALL_RTL)
    client = connect(node, ros_context, "faults_client")
    yield node, client
    client.close()


def _call(client, job, timeout_s: float = 120.0):
    request = fill_request(ComputeCovariance.Request(), *job)
    response, _ = client.call(request, timeout_s)
    REQUESTS.append((response.timing.request_id, response.success))
    return response


def _good(client, seed: int) -> None:
    job = random_job(np.random.default_rng(seed), 3, 5)
    response = _call(client, job)
    assert response.success, response.message
    assert bits_equal(response_matrix(response), block_augment(*job))


def _fault_during_request(node, client, sig, seed: int):
    """Send a long request, deliver ``sig`` to the simulator while it computes it;
    returns (response, simulator pid). Retries (5x) if the job finished first: the
    biggest job of the small configuration takes only some tens of ms to simulate, so
    the signal is sent after one clock tick of the simulator's CPU time."""
    for attempt in range(5):
        if not simulator_pids(node.pid):
            # a SIGKILL that came after the job: the node starts a new simulator on
            # the next request
            _good(client, seed + 50 + attempt)
        (sim,) = simulator_pids(node.pid)
        job = random_job(np.random.default_rng(seed + attempt), *BIG)
        future = client.call_async(fill_request(ComputeCovariance.Request(), *job))
        client.executor.spin_once(timeout_sec=0.01)
        busy = wait_busy(sim, ticks=1, timeout_s=60)
        os.kill(sim, sig)
        client.executor.spin_until_future_complete(future, timeout_sec=120)
        assert future.done(), "no answer within 120 s"
        response = future.result()
        REQUESTS.append((response.timing.request_id, response.success))
        if busy and not response.success:
            return response, sim
        if sig == signal.SIGSTOP:
            os.kill(sim, signal.SIGCONT)
    raise AssertionError("the job always finished before the signal: make it longer")


def test_serves_first(rtl):
    _good(rtl[1], 1)


def test_socket_directory_is_private(rtl):
    node, _ = rtl
    (sim,) = simulator_pids(node.pid)
    sock = simulator_socket(sim)
    folder = os.stat(sock.parent)
    assert stat.S_IMODE(folder.st_mode) == 0o700, oct(folder.st_mode)
    assert folder.st_uid == os.stat(f"/proc/{node.pid}").st_uid == os.geteuid()
    assert stat.S_ISSOCK(os.stat(sock).st_mode)
    assert stat.S_IMODE(os.stat(sock).st_mode) & 0o077 == 0
    report(f"security: simulator socket {sock} in a 0700 directory owned by uid "
           f"{folder.st_uid} (the node's user)")


def test_simulator_killed_during_a_request(rtl):
    node, client = rtl
    response, sim = _fault_during_request(node, client, signal.SIGKILL, 10)
    assert response.message.startswith("the rtl backend failed: the simulator process "
                                       f"(pid {sim}) died during the job (killed by signal "
                                       "SIGKILL); the job is lost."), response.message
    assert "restarted (new pid" in response.message
    _good(client, 11)
    (new,) = simulator_pids(node.pid)
    assert new != sim
    assert f"died during the job (killed by signal SIGKILL); restarted (pid {new})" \
        in node.output()


def test_simulator_frozen_during_a_request(rtl):
    node, client = rtl
    t0 = time.monotonic()
    response, sim = _fault_during_request(node, client, signal.SIGSTOP, 20)
    elapsed = time.monotonic() - t0
    assert response.message.startswith(f"the rtl backend failed: the simulator (pid {sim}) "
                                       f"did not answer within "), response.message
    assert "(hung or stopped); the job is lost. The simulator was killed and restarted" \
        in response.message
    assert elapsed < 60
    _good(client, 21)
    (new,) = simulator_pids(node.pid)
    assert new != sim and not os.path.exists(f"/proc/{sim}/stat")
    assert "(hung or stopped); restarted (pid" in node.output()


def test_repeated_faults(rtl):
    """Alternate kills and freezes; after each, the next request is right."""
    node, client = rtl
    survived = 0
    for k, sig in enumerate([signal.SIGKILL, signal.SIGSTOP] * 2):
        _fault_during_request(node, client, sig, 100 + 10 * k)
        _good(client, 101 + 10 * k)
        survived += 1
    report(f"simulator faults under the rtl node: {survived + 2} faults during requests "
           f"(SIGKILL and SIGSTOP), each answered with the coprocessor's sentence and the "
           f"next request bit-exact")


def test_every_request_is_in_the_timing_log(rtl):
    node, _ = rtl
    assert node.stop(signal.SIGINT, timeout_s=60) == 0, node.output()
    records = read_timings(node.timing_log)
    assert [(r.request_id, r.success) for r in records] == REQUESTS
    assert "Traceback" not in node.output()
