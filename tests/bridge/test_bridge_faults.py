"""Faults: each gives a clear error for that job, and the next job is correct."""

from __future__ import annotations

import os
import signal
import struct
import threading
import time

import numpy as np
import pytest
from bridge_jobs import SMALL_LIMITS, assert_bit_identical, random_job

from fpga_sim import protocol as wire
from fpga_sim.coprocessor import Coprocessor, CoprocessorError

BIG = (20, 16)  # m, n: the longest job of the small config (a few hundred ms)


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def _later(delay: float, fn, *args) -> threading.Timer:
    timer = threading.Timer(delay, fn, args)
    timer.start()
    return timer


@pytest.fixture
def cop():
    with Coprocessor(lanes=6, limits=SMALL_LIMITS, timeout_s=1.0, log=lambda m: None) as c:
        yield c


def _mid_job_delay(cop, job) -> float:
    """A delay that lands inside the job: a third of a measured run of it."""
    cop.compute(*job)
    return max(0.01, cop.compute(*job).sim_wall_s / 3)


def _wait_until_busy(cop, busy: int = 1, timeout: float = 10.0) -> None:
    """Until ``busy`` simulators have been taken by a caller."""
    deadline = time.monotonic() + timeout
    while cop._idle.qsize() > cop.pool_size - busy:
        assert time.monotonic() < deadline, "the job never started"
        time.sleep(0.001)


def test_kill_9_during_a_job(cop):
    rng = np.random.default_rng(9)
    big = random_job(rng, *BIG)
    delay = _mid_job_delay(cop, big)
    pid = cop.pids[0]
    _later(delay, os.kill, pid, signal.SIGKILL)
    with pytest.raises(CoprocessorError, match=r"died during the job \(killed by signal SIGKILL\)"
                       r".*restarted") as info:
        cop.compute(*big)
    assert "job is lost" in str(info.value)
    assert _gone(pid) and cop.pids and cop.pids[0] != pid
    job = random_job(rng, 5, 7)
    assert_bit_identical(cop.compute(*job).covariance, job)


def test_sigstop_hang_times_out(cop):
    rng = np.random.default_rng(10)
    pid = cop.pids[0]
    job = random_job(rng, *BIG)
    timeout = cop.job_timeout(13 + 6 * BIG[0], BIG[1])
    os.kill(pid, signal.SIGSTOP)  # the simulator stops answering
    t0 = time.monotonic()
    with pytest.raises(CoprocessorError, match=r"did not answer within .* s \(hung or stopped\)"
                       r".*killed and restarted"):
        cop.compute(*job)
    elapsed = time.monotonic() - t0
    assert timeout <= elapsed < timeout + 30
    assert _gone(pid) and cop.pids[0] != pid
    assert_bit_identical(cop.compute(*job).covariance, job)


def test_timeout_scales_with_job_size(cop):
    small = cop.job_timeout(13, 1)
    big = cop.job_timeout(133, 16)
    assert 1.0 < small < big
    assert cop.job_timeout(613, 64) > 10 * (small - 1.0)


def test_malformed_frames_into_the_socket(cop):
    """Garbage written straight into the live connection: the server answers each
    with an ERROR and keeps serving; the client skips those replies."""
    rng = np.random.default_rng(11)
    conn = cop._workers[0].conn
    pid = cop.pids[0]
    conn.sendall(struct.pack("<I", 20) + b"NOPE" + b"\0" * 16)  # bad magic
    conn.sendall(wire.encode(wire.Kind.JOB, 0, b"\1\2\3"))  # truncated JOB payload
    conn.sendall(wire.encode(wire.Kind.RESULT, 0))  # not a request
    job = random_job(rng, 1, 3)
    assert_bit_identical(cop.compute(*job).covariance, job)
    assert cop.pids[0] == pid  # same simulator, no restart
    # an unusable length prefix: the server says so, reconnects, the job is resent
    conn = cop._workers[0].conn
    conn.sendall(b"\xff\xff\xff\xff")
    job = random_job(rng, 0, 2)
    assert_bit_identical(cop.compute(*job).covariance, job)
    assert cop.pids[0] == pid


def test_close_while_a_job_runs():
    rng = np.random.default_rng(12)
    cop = Coprocessor(lanes=6, limits=SMALL_LIMITS, pool_size=2, log=lambda m: None).start()
    pids = cop.pids
    outcome = {}
    big = random_job(rng, *BIG)
    delay = _mid_job_delay(cop, big)

    def run():
        try:
            outcome["result"] = cop.compute(*big)
        except Exception as exc:  # noqa: BLE001
            outcome["error"] = exc

    thread = threading.Thread(target=run)
    thread.start()
    _wait_until_busy(cop)
    time.sleep(delay)
    cop.close()
    thread.join(timeout=30)
    assert not thread.is_alive()
    assert isinstance(outcome.get("error"), CoprocessorError), outcome
    assert "closed while the job was running" in str(outcome["error"])
    assert all(_gone(pid) for pid in pids)
    with pytest.raises(CoprocessorError, match="closed"):
        cop.compute(*random_job(rng, 0, 1))
    cop.start()  # the same object can be opened again
    try:
        job = random_job(rng, 1, 4)
        assert_bit_identical(cop.compute(*job).covariance, job)
    finally:
        cop.close()
    assert not cop.pids


def test_killed_while_idle_is_restarted_before_the_job(cop):
    rng = np.random.default_rng(13)
    pid = cop.pids[0]
    os.kill(pid, signal.SIGKILL)
    time.sleep(0.2)
    job = random_job(rng, 0, 3)
    assert_bit_identical(cop.compute(*job).covariance, job)  # not lost: sent after restart
    assert cop.pids[0] != pid
