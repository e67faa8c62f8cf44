"""cocotb test module that serves jobs to the Coprocessor: the simulator as a device.

Started by ``fpga_sim.coprocessor`` as the simulator's test module
(``COCOTB_TEST_MODULES=fpga_sim.sim_server``). It connects to the Unix-domain socket
named by ``$COV_ACCEL_SIM_SOCKET`` (the parent listens there), says HELLO, then
serves frames (``fpga_sim.protocol``) until STOP or until the parent goes away:
for each JOB it programs the engine over AXI4-Lite, streams the input in, collects
the output stream, reads the counters and replies with RESULT (or ERROR).

Blocking on the socket inside the coroutine is deliberate: nothing else runs in
the simulator, and simulated time does not move while it waits. With the harness
(the default) the clock is generated inside the simulation and the driver
(``fpga_sim.engine_driver``) sleeps from START to ``irq``; the bare engine (direct
streams) is clocked by cocotb's C++ clock. ``$COV_ACCEL_SIM_BACKPRESSURE``
(``"out=64,in=32,seed=7"``, tests) gives the harness stream patterns.
"""

from __future__ import annotations

import gc
import os
import socket
import time

import cocotb
import numpy as np
from cocotb.clock import Clock

from fpga_sim import engine_format as fmt
from fpga_sim import protocol as wire
from fpga_sim.engine_driver import BackPressure, EngineDriver, EngineError, has_signal
from fpga_sim.shapes import CAMERA_STATE

SOCKET_ENV = wire.SOCKET_ENV
PERIOD_ENV = wire.PERIOD_ENV
BACKPRESSURE_ENV = "COV_ACCEL_SIM_BACKPRESSURE"


class _Reconnect(Exception):
    pass


@cocotb.test()
async def serve(dut):
    path = os.environ[SOCKET_ENV]
    back_pressure = BackPressure.parse(os.environ.get(BACKPRESSURE_ENV, ""))
    if has_signal(dut, "clk_period_ps"):
        period_ps = int(dut.clk_period_ps.value)  # the harness's own clock
    else:
        period_ps = int(os.environ.get(PERIOD_ENV, "8000"))
        Clock(dut.clk, period_ps, unit="ps").start()
    driver = EngineDriver(dut, period_ps, back_pressure)
    await driver.reset()
    caps = await driver.read_caps()
    hello = wire.Hello(engine_magic=caps["magic"], engine_version=caps["version"],
                       lanes=caps["lanes"], max_n=caps["max_n"], max_state=caps["max_state"],
                       out_words=caps["out_words"], fp_latency=caps["fp_latency"],
                       geometry=caps["geometry"], pid=os.getpid(),
                       harness=int(driver.harness), clock_period_ps=period_ps)
    # Everything imported and built so far (cocotb, numpy, the design's handles) lives as
    # long as the process: out of the collector's way, so that a collection triggered
    # during a job does not walk it (they were ~5 % of a SLAM job's simulator CPU).
    gc.collect()
    gc.freeze()
    while True:
        sock = _connect(path)
        if sock is None:
            dut._log.warning("cannot connect to %s: the parent is gone; stopping", path)
            return
        try:
            wire.send_frame(sock, wire.encode_hello(hello))
            if not await _serve_connection(sock, driver, hello, dut):
                return
        except _Reconnect:
            dut._log.warning("framing lost; reconnecting to %s", path)
        except (BrokenPipeError, ConnectionError, wire.PeerClosed):
            return
        finally:
            sock.close()


def _connect(path: str, attempts: int = 50) -> socket.socket | None:
    for _ in range(attempts):
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.connect(path)
            return sock
        except (FileNotFoundError, ConnectionRefusedError):
            sock.close()
            time.sleep(0.1)
    return None


async def _serve_connection(sock, driver: EngineDriver, hello: wire.Hello, dut) -> bool:
    """Serve one connection. False: stop the simulation; raises _Reconnect."""
    while True:
        try:
            frame = wire.recv_frame(sock)
        except wire.PeerClosed:
            return False
        except wire.ProtocolError as exc:
            if exc.code == wire.ErrorCode.FRAMING:
                wire.send_frame(sock, wire.encode_error(
                    0, exc.code, f"{exc}; the framing is lost, reconnecting", fatal=True))
                raise _Reconnect() from None
            wire.send_frame(sock, wire.encode_error(0, exc.code, f"malformed frame: {exc}"))
            continue
        if frame.kind == wire.Kind.PING:
            wire.send_frame(sock, wire.encode(wire.Kind.PONG, frame.seq))
        elif frame.kind == wire.Kind.STOP:
            wire.send_frame(sock, wire.encode(wire.Kind.BYE, frame.seq))
            return False
        elif frame.kind == wire.Kind.JOB:
            # no collection while the engine runs: a job allocates only a handful of
            # objects; what it leaves behind is collected after its reply has gone
            gc.disable()
            try:
                reply = await _job(frame, driver, hello, dut)
                wire.send_frame(sock, reply)
            finally:
                gc.enable()
        else:
            wire.send_frame(sock, wire.encode_error(
                frame.seq, wire.ErrorCode.BAD_FRAME,
                f"malformed frame: a {frame.kind.name} frame is not a request"))


