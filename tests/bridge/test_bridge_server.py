"""The sim server on its own: the test is the parent and speaks the protocol."""

from __future__ import annotations

import socket
import struct
import subprocess
import time

import numpy as np
import pytest
from bridge_jobs import random_job

from fpga_sim import block_augment
from fpga_sim import engine_format as fmt
from fpga_sim import protocol as wire
from fpga_sim.build import EngineConfig, build_engine
from fpga_sim.engine_format import assemble
from fpga_sim.protocol import SOCKET_ENV
from fpga_sim.simulator import simulator_env


@pytest.fixture
def server(tmp_path):
    model = build_engine(EngineConfig(lanes=6, max_n=16, max_state=133), harness=True,
                         log=lambda m: None)
    folder = tmp_path / "sock"
    folder.mkdir(mode=0o700)
    path = str(folder / "s")
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path)
    listener.listen(2)
    listener.settimeout(60)
    env = simulator_env(model, "fpga_sim.sim_server", extra={SOCKET_ENV: path,
                                                            "COCOTB_LOG_LEVEL": "WARNING"})
    log = open(tmp_path / "sim.log", "wb")
    proc = subprocess.Popen([str(model.executable)], env=env, cwd=tmp_path, stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True)
    conn, _ = listener.accept()
    hello = wire.decode_hello(wire.recv_frame(conn, time.monotonic() + 30))
    yield proc, listener, conn, hello
    conn.close()
    listener.close()
    if proc.poll() is None:
        proc.kill()
    proc.wait()
    log.close()


def _ask(conn, data, timeout=30.0) -> wire.Frame:
    wire.send_frame(conn, data)
    return wire.recv_frame(conn, time.monotonic() + timeout)


def _job_frame(seq, job):
    P, dv, dd, padd = job
    words = fmt.input_words(P, dv, dd, padd)
    return wire.encode_job(seq, wire.JobRequest(P.shape[0], dv.shape[0], 0, words))


def test_hello_and_job(server):
    proc, _, conn, hello = server
    assert (hello.lanes, hello.max_n, hello.max_state, hello.out_words) == (6, 16, 133, 4)
    assert hello.pid == proc.pid and hello.harness == 1
    assert _ask(conn, wire.encode(wire.Kind.PING, 5)).kind == wire.Kind.PONG
    job = random_job(np.random.default_rng(1), 1, 2)
    frame = _ask(conn, _job_frame(42, job))
    assert frame.kind == wire.Kind.RESULT and frame.seq == 42
    reply = wire.decode_result(frame)
    cov = assemble(job[0], 2, reply.words)
    assert np.array_equal(cov.view(np.uint64), block_augment(*job).view(np.uint64))


@pytest.mark.parametrize("data, text", [
    (struct.pack("<I", 20) + b"NOPE" + b"\0" * 16, "bad magic"),
    (struct.pack("<I4sHHII", 16, b"CVAB", 7, 2, 1, 0), "protocol version 7"),
    (wire.encode(wire.Kind.JOB, 3, b"\0" * 5), "shorter than its"),
    (wire.encode(wire.Kind.HELLO, 3), "not a request"),
])
def test_malformed_frame_gets_error_and_server_keeps_serving(server, data, text):
    _, _, conn, _ = server
    frame = _ask(conn, data)
    err = wire.decode_error(frame)
    assert frame.kind == wire.Kind.ERROR and not err.fatal
    assert text in err.message
    job = random_job(np.random.default_rng(2), 0, 1)
    assert _ask(conn, _job_frame(1, job)).kind == wire.Kind.RESULT


def test_bad_jobs_are_refused(server):
    _, _, conn, _ = server
    too_many = wire.JobRequest(13, 17, 0, np.zeros(fmt.in_words(13, 17, 0)))
    err = wire.decode_error(_ask(conn, wire.encode_job(1, too_many)))
    assert "MAX_N" in err.message
    short = wire.JobRequest(13, 1, 0, np.zeros(10))
    err = wire.decode_error(_ask(conn, wire.encode_job(2, short)))
    assert "input words" in err.message
    job = random_job(np.random.default_rng(3), 0, 1)
    assert _ask(conn, _job_frame(3, job)).kind == wire.Kind.RESULT


def test_lost_framing_reconnects(server):
    _, listener, conn, _ = server
    err = wire.decode_error(_ask(conn, b"\xff\xff\xff\xff"))
    assert err.fatal and "framing" in err.message
    conn2, _ = listener.accept()
    wire.decode_hello(wire.recv_frame(conn2, time.monotonic() + 30))
    job = random_job(np.random.default_rng(4), 0, 2)
    assert _ask(conn2, _job_frame(1, job)).kind == wire.Kind.RESULT
    conn2.close()


def test_stop_and_parent_gone(server):
    proc, _, conn, _ = server
    assert _ask(conn, wire.encode(wire.Kind.STOP, 9)).kind == wire.Kind.BYE
    assert proc.wait(timeout=30) == 0
