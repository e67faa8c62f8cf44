"""Wire protocol between the Coprocessor (client) and the simulator (server).

Over a Unix-domain stream socket. Every message is one *frame*::

    u32  length            bytes that follow (header + payload), at most MAX_FRAME
    ---- header, 16 bytes
    4s   magic             b"CVAB"
    u16  version           PROTOCOL_VERSION
    u16  kind              Kind
    u32  seq               job sequence number chosen by the client, echoed in the reply
    u32  reserved          0
    ---- payload           depends on kind (below)

All integers and floats are little-endian; arrays are raw IEEE-754 binary64
(``<f8``), never pickled. Payloads:

* HELLO (server -> client, first frame after connecting):
  ``u32 x 10``: engine MAGIC, VERSION, LANES, MAX_N, MAX_STATE, OUT_WORDS,
  FP_LATENCY, GEOMETRY, server pid, harness (1 if the wide sim harness is used).
  Then ``u32 clock period in ps``.
* JOB (client -> server): ``u32 N, u32 n, u32 padd_mode, u32 dv_cols, u64 count`` then
  ``count`` float64: the engine's input stream (``fpga_sim.engine_format``). ``dv_cols``
  is the engine's DV_COLS register (bits 12:0 the dv columns that take part, bit 15 =
  the stream carries only those columns); 0 means all 13 (0x1FFF).

* RESULT (server -> client): ``u64 cycles, compute, muls, in_count, out_count,
  sim_cycles, f64 sim_wall_s, f64 sim_cpu_s, u64 count`` then ``count`` float64: the output
  stream words in stream order.
* ERROR (server -> client, or client -> client side): ``u32 code, u32 fatal``
  then a UTF-8 sentence. ``fatal`` = 1 means the server could not keep the
  framing in step and is dropping the connection (it connects again).
* PING / PONG, STOP / BYE: empty payloads.

A server that receives a frame it cannot decode replies with ERROR and keeps
serving; if even the length prefix is unusable it replies ERROR with ``fatal``,
closes the connection and connects again.
"""

from __future__ import annotations

import enum
import socket
import struct
import time
from dataclasses import dataclass

import numpy as np

# environment of the simulator process, set by the client
SOCKET_ENV = "COV_ACCEL_SIM_SOCKET"  # path of the Unix socket to connect to
PERIOD_ENV = "COV_ACCEL_SIM_PERIOD_PS"  # clock period

MAGIC = b"CVAB"
PROTOCOL_VERSION = 1
MAX_FRAME = 64 * 1024 * 1024  # bytes after the length prefix

_LEN = struct.Struct("<I")
_HEADER = struct.Struct("<4sHHII")
_HELLO = struct.Struct("<11I")
_JOB = struct.Struct("<IIIIQ")
_RESULT = struct.Struct("<QQQQQQddQ")
_ERROR = struct.Struct("<II")
ALL_DV_COLS = 0x1FFF  # DV_COLS with every dv column taking part


class Kind(enum.IntEnum):
    HELLO = 1
    JOB = 2
    RESULT = 3
    ERROR = 4
    PING = 5
    PONG = 6
    STOP = 7
    BYE = 8


class ErrorCode(enum.IntEnum):
    BAD_FRAME = 1  # the header or payload could not be decoded
    BAD_JOB = 2  # decodes, but the job is not one the engine can take
    ENGINE = 3  # the engine reported an error or the driver failed
    FRAMING = 4  # the length prefix is unusable: the server reconnects


class ProtocolError(Exception):
    """A frame that cannot be decoded (the message says why)."""

    def __init__(self, message: str, code: ErrorCode = ErrorCode.BAD_FRAME):
        super().__init__(message)
        self.code = code


class PeerClosed(ConnectionError):
    """The other end closed the connection."""


@dataclass(frozen=True)
class Frame:
    kind: Kind
    seq: int
    payload: bytes | memoryview