def _check_job(job: wire.JobRequest, hello: wire.Hello) -> str | None:
    N, n = job.state_dim, job.num_features
    if not 1 <= n <= hello.max_n:
        return f"n = {n} is outside 1..{hello.max_n} (this engine's MAX_N)"
    if not CAMERA_STATE <= N <= hello.max_state:
        return f"N = {N} is outside {CAMERA_STATE}..{hello.max_state} (this engine's MAX_STATE)"
    if job.padd_mode not in (fmt.PADD_SHARED, fmt.PADD_PER_FEATURE):
        return f"padd_mode {job.padd_mode} is not 0 (shared) or 1 (per feature)"
    cols, packed = job.dv_cols & fmt.ALL_COLS, job.dv_cols & fmt.DV_PACKED
    if cols == 0 or job.dv_cols & ~(fmt.ALL_COLS | fmt.DV_PACKED):
        return f"dv_cols 0x{job.dv_cols:x} is not a DV_COLS value (columns 0x1..0x1fff, bit 15)"
    if packed and hello.engine_version < fmt.ENGINE_VERSION:
        return (f"dv_cols 0x{job.dv_cols:x} asks for the packed stream, which engine "
                f"version {hello.engine_version >> 16}.x does not take")
    expected = fmt.in_words(N, n, job.padd_mode, cols if packed else None)
    if len(job.words) != expected:
        return f"the job carries {len(job.words)} input words; N = {N}, n = {n} need {expected}"
    return None


def first_engine_order(words: np.ndarray, N: int, n: int, padd_mode: int) -> np.ndarray:
    """The input stream (``engine_format.input_words`` order) in the order of the engines
    before 2.0 (VERSION < 0x00020000, e.g. 17f3502, which bench.engine_simspeed runs):
    Pv row by row, per feature dv_k then dd_k row by row, then the Padd(s)."""
    per_feature = padd_mode == fmt.PADD_PER_FEATURE
    head = 0 if per_feature else fmt.PADD_WORDS
    rec = fmt.record_words(padd_mode)
    pv_end = head + rec + fmt.CAMERA_STATE * N
    records = np.concatenate([words[head:head + rec], words[pv_end:]]).reshape(n, rec)
    dv = records[:, :fmt.DV_WORDS].reshape(n, fmt.CAMERA_STATE, 6).transpose(0, 2, 1)
    dd = records[:, fmt.DV_WORDS:fmt.DV_WORDS + fmt.DD_WORDS].reshape(n, 3, 6).transpose(0, 2, 1)
    pv = words[head + rec:pv_end].reshape(N, fmt.CAMERA_STATE).T
    padd = records[:, fmt.DV_WORDS + fmt.DD_WORDS:].ravel() if per_feature else words[:head]
    return np.concatenate([pv.ravel(), np.concatenate([dv.reshape(n, -1), dd.reshape(n, -1)],
                                                      axis=1).ravel(), padd])


async def _job(frame: wire.Frame, driver: EngineDriver, hello: wire.Hello, dut) -> bytes:
    start = time.perf_counter()
    cpu_start = time.process_time()
    try:
        job = wire.decode_job(frame)
    except wire.ProtocolError as exc:
        return wire.encode_error(frame.seq, exc.code, f"malformed frame: {exc}")
    problem = _check_job(job, hello)
    if problem:
        return wire.encode_error(frame.seq, wire.ErrorCode.BAD_JOB, problem)
    out_count = fmt.out_words(job.state_dim, job.num_features)
    words_in = job.words
    if hello.engine_version < fmt.ENGINE_VERSION:
        words_in = first_engine_order(words_in, job.state_dim, job.num_features, job.padd_mode)
    try:
        words, counters = await driver.run_job(job.state_dim, job.num_features, job.padd_mode,
                                               words_in, out_count, job.dv_cols)
    except EngineError as exc:
        dut._log.error("job %d failed: %s", frame.seq, exc)
        await driver.abort()
        return wire.encode_error(frame.seq, wire.ErrorCode.ENGINE, str(exc))
    return wire.encode_result(frame.seq, wire.JobReply(
        cycles=counters["cycles"], compute_cycles=counters["compute_cycles"],
        multiplications=counters["multiplications"], in_count=counters["in_count"],
        out_count=counters["out_count"], sim_cycles=counters["sim_cycles"],
        sim_wall_s=time.perf_counter() - start, sim_cpu_s=time.process_time() - cpu_start,
        wakeups=counters["wakeups"], words=words))
