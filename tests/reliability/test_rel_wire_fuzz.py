"""Wire protocol fuzz, straight into the simulator's socket (no Coprocessor client):
random bodies, truncated frames, wrong magic / versions / kinds, JOB payloads whose
counts or sizes lie, length prefixes that lie (too long, too short, unusable), and
pickle payloads. Every one is rejected (an ERROR reply, or for an unusable length a
fatal ERROR and a reconnection), the simulator keeps serving (same process, PING
answered), real jobs in between stay bit for bit equal to ``block_augment``, and
nothing is unpickled (a pickle that would create a file creates none).

CI: 200 generated frames; ``-m slow``: 2,000.
"""

from __future__ import annotations

import os
import pickle
import struct
import time

import numpy as np
import pytest
from bridge_jobs import random_job
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rel_helpers import SimServer, report

from fpga_sim import block_augment
from fpga_sim import engine_format as fmt
from fpga_sim import protocol as wire
from fpga_sim.engine_format import assemble

CI = settings(max_examples=200, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck), print_blob=True)
SLOW = settings(max_examples=2000, deadline=None, database=None,
                suppress_health_check=list(HealthCheck), print_blob=True)
HEADER = struct.Struct("<4sHHII")
FILLER = bytes(1 << 20)
STATS = {"frames": 0, "errors": 0, "fatal": 0, "reconnects": 0, "jobs": 0}


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    server = SimServer(tmp_path_factory.mktemp("wire_fuzz"))
    yield server
    server.close()


def _send(sim: SimServer, data: bytes) -> None:
    try:
        sim.conn.sendall(data)
    except (BrokenPipeError, ConnectionResetError):
        pass  # the server dropped the connection (fatal framing): resync reconnects


def resync(sim: SimServer, seq: int, timeout_s: float = 60.0) -> dict:
    """PING until the PONG of ``seq`` comes back; count the ERROR replies seen and
    follow the server to a new connection after a fatal one."""
    seen = {"errors": 0, "fatal": 0, "reconnects": 0}
    deadline = time.monotonic() + timeout_s
    ping = wire.encode(wire.Kind.PING, seq)
    _send(sim, ping)
    while time.monotonic() < deadline:
        try:
            frame = wire.recv_frame(sim.conn, min(deadline, time.monotonic() + 0.5))
        except TimeoutError:
            # a length that lies (up to 64 MiB) still swallows bytes: feed it zeros
            # (once its body is complete, the zeros are an unusable length: a fatal
            # ERROR and a reconnection follow), then ask again
            _send(sim, FILLER)
            _send(sim, ping)
            continue
        except (wire.PeerClosed, ConnectionError):
            sim.accept()
            seen["reconnects"] += 1
            _send(sim, ping)
            continue
        if frame.kind == wire.Kind.ERROR:
            err = wire.decode_error(frame)
            seen["errors"] += 1
            assert err.code in set(wire.ErrorCode), err
            if err.fatal:
                seen["fatal"] += 1
                sim.accept()
                seen["reconnects"] += 1
                _send(sim, ping)
            continue
        if frame.kind == wire.Kind.PONG and frame.seq == seq:
            return seen
        assert frame.kind == wire.Kind.PONG, f"unexpected {frame.kind.name} reply"
    raise AssertionError(f"the simulator did not answer PING {seq} within {timeout_s} s; "
                         f"log:\n{sim.log_path.read_text(errors='replace')[-2000:]}")


def real_job(sim: SimServer, seed: int) -> None:
    rng = np.random.default_rng(seed)
    job = random_job(rng, int(rng.integers(0, 4)), int(rng.integers(1, 5)))
    P, dv, dd, padd = job
    words = fmt.input_words(P, dv, dd, padd)
    seq = 1_000_000 + seed
    sim.conn.sendall(wire.encode_job(seq, wire.JobRequest(P.shape[0], dv.shape[0], 0, words)))
    frame = wire.recv_frame(sim.conn, time.monotonic() + 60)
    assert frame.kind == wire.Kind.RESULT and frame.seq == seq, frame.kind
    reply = wire.decode_result(frame)
    got = assemble(P, dv.shape[0], reply.words)
    assert np.array_equal(got.view(np.uint64), block_augment(*job).view(np.uint64))
    STATS["jobs"] += 1


def _job_payload(rng, N: int, n: int, padd_mode: int, count: int | None = None) -> bytes:
    expected = fmt.in_words(N, n, padd_mode) if N * n < 10**5 else 16
    words = rng.standard_normal(expected if count is None else count)
    return struct.pack("<IIIIQ", N, n, padd_mode, 0, len(words)) + words.astype("<f8").tobytes()