@dataclass(frozen=True)
class Hello:
    engine_magic: int
    engine_version: int
    lanes: int
    max_n: int
    max_state: int
    out_words: int
    fp_latency: int
    geometry: int
    pid: int
    harness: int
    clock_period_ps: int


@dataclass(frozen=True)
class JobRequest:
    state_dim: int
    num_features: int
    padd_mode: int
    words: np.ndarray  # float64, the input stream
    dv_cols: int = ALL_DV_COLS  # DV_COLS register: columns (bits 12:0), bit 15 packed


@dataclass(frozen=True)
class JobReply:
    cycles: int
    compute_cycles: int
    multiplications: int
    in_count: int
    out_count: int
    sim_cycles: int
    sim_wall_s: float
    sim_cpu_s: float  # CPU time of the simulator process for the job
    words: np.ndarray  # float64, the output stream


@dataclass(frozen=True)
class ErrorReply:
    code: int
    fatal: bool
    message: str


# ----------------------------------------------------------------- encoding

def encode(kind: Kind, seq: int = 0, payload: bytes | memoryview = b"") -> bytes:
    body_len = _HEADER.size + len(payload)
    return b"".join((_LEN.pack(body_len), _HEADER.pack(MAGIC, PROTOCOL_VERSION, int(kind),
                                                      seq & 0xFFFFFFFF, 0), payload))


def _f64(array: np.ndarray) -> bytes:
    return np.ascontiguousarray(array, dtype="<f8").tobytes()


def encode_hello(hello: Hello) -> bytes:
    return encode(Kind.HELLO, 0, _HELLO.pack(
        hello.engine_magic, hello.engine_version, hello.lanes, hello.max_n, hello.max_state,
        hello.out_words, hello.fp_latency, hello.geometry, hello.pid, hello.harness,
        hello.clock_period_ps))


