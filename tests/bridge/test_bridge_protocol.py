"""The wire protocol and the output index map, without a simulator."""

from __future__ import annotations

import socket
import struct

import numpy as np
import pytest
from bridge_jobs import random_job

from fpga_sim import block_augment
from fpga_sim import engine_format as fmt
from fpga_sim import protocol as wire
from fpga_sim.engine_format import assemble


def _roundtrip(data: bytes) -> wire.Frame:
    a, b = socket.socketpair()
    try:
        a.sendall(data)
        return wire.recv_frame(b, deadline=None)
    finally:
        a.close()
        b.close()


def test_job_and_result_roundtrip():
    words = np.array([1.5, -0.0, 5e-324, np.pi])
    frame = _roundtrip(wire.encode_job(7, wire.JobRequest(13, 1, 0, words)))
    assert frame.kind == wire.Kind.JOB and frame.seq == 7
    job = wire.decode_job(frame)
    assert (job.state_dim, job.num_features, job.padd_mode) == (13, 1, 0)
    assert job.words.view(np.uint64).tolist() == words.view(np.uint64).tolist()
    reply = wire.JobReply(10, 5, 99, 4, 3, 12, 0.25, 0.125, words[:3])
    got = wire.decode_result(_roundtrip(wire.encode_result(9, reply)))
    fields = (got.cycles, got.compute_cycles, got.multiplications, got.sim_wall_s, got.sim_cpu_s)
    assert fields == (10, 5, 99, 0.25, 0.125)
    assert got.words.view(np.uint64).tolist() == words[:3].view(np.uint64).tolist()


def test_frames_are_little_endian_raw_float64():
    data = wire.encode_job(1, wire.JobRequest(13, 1, 0, np.array([1.0])))
    length, magic, version, kind, seq, _ = struct.unpack_from("<I4sHHII", data)
    assert (length, magic, version, kind, seq) == (len(data) - 4, b"CVAB", 1, 2, 1)
    assert data[-8:] == struct.pack("<d", 1.0)


def test_error_roundtrip():
    err = wire.decode_error(_roundtrip(wire.encode_error(3, 2, "n is too large", fatal=True)))
    assert (err.code, err.fatal, err.message) == (2, True, "n is too large")


@pytest.mark.parametrize("body, text", [
    (b"XXXX" + b"\0" * 12, "bad magic"),
    (struct.pack("<4sHHII", b"CVAB", 9, 2, 0, 0), "protocol version"),
    (struct.pack("<4sHHII", b"CVAB", 1, 99, 0, 0), "unknown frame kind"),
])
def test_bad_header(body, text):
    with pytest.raises(wire.ProtocolError, match=text):
        wire.parse_body(body)


def test_bad_lengths():
    with pytest.raises(wire.ProtocolError) as info:
        wire.parse_length(struct.pack("<I", wire.MAX_FRAME + 1))
    assert info.value.code == wire.ErrorCode.FRAMING
    with pytest.raises(wire.ProtocolError):
        wire.parse_length(struct.pack("<I", 3))
    # a JOB whose announced word count disagrees with its payload
    data = bytearray(wire.encode_job(1, wire.JobRequest(13, 1, 0, np.zeros(4))))
    struct.pack_into("<Q", data, 4 + 16 + 16, 5)
    with pytest.raises(wire.ProtocolError, match="announces 5 words"):
        wire.decode_job(_roundtrip(bytes(data)))


def test_recv_timeout_and_eof():
    a, b = socket.socketpair()
    a.sendall(b"\x10\x00")
    import time
    with pytest.raises(TimeoutError):
        wire.recv_frame(b, deadline=time.monotonic() + 0.05)
    a.close()
    with pytest.raises(wire.PeerClosed):
        wire.recv_frame(b, deadline=time.monotonic() + 1)
    b.close()


def _stream_words(cov, N, n):
    """The engine's output stream for a known result (inverse of the README order)."""
    words = [cov[N + 6 * k + i, c] for k in range(n) for c in range(N) for i in range(6)]
    for k in range(n):
        for j in range(k + 1):
            for ll in range(6):
                for i in range(6):
                    if j < k or i >= ll:
                        words.append(cov[N + 6 * k + i, N + 6 * j + ll])
    return np.array(words)


@pytest.mark.parametrize("m, n", [(0, 1), (1, 3), (5, 7)])
def test_assemble_matches_golden(m, n):
    rng = np.random.default_rng(m * 100 + n)
    job = random_job(rng, m, n)
    golden = block_augment(*job)
    N = job[0].shape[0]
    w = _stream_words(golden, N, n)
    assert len(w) == fmt.out_words(N, n)
    ours = assemble(job[0], n, w)
    assert np.array_equal(ours.view(np.uint64), golden.view(np.uint64))


def test_input_words_order():
    rng = np.random.default_rng(5)
    P, dv, dd, padd = random_job(rng, 1, 2)
    w = fmt.input_words(P, dv, dd, padd)
    assert len(w) == fmt.in_words(19, 2, 0)
    # rtl/README.md: shared Padd, record 0, Pv column by column, records 1..; a record
    # is dv_k and dd_k column by column (per-feature mode: then Padd_k row-major)
    def record(k):
        return np.concatenate([dv[k].T.ravel(), dd[k].T.ravel()])

    ref = np.concatenate([padd.ravel(), record(0), P[:13].T.ravel(), record(1)])
    assert np.array_equal(w, ref)
    pf = np.stack([padd, 2 * padd])
    w = fmt.input_words(P, dv, dd, pf)
    assert len(w) == fmt.in_words(19, 2, 1)
    ref = np.concatenate([record(0), pf[0].ravel(), P[:13].T.ravel(), record(1), pf[1].ravel()])
    assert np.array_equal(w, ref)
    # packed (DV_PACKED): only the DV_COLS columns of each dv_k, in increasing order
    cols = 0b1000000100101
    w = fmt.input_words(P, dv, dd, padd, cols)
    assert len(w) == fmt.in_words(19, 2, 0, cols) == 13 * 19 + (24 + 18) * 2 + 9

    def packed(k):
        return np.concatenate([dv[k][:, [0, 2, 5, 12]].T.ravel(), dd[k].T.ravel()])

    assert np.array_equal(w, np.concatenate([padd.ravel(), packed(0), P[:13].T.ravel(),
                                             packed(1)]))


def test_job_frame_carries_dv_cols():
    words = np.arange(5.0)
    for reg, back in ((fmt.ALL_COLS, fmt.ALL_COLS), (fmt.CIVERA_COLS | fmt.DV_PACKED,
                                                      fmt.CIVERA_COLS | fmt.DV_PACKED)):
        frame = wire.parse_body(wire.encode_job(3, wire.JobRequest(13, 1, 0, words, reg))[4:])
        assert wire.decode_job(frame).dv_cols == back