@st.composite
def bad_frames(draw) -> tuple[str, bytes]:
    """(what, bytes to write) of one malformed frame."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    kind = draw(st.sampled_from(("random_body", "header", "truncated_job", "lying_count",
                                 "bad_job", "length_long", "length_short", "length_unusable",
                                 "raw_random", "pickle")))
    if kind == "random_body":
        body = draw(st.binary(min_size=0, max_size=300))
        return kind, struct.pack("<I", len(body)) + body
    if kind == "header":
        magic = draw(st.sampled_from((wire.MAGIC, b"CVAC", b"\0\0\0\0", b"cvab")))
        version = draw(st.sampled_from((wire.PROTOCOL_VERSION, 0, 2, 0xFFFF)))
        k = draw(st.sampled_from((0, 1, 3, 4, 6, 8, 9, 100, 0xFFFF)))  # never a request kind
        payload = draw(st.binary(max_size=64))
        body = HEADER.pack(magic, version, k, draw(st.integers(0, 2**32 - 1)), 0) + payload
        return f"{kind} {magic!r} v{version} k{k}", struct.pack("<I", len(body)) + body
    if kind == "truncated_job":
        N, n = 13 + int(rng.integers(0, 20)), int(rng.integers(1, 17))
        payload = _job_payload(rng, N, n, 0)
        cut = draw(st.integers(0, len(payload) - 1))
        return f"{kind} at {cut}", wire.encode(wire.Kind.JOB, 7, payload[:cut])
    if kind == "lying_count":
        N, n = 13 + int(rng.integers(0, 20)), int(rng.integers(1, 17))
        payload = bytearray(_job_payload(rng, N, n, 0))
        lie = draw(st.sampled_from((0, 1, 2**32, 2**63, 2**64 - 1)))
        struct.pack_into("<Q", payload, 16, lie)
        return f"{kind} {lie}", wire.encode(wire.Kind.JOB, 7, bytes(payload))
    if kind == "bad_job":  # decodes, but not a job the engine takes (count consistent)
        N = draw(st.sampled_from((0, 12, 134, 10**6, 2**32 - 1, 13, 19)))
        n = draw(st.sampled_from((0, 17, 10**6, 1, 3)))
        mode = draw(st.sampled_from((0, 1, 2, 2**31)))
        if 13 <= N <= 133 and 1 <= n <= 16 and mode in (0, 1):
            count = fmt.in_words(N, n, mode) + draw(st.sampled_from((-1, 1, 100)))
        else:
            count = draw(st.integers(0, 50))
        return f"{kind} N{N} n{n} mode{mode}", wire.encode(
            wire.Kind.JOB, 9, _job_payload(rng, N, n, mode, count))
    if kind == "length_long":  # the prefix announces more than is sent
        body = wire.encode(wire.Kind.PING, 3)[4:]
        extra = draw(st.integers(1, 200))
        return f"{kind} +{extra}", struct.pack("<I", len(body) + extra) + body
    if kind == "length_short":  # the prefix announces less: the rest looks like a frame
        body = wire.encode(wire.Kind.JOB, 5, _job_payload(rng, 13, 1, 0))[4:]
        less = draw(st.integers(1, len(body) - 16))
        return f"{kind} -{less}", struct.pack("<I", len(body) - less) + body
    if kind == "length_unusable":
        length = draw(st.sampled_from((0, 1, 15, wire.MAX_FRAME + 1, 2**32 - 1)))
        return f"{kind} {length}", struct.pack("<I", length) + os.urandom(8)
    if kind == "raw_random":
        return kind, draw(st.binary(min_size=1, max_size=100))
    # a pickle: raw, as a frame body, and as a JOB payload
    data = pickle.dumps({"N": 13, "n": 1, "words": list(range(8))})
    where = draw(st.sampled_from(("raw", "body", "payload")))
    if where == "raw":
        return "pickle raw", data
    if where == "body":
        return "pickle body", struct.pack("<I", len(data)) + data
    return "pickle payload", wire.encode(wire.Kind.JOB, 11, data)


def _fuzz_one(sim: SimServer, frame) -> None:
    what, data = frame
    pid = sim.proc.pid
    _send(sim, data)
    STATS["frames"] += 1
    seq = STATS["frames"]
    seen = resync(sim, seq)
    for key in ("errors", "fatal", "reconnects"):
        STATS[key] += seen[key]
    if not what.startswith("length_long"):  # the others must be answered with an ERROR
        assert seen["errors"] >= 1, f"{what}: no ERROR reply"
    assert sim.proc.poll() is None and sim.proc.pid == pid, f"{what}: the simulator died"
    if seq % 25 == 0:
        real_job(sim, seq)


def test_simulator_serves_before_fuzzing(sim):
    real_job(sim, 0)


@CI
@given(frame=bad_frames())
def test_malformed_frames_rejected(sim, frame):
    _fuzz_one(sim, frame)


@pytest.mark.slow
@SLOW
@given(frame=bad_frames())
def test_malformed_frames_rejected_slow(sim, frame):
    _fuzz_one(sim, frame)


class _Canary:
    """Unpickling this creates a directory: the proof that nothing is unpickled."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (os.makedirs, (self.path,))


def test_pickle_with_side_effect_is_not_unpickled(sim, tmp_path):
    marker = tmp_path / "unpickled"
    data = pickle.dumps(_Canary(str(marker)))
    for frame in (data, struct.pack("<I", len(data)) + data,
                  wire.encode(wire.Kind.JOB, 1, data), wire.encode(wire.Kind.PING, 2, data)):
        _send(sim, frame)
        STATS["frames"] += 1
        resync(sim, 500_000 + STATS["frames"])
    assert not marker.exists(), "a pickle sent to the simulator was unpickled"


def test_still_serving_after_fuzz(sim):
    real_job(sim, 99)
    assert sim.proc.poll() is None


@pytest.fixture(scope="module", autouse=True)
def _figures(sim):
    yield
    assert sim.proc.poll() is None
    report(f"wire fuzz: {STATS['frames']} malformed frames sent, {STATS['errors']} ERROR "
           f"replies ({STATS['fatal']} fatal: framing lost, {STATS['reconnects']} "
           f"reconnections), {STATS['jobs']} real jobs bit-exact in between, one simulator "
           f"process (pid {sim.proc.pid}) throughout")