def encode_job(seq: int, job: JobRequest) -> bytes:
    words = _f64(job.words)
    dv_cols = 0 if job.dv_cols == ALL_DV_COLS else job.dv_cols
    return encode(Kind.JOB, seq, _JOB.pack(job.state_dim, job.num_features, job.padd_mode,
                                           dv_cols, len(words) // 8) + words)


def encode_result(seq: int, reply: JobReply) -> bytes:
    words = _f64(reply.words)
    return encode(Kind.RESULT, seq, _RESULT.pack(
        reply.cycles, reply.compute_cycles, reply.multiplications, reply.in_count,
        reply.out_count, reply.sim_cycles, reply.sim_wall_s, reply.sim_cpu_s,
        len(words) // 8) + words)


def encode_error(seq: int, code: int, message: str, fatal: bool = False) -> bytes:
    return encode(Kind.ERROR, seq, _ERROR.pack(int(code), int(fatal)) + message.encode())


# ----------------------------------------------------------------- decoding

def parse_length(prefix: bytes) -> int:
    """The body length from a 4-byte prefix; ProtocolError(FRAMING) if unusable."""
    (length,) = _LEN.unpack(prefix)
    if length < _HEADER.size or length > MAX_FRAME:
        raise ProtocolError(f"frame length {length} is outside {_HEADER.size}..{MAX_FRAME} "
                            f"bytes", ErrorCode.FRAMING)
    return length


def parse_body(body: bytes | memoryview) -> Frame:
    """Split a frame body into header fields and payload (no payload decoding)."""
    if len(body) < _HEADER.size:
        raise ProtocolError(f"frame of {len(body)} bytes is shorter than the "
                            f"{_HEADER.size}-byte header")
    magic, version, kind, seq, _reserved = _HEADER.unpack_from(body)
    if magic != MAGIC:
        raise ProtocolError(f"bad magic {bytes(magic)!r}, expected {MAGIC!r}")
    if version != PROTOCOL_VERSION:
        raise ProtocolError(f"protocol version {version}, this side speaks {PROTOCOL_VERSION}")
    try:
        kind = Kind(kind)
    except ValueError:
        raise ProtocolError(f"unknown frame kind {kind}") from None
    return Frame(kind, seq, memoryview(body)[_HEADER.size:])


def _words(payload: memoryview, offset: int, count: int, what: str) -> np.ndarray:
    expected = offset + 8 * count
    if len(payload) != expected:
        raise ProtocolError(f"{what} payload is {len(payload)} bytes; its header announces "
                            f"{count} words ({expected} bytes)")
    return np.frombuffer(payload, dtype="<f8", count=count, offset=offset).astype(np.float64)


def decode_hello(frame: Frame) -> Hello:
    _expect(frame, Kind.HELLO)
    if len(frame.payload) != _HELLO.size:
        raise ProtocolError(f"HELLO payload is {len(frame.payload)} bytes, expected {_HELLO.size}")
    return Hello(*_HELLO.unpack_from(frame.payload))


def decode_job(frame: Frame) -> JobRequest:
    _expect(frame, Kind.JOB)
    if len(frame.payload) < _JOB.size:
        raise ProtocolError(f"JOB payload is {len(frame.payload)} bytes, shorter than its "
                            f"{_JOB.size}-byte fixed part")
    N, n, padd_mode, dv_cols, count = _JOB.unpack_from(frame.payload)
    words = _words(frame.payload, _JOB.size, count, "JOB")
    return JobRequest(N, n, padd_mode, words, dv_cols or ALL_DV_COLS)


def decode_result(frame: Frame) -> JobReply:
    _expect(frame, Kind.RESULT)
    if len(frame.payload) < _RESULT.size:
        raise ProtocolError(f"RESULT payload is {len(frame.payload)} bytes, shorter than its "
                            f"{_RESULT.size}-byte fixed part")
    *fields, count = _RESULT.unpack_from(frame.payload)
    words = _words(frame.payload, _RESULT.size, count, "RESULT")
    return JobReply(*fields, words=words)


def decode_error(frame: Frame) -> ErrorReply:
    _expect(frame, Kind.ERROR)
    if len(frame.payload) < _ERROR.size:
        raise ProtocolError("ERROR payload is shorter than its 8-byte fixed part")
    code, fatal = _ERROR.unpack_from(frame.payload)
    message = bytes(frame.payload[_ERROR.size:]).decode("utf-8", errors="replace")
    return ErrorReply(code, bool(fatal), message)


def _expect(frame: Frame, kind: Kind) -> None:
    if frame.kind != kind:
        raise ProtocolError(f"expected a {kind.name} frame, got {frame.kind.name}")


# --------------------------------------------------------------- socket I/O

def recv_exact(sock: socket.socket, size: int, deadline: float | None = None) -> bytearray:
    """Read exactly ``size`` bytes. ``deadline`` (time.monotonic()) -> TimeoutError;
    None blocks. PeerClosed if the connection ends first."""
    buf = bytearray(size)
    view = memoryview(buf)
    got = 0
    while got < size:
        if deadline is not None:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError(f"timed out after {got} of {size} bytes")
            sock.settimeout(remaining)
        else:
            sock.settimeout(None)
        try:
            n = sock.recv_into(view[got:], size - got)
        except TimeoutError:
            raise TimeoutError(f"timed out after {got} of {size} bytes") from None
        if n == 0:
            raise PeerClosed(f"connection closed after {got} of {size} bytes")
        got += n
    return buf


def recv_frame(sock: socket.socket, deadline: float | None = None) -> Frame:
    """Read one frame. ProtocolError(FRAMING) if the length prefix is unusable
    (nothing more is read); ProtocolError(BAD_FRAME) if the body does not decode
    (the whole body has been read, so the stream stays in step)."""
    length = parse_length(bytes(recv_exact(sock, _LEN.size, deadline)))
    body = recv_exact(sock, length, deadline)
    return parse_body(body)


def send_frame(sock: socket.socket, data: bytes, deadline: float | None = None) -> None:
    if deadline is not None:
        sock.settimeout(max(deadline - time.monotonic(), 1e-3))
    else:
        sock.settimeout(None)
    sock.sendall(data)
