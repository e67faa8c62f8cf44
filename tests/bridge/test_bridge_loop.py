"""The simulation loop without Python per cycle: the harness's own clock and DMA.

The driver counts every time it is woken (``CoprocessorResult.driver_wakeups``); with the
harness that is the job's register accesses plus one ``irq``, the same for a job of a
thousand cycles and one of forty thousand. Back-pressure and input gaps
(``$COV_ACCEL_SIM_BACKPRESSURE``) keep every job bit-exact and only add cycles.
"""

from __future__ import annotations

import socket
import subprocess
import time

import numpy as np
import pytest
from bridge_jobs import SMALL_LIMITS, assert_bit_identical, random_job

from fpga_sim import engine_format as fmt
from fpga_sim import protocol as wire
from fpga_sim.build import EngineConfig, build_engine
from fpga_sim.coprocessor import Coprocessor
from fpga_sim.engine_driver import BackPressure
from fpga_sim.sim_server import BACKPRESSURE_ENV, first_engine_order
from fpga_sim.simulator import simulator_env

# N_FEAT, N_STATE, PADD_MODE, DV_COLS, START, STATUS (before), STATUS (after), 3 x 64-bit counters
# (6 reads), IN_COUNT, OUT_COUNT, and the irq
REGISTER_ACCESSES = 15
WAKEUPS_PER_JOB = REGISTER_ACCESSES + 1


def test_driver_is_woken_per_job_not_per_cycle(small_cop):
    rng = np.random.default_rng(14)
    small, big = random_job(rng, 0, 1), random_job(rng, 20, 16)
    r_small, r_big = small_cop.compute(*small), small_cop.compute(*big)
    assert_bit_identical(r_big.covariance, big)
    # (the big job skips its zero dv columns: ~22,000 cycles instead of ~42,000)
    assert r_big.sim_cycles > 15_000 and r_small.sim_cycles < 3_000
    assert r_small.driver_wakeups == r_big.driver_wakeups == WAKEUPS_PER_JOB
    # a per-cycle clock or stream in Python would wake the driver ~sim_cycles times
    assert r_big.sim_cycles / r_big.driver_wakeups > 1_000


@pytest.mark.parametrize("pattern", ["out=128,seed=3", "in=96,seed=4", "out=200,in=200,seed=5"])
def test_back_pressure_and_gaps_stay_bit_exact(pattern, small_cop):
    rng = np.random.default_rng(sum(map(ord, pattern)))
    jobs = [random_job(rng, m, n, per_feature_padd=bool(i % 2))
            for i, (m, n) in enumerate([(0, 1), (3, 5), (20, 16), (1, 2)])]
    ideal = [small_cop.compute(*job).total_cycles for job in jobs]
    with Coprocessor(lanes=6, limits=SMALL_LIMITS, timeout_s=60.0, log=lambda m: None,
                     extra_env={BACKPRESSURE_ENV: pattern}) as cop:
        stalled = []
        for job in jobs:
            r = cop.compute(*job)
            assert_bit_identical(r.covariance, job)
            N, n = job[0].shape[0], job[1].shape[0]
            assert r.out_words == fmt.out_words(N, n)
            assert r.driver_wakeups == WAKEUPS_PER_JOB
            stalled.append(r.total_cycles)
    # the stalls reached the engine (input gaps lengthen every job's input phase)
    assert sum(stalled) > sum(ideal)
    if "in=" in pattern:
        assert all(s > i for s, i in zip(stalled, ideal, strict=True))


def test_back_pressure_parse():
    assert BackPressure.parse("") == BackPressure(1, 0, 0)
    assert BackPressure.parse("out=64, in=32,seed=7") == BackPressure(7, 64, 32)
    for bad in ("out=256", "stall=3", "in=-1", "out"):
        with pytest.raises(ValueError):
            BackPressure.parse(bad)


def test_in_words_4_with_back_pressure(tmp_path):
    """IN_WORDS = 4 (a 256-bit input, the last beat partial): the harness packs the beats
    from the same buffer; bit-exact under output stalls and input gaps."""
    model = build_engine(EngineConfig(lanes=6, max_n=16, max_state=133, in_words=4),
                         harness=True, log=lambda m: None)
    path = str(tmp_path / "s")
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path)
    listener.listen(1)
    listener.settimeout(60)
    env = simulator_env(model, "fpga_sim.sim_server", extra={
        wire.SOCKET_ENV: path, "COCOTB_LOG_LEVEL": "WARNING",
        BACKPRESSURE_ENV: "out=100,in=100,seed=9"})
    with open(tmp_path / "sim.log", "wb") as log:
        proc = subprocess.Popen([str(model.executable)], env=env, cwd=tmp_path, stdout=log,
                                stderr=subprocess.STDOUT, start_new_session=True)
    try:
        conn, _ = listener.accept()
        wire.decode_hello(wire.recv_frame(conn, time.monotonic() + 30))
        rng = np.random.default_rng(44)
        # input lengths of every residue mod 4 (2, 3, 1, 0, 2): each kind of last beat
        cases = [(0, 1, False), (0, 2, True), (1, 2, True), (1, 1, False), (20, 16, False)]
        for seq, (m, n, per_feature) in enumerate(cases, start=1):
            job = random_job(rng, m, n, per_feature_padd=per_feature)
            P, dv, dd, padd = job
            words = fmt.input_words(P, dv, dd, padd)
            assert len(words) % 4 == [2, 3, 1, 0, 2][seq - 1]
            wire.send_frame(conn, wire.encode_job(seq, wire.JobRequest(
                P.shape[0], n, fmt.padd_mode_of(padd), words)))
            frame = wire.recv_frame(conn, time.monotonic() + 60)
            assert frame.kind == wire.Kind.RESULT, wire.decode_error(frame).message
            reply = wire.decode_result(frame)
            assert reply.in_count == len(words) and reply.wakeups == WAKEUPS_PER_JOB
            assert_bit_identical(fmt.assemble(P, n, reply.words), job)
        conn.close()
    finally:
        listener.close()
        proc.kill()
        proc.wait()


@pytest.mark.parametrize("per_feature", [False, True])
def test_first_engine_order(per_feature):
    """Engines before 2.0 (e.g. 17f3502, for bench.engine_simspeed) get their own order:
    Pv row by row, per feature dv_k and dd_k row by row, then the Padd(s)."""
    rng = np.random.default_rng(3)
    P, dv, dd, padd = random_job(rng, 2, 3, per_feature_padd=per_feature)
    words = first_engine_order(fmt.input_words(P, dv, dd, padd), P.shape[0], 3,
                               fmt.padd_mode_of(padd))
    features = np.concatenate([dv.reshape(3, -1), dd.reshape(3, -1)], axis=1)
    expected = np.concatenate([P[:13].ravel(), features.ravel(), np.asarray(padd).ravel()])
    assert words.view(np.uint64).tolist() == expected.view(np.uint64).tolist()
