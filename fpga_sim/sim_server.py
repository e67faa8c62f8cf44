"""cocotb test module that serves jobs to the Coprocessor: the simulator as a device.

Started by ``fpga_sim.coprocessor`` as the simulator's test module
(``COCOTB_TEST_MODULES=fpga_sim.sim_server``). It connects to the Unix-domain socket
named by ``$COV_ACCEL_SIM_SOCKET`` (the parent listens there), says HELLO, then
serves frames (``fpga_sim.protocol``) until STOP or until the parent goes away:
for each JOB it programs the engine over AXI4-Lite, streams the input in, collects
the output stream, reads the counters and replies with RESULT (or ERROR).

Blocking on the socket inside the coroutine is deliberate: nothing else runs in
the simulator, and simulated time does not move while it waits. The clock is
cocotb's C++ clock; the drivers (``fpga_sim.engine_driver``) sleep on events.
"""

from __future__ import annotations

import os
import socket
import time

import cocotb
from cocotb.clock import Clock

from fpga_sim import engine_format as fmt
from fpga_sim import protocol as wire
from fpga_sim.engine_driver import EngineDriver, EngineError
from fpga_sim.shapes import CAMERA_STATE

SOCKET_ENV = wire.SOCKET_ENV
PERIOD_ENV = wire.PERIOD_ENV


class _Reconnect(Exception):
    pass


@cocotb.test()
async def serve(dut):
    path = os.environ[SOCKET_ENV]
    period_ps = int(os.environ.get(PERIOD_ENV, "8000"))
    Clock(dut.clk, period_ps, unit="ps").start()
    driver = EngineDriver(dut, period_ps)
    await driver.reset()
    caps = await driver.read_caps()
    hello = wire.Hello(engine_magic=caps["magic"], engine_version=caps["version"],
                       lanes=caps["lanes"], max_n=caps["max_n"], max_state=caps["max_state"],
                       out_words=caps["out_words"], fp_latency=caps["fp_latency"],
                       geometry=caps["geometry"], pid=os.getpid(),
                       harness=int(driver.harness), clock_period_ps=period_ps)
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
            reply = await _job(frame, driver, hello, dut)
            wire.send_frame(sock, reply)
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
    expected = fmt.in_words(N, n, job.padd_mode, cols if packed else None)
    if len(job.words) != expected:
        return f"the job carries {len(job.words)} input words; N = {N}, n = {n} need {expected}"
    return None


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
    try:
        words, counters = await driver.run_job(job.state_dim, job.num_features, job.padd_mode,
                                               job.words, out_count, job.dv_cols)
    except EngineError as exc:
        dut._log.error("job %d failed: %s", frame.seq, exc)
        await driver.abort()
        return wire.encode_error(frame.seq, wire.ErrorCode.ENGINE, str(exc))
    return wire.encode_result(frame.seq, wire.JobReply(
        cycles=counters["cycles"], compute_cycles=counters["compute_cycles"],
        multiplications=counters["multiplications"], in_count=counters["in_count"],
        out_count=counters["out_count"], sim_cycles=counters["sim_cycles"],
        sim_wall_s=time.perf_counter() - start, sim_cpu_s=time.process_time() - cpu_start,
        words=words))
