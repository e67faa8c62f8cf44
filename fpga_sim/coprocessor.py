"""The simulated FPGA as a device: ``Coprocessor``.

::

    from fpga_sim import Coprocessor
    with Coprocessor(lanes=36, clock_hz=125e6) as cop:
        r = cop.compute(P, dydxv, dydhd, padd)     # same arguments as block_augment
        r.covariance, r.compute_cycles, r.total_cycles, r.fpga_time_s, r.wall_s

``start()`` builds the Verilator model if the cache does not hold it yet
(``fpga_sim.build``), starts ``pool_size`` simulator processes (each a cocotb
``fpga_sim.sim_server`` connected to its own Unix socket in a private 0700
directory) and waits for their HELLO. ``compute`` validates the job with the
shared ``validate_job`` (raising ``ValidationError``), hands it to an idle
simulator and waits for the reply within a timeout that grows with the job size.
If the simulator dies, hangs or breaks the protocol, it is killed (its whole
process group), restarted, and ``compute`` raises ``CoprocessorError`` with a
sentence saying what happened; the next job runs on the fresh simulator.
``compute`` is thread-safe: callers queue for a free simulator.
"""

from __future__ import annotations

import functools
import os
import queue
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fpga_sim import protocol as wire
from fpga_sim.protocol import PERIOD_ENV, SOCKET_ENV
from fpga_sim.validation import Job, Limits, ValidationError, validate_job

if TYPE_CHECKING:
    from fpga_sim.build import BuiltModel, EngineConfig

# fpga_sim.build is imported when needed, not at import time: `import fpga_sim` stays
# light, and `python -m fpga_sim.build` does not find itself imported already.

SERVER_MODULE = "fpga_sim.sim_server"

# Timeout model: base + (words moved + modeled cycles) x allowance. The allowances
# are about 10x what this machine needs (bench_bridge prints the measured rates).
WORD_ALLOWANCE_S = 20e-6
CYCLE_ALLOWANCE_S = 40e-6
DEFAULT_BASE_TIMEOUT_S = 10.0
_DEFAULT_LIMITS = Limits()


class CoprocessorError(RuntimeError):
    """The simulated coprocessor could not compute the job (died, hung, protocol
    error, engine error). The message is one sentence meant for the caller."""


@dataclass(frozen=True, eq=False)
class CoprocessorResult:
    covariance: np.ndarray  # (N + 6n, N + 6n)
    compute_cycles: int  # engine COMPUTE counter
    total_cycles: int  # engine CYCLES counter (START to the last output beat)
    multiplications: int  # engine MULS counter
    lanes: int
    fpga_time_s: float  # total_cycles at clock_hz
    sim_wall_s: float  # wall time inside the simulator for this job
    wall_s: float  # wall time of compute(), validation to assembled matrix
    clock_hz: float = 125e6
    in_words: int = 0  # input stream words (= input transfer cycles at 64 bit)
    out_words: int = 0  # output stream words
    out_beats: int = 0  # output beats (OUT_WORDS words each)
    sim_cycles: int = 0  # simulated cycles the job took, AXI4-Lite accesses included
    sim_cpu_s: float = 0.0  # CPU time the simulator process spent on the job
    simulator_pid: int = 0


@dataclass
class _Config:
    engine: EngineConfig
    harness: bool
    clock_hz: float
    base_timeout_s: float
    startup_timeout_s: float
    cache: Path | None
    extra_env: dict[str, str] = field(default_factory=dict)


def _default_log(message: str) -> None:
    print(f"[fpga_sim] {message}", file=sys.stderr, flush=True)


# ------------------------------------------------------------ index maps

@functools.lru_cache(maxsize=8)
def _output_map(N: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Flat positions (lower, mirror) in the (N+6n)^2 matrix of each output word,
    in stream order (rtl/README.md, Output stream)."""
    D = N + 6 * n
    # L_k blocks column by column: word (k, c, i) -> row N + 6k + i, column c
    k, c, i = np.meshgrid(np.arange(n), np.arange(N), np.arange(6), indexing="ij")
    l_rows = (N + 6 * k + i).ravel()
    l_cols = c.ravel()
    # F blocks: pairs (k, j <= k) row-major, inside each (l, i), i >= l on the diagonal
    K, J = np.tril_indices(n)
    ll, ii = np.meshgrid(np.arange(6), np.arange(6), indexing="ij")
    ll, ii = ll.ravel(), ii.ravel()
    keep = ~((K == J)[:, None] & (ii < ll)[None, :])
    f_rows = (N + 6 * K[:, None] + ii[None, :])[keep]
    f_cols = (N + 6 * J[:, None] + ll[None, :])[keep]
    rows = np.concatenate([l_rows, f_rows])
    cols = np.concatenate([l_cols, f_cols])
    lower = rows * D + cols
    mirror = cols * D + rows
    lower.setflags(write=False)
    mirror.setflags(write=False)
    return lower, mirror


def assemble(P: np.ndarray, n: int, words: np.ndarray) -> np.ndarray:
    """The augmented covariance from the prior and the engine's output words."""
    N = P.shape[0]
    D = N + 6 * n
    lower, mirror = _output_map(N, n)
    if len(words) != len(lower):
        raise CoprocessorError(f"the simulator returned {len(words)} result words; "
                               f"N = {N}, n = {n} need {len(lower)}.")
    out = np.empty((D, D), dtype=np.float64)
    out[:N, :N] = P
    flat = out.reshape(-1)
    flat[lower] = words
    flat[mirror] = words
    return out


# ----------------------------------------------------------------- worker

class _Failure(Exception):
    """Internal: the worker failed; ``restart`` says whether it must be restarted."""

    def __init__(self, message: str, restart: bool):
        super().__init__(message)
        self.restart = restart


def _kill_group(proc: subprocess.Popen | None) -> None:
    if proc is None:
        return
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            try:
                proc.kill()
            except ProcessLookupError:
                pass
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        pass
    # whatever the simulator may have started in its group
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def _exit_text(code: int | None) -> str:
    if code is None:
        return "still running"
    if code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


class _Worker:
    """One simulator process and its socket."""

    def __init__(self, index: int, model: BuiltModel, config: _Config, log):
        self.index = index
        self.model = model
        self.config = config
        self.log = log
        self.proc: subprocess.Popen | None = None
        self.conn: socket.socket | None = None
        self.listener: socket.socket | None = None
        self.dir: Path | None = None
        self.hello: wire.Hello | None = None
        self.closed = False
        self.seq = 0
        self.starts = 0
        self._state = threading.Lock()  # process/socket transitions

    # ---- life cycle
    def start(self) -> None:
        with self._state:
            if self.closed:
                raise _Failure("the Coprocessor is closed.", restart=False)
            self._spawn()
        try:
            self._handshake()
        except BaseException:
            self.kill()
            raise

    def _spawn(self) -> None:
        self._teardown()
        self.dir = Path(tempfile.mkdtemp(prefix=f"cov_accel_sim{self.index}_"))
        os.chmod(self.dir, 0o700)
        path = str(self.dir / "sim.sock")
        listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        listener.bind(path)
        os.chmod(path, 0o600)
        listener.listen(2)
        self.listener = listener
        period_ps = max(int(round(1e12 / self.config.clock_hz)), 2)
        period_ps += period_ps % 2  # cocotb's Clock wants an even period
        from fpga_sim.build import simulator_env

        env = simulator_env(self.model, SERVER_MODULE, extra={
            SOCKET_ENV: path, PERIOD_ENV: str(period_ps),
            "COCOTB_LOG_LEVEL": os.environ.get("COV_ACCEL_SIM_LOG_LEVEL", "WARNING"),
            "COCOTB_RESULTS_FILE": str(self.dir / "results.xml"),
            **self.config.extra_env})
        self.log_path = self.dir / "sim.log"
        with open(self.log_path, "wb") as log_file:
            self.proc = subprocess.Popen([str(self.model.executable)], cwd=self.dir, env=env,
                                         stdin=subprocess.DEVNULL, stdout=log_file,
                                         stderr=subprocess.STDOUT, start_new_session=True)
        self.starts += 1

    def _handshake(self) -> None:
        deadline = time.monotonic() + self.config.startup_timeout_s
        self.conn = self._accept(deadline, "start-up")
        try:
            frame = wire.recv_frame(self.conn, deadline)
            hello = wire.decode_hello(frame)
        except (TimeoutError, wire.PeerClosed, ConnectionError, wire.ProtocolError) as exc:
            raise _Failure(f"the simulator did not say HELLO ({exc}); {self._log_tail()}",
                           restart=False) from None
        engine = self.config.engine
        if (hello.lanes, hello.max_n, hello.max_state, hello.out_words) != (
                engine.lanes, engine.max_n, engine.max_state, engine.out_words):
            raise _Failure(f"the simulator's engine has LANES={hello.lanes} MAX_N={hello.max_n} "
                           f"MAX_STATE={hello.max_state} OUT_WORDS={hello.out_words}, not the "
                           f"configured {engine.describe()}.", restart=False)
        self.hello = hello

    def _accept(self, deadline: float, what: str) -> socket.socket:
        assert self.listener is not None
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise _Failure(f"the simulator did not connect within "
                               f"{self.config.startup_timeout_s:.0f} s of {what}; "
                               f"{self._log_tail()}", restart=False)
            self.listener.settimeout(min(remaining, 0.2))
            try:
                conn, _ = self.listener.accept()
                return conn
            except TimeoutError:
                code = self.proc.poll() if self.proc else None
                if code is not None:
                    raise _Failure(f"the simulator exited during {what} ({_exit_text(code)}); "
                                   f"{self._log_tail()}", restart=False) from None

    def _log_tail(self, lines: int = 12) -> str:
        try:
            text = self.log_path.read_text(errors="replace").strip().splitlines()
        except (OSError, AttributeError):
            return "no simulator log"
        tail = " | ".join(t.strip() for t in text[-lines:] if t.strip())
        return f"simulator log {self.log_path}: {tail or '(empty)'}"

    def kill(self) -> None:
        """Kill the process group and drop the sockets (idempotent, any thread)."""
        with self._state:
            self._teardown()

    def _teardown(self) -> None:
        for sock in (self.conn, self.listener):
            if sock is not None:
                try:
                    sock.close()
                except OSError:
                    pass
        self.conn = self.listener = None
        _kill_group(self.proc)
        if self.dir is not None:
            keep = os.environ.get("COV_ACCEL_KEEP_SIM_DIR")
            if not keep:
                shutil.rmtree(self.dir, ignore_errors=True)
            self.dir = None

    def stop(self, timeout: float = 5.0) -> None:
        """Ask the simulator to stop (STOP/BYE), then make sure it is gone."""
        conn = self.conn
        if conn is not None and self.proc is not None and self.proc.poll() is None:
            try:
                deadline = time.monotonic() + timeout
                wire.send_frame(conn, wire.encode(wire.Kind.STOP, 0), deadline)
                wire.recv_frame(conn, deadline)
                self.proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
            except (OSError, TimeoutError, wire.ProtocolError, subprocess.TimeoutExpired):
                pass
        self.kill()

    @property
    def pid(self) -> int:
        return self.proc.pid if self.proc else 0

    # ---- one request
    def alive(self) -> bool:
        return self.conn is not None and self.proc is not None and self.proc.poll() is None

    def request(self, data: bytes, seq: int, timeout: float) -> wire.Frame:
        """Send one request and return its reply frame (RESULT or ERROR for ``seq``).

        Unsolicited ERROR frames (replies to garbage someone else wrote into the
        socket) are skipped; if the server lost the framing and reconnected, the
        request is sent again on the new connection (it was never executed)."""
        if self.closed:
            raise _Failure("the Coprocessor was closed while the job was running.",
                           restart=False)
        if not self.alive():
            raise _Failure("the simulator is not running.", restart=True)
        pid = self.pid
        deadline = time.monotonic() + timeout
        resent = False
        reconnect_first = False
        while True:
            try:
                if reconnect_first:
                    self._reconnect(deadline)
                wire.send_frame(self.conn, data, deadline)
                while True:
                    frame = wire.recv_frame(self.conn, deadline)
                    if frame.kind == wire.Kind.ERROR:
                        err = wire.decode_error(frame)
                        if err.fatal:
                            if resent:
                                raise _Failure(f"the simulator lost the framing twice "
                                               f"({err.message})", restart=True)
                            self._reconnect(deadline)
                            wire.send_frame(self.conn, data, deadline)
                            resent = True
                            continue
                        if frame.seq != seq:
                            self.log(f"simulator {self.index}: ignored an error reply to a "
                                     f"frame this client did not send: {err.message}")
                            continue
                        return frame
                    if frame.seq != seq:
                        raise _Failure(f"the simulator answered job {frame.seq} instead of "
                                       f"job {seq}", restart=True)
                    return frame
            except TimeoutError:
                if self.closed:
                    raise _Failure("the Coprocessor was closed while the job was running.",
                                   restart=False) from None
                raise _Failure(f"the simulator (pid {pid}) did not answer within "
                               f"{timeout:.1f} s (hung or stopped)", restart=True) from None
            except (wire.PeerClosed, OSError) as exc:
                if self.closed:
                    raise _Failure("the Coprocessor was closed while the job was running.",
                                   restart=False) from None
                code = None
                if self.proc is not None:
                    try:
                        code = self.proc.wait(timeout=2)
                    except subprocess.TimeoutExpired:
                        code = None
                if code is None and not resent:
                    # Still running, but the connection is gone: the server lost the
                    # framing (garbage in the socket) and hung up before it could read
                    # this request, so its fatal ERROR was never read here. It is
                    # reconnecting: take the new connection and send the request again,
                    # with the job's full timeout (it has not run yet).
                    reconnect_first = resent = True
                    deadline = time.monotonic() + timeout
                    continue
                how = _exit_text(code) if code is not None else f"connection lost: {exc}"
                raise _Failure(f"the simulator process (pid {pid}) died during the job "
                               f"({how})", restart=True) from None
            except wire.ProtocolError as exc:
                raise _Failure(f"the simulator sent a malformed frame ({exc})",
                               restart=True) from None

    def _reconnect(self, deadline: float) -> None:
        if self.conn is not None:
            self.conn.close()
        self.conn = self._accept(deadline, "reconnecting")
        self.hello = wire.decode_hello(wire.recv_frame(self.conn, deadline))


# ------------------------------------------------------------ coprocessor

class Coprocessor:
    """The simulated FPGA coprocessor (see the module docstring).

    ``lanes``, ``limits.max_features`` (MAX_N) and ``limits.max_state_dim``
    (MAX_STATE) choose the engine build; ``timeout_s`` is the base reply timeout
    (None: 10 s), to which an allowance per word moved and per modeled cycle is
    added; ``pool_size`` simulator processes serve jobs in parallel.
    """

    def __init__(self, lanes: int = 36, clock_hz: float = 125e6, timeout_s: float | None = None,
                 limits: Limits = _DEFAULT_LIMITS, pool_size: int = 1,
                 log: Callable[[str], None] | None = None, *, out_words: int = 4,
                 harness: bool = True, startup_timeout_s: float = 120.0,
                 cache: Path | None = None, build_log: Callable[[str], None] | None = None,
                 extra_env: dict[str, str] | None = None):
        if pool_size < 1:
            raise ValueError(f"pool_size must be at least 1, got {pool_size}")
        if clock_hz <= 0:
            raise ValueError(f"clock_hz must be positive, got {clock_hz}")
        self.limits = limits
        self.lanes = lanes
        self.clock_hz = float(clock_hz)
        self.pool_size = pool_size
        self._log = log or _default_log
        self._build_log = build_log or self._log
        from fpga_sim.build import EngineConfig

        self.config = _Config(
            engine=EngineConfig(lanes=lanes, max_n=limits.max_features,
                                max_state=limits.max_state_dim, out_words=out_words),
            harness=harness, clock_hz=self.clock_hz,
            base_timeout_s=DEFAULT_BASE_TIMEOUT_S if timeout_s is None else float(timeout_s),
            startup_timeout_s=startup_timeout_s, cache=cache, extra_env=dict(extra_env or {}))
        self.model: BuiltModel | None = None
        self._workers: list[_Worker] = []
        self._idle: queue.Queue[_Worker] = queue.Queue()
        self._lock = threading.Lock()
        self._seq = 0
        self._started = False
        self._closed = False
        self._finalizer = None

    # ---- life cycle
    def __enter__(self) -> Coprocessor:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self) -> Coprocessor:
        """Build if needed and start the simulators (idempotent)."""
        with self._lock:
            if self._started and not self._closed:
                return self
            self._closed = False
            from fpga_sim.build import build_engine

            try:
                self.model = build_engine(self.config.engine, harness=self.config.harness,
                                          cache=self.config.cache, log=self._build_log)
            except (RuntimeError, OSError) as exc:
                self._closed = True
                raise CoprocessorError(f"the simulator model could not be built: {exc}") from None
            workers = [_Worker(i, self.model, self.config, self._log)
                       for i in range(self.pool_size)]
            self._workers = workers
            self._idle = queue.Queue()
            self._finalizer = weakref.finalize(self, _kill_all, list(workers))
            try:
                for w in workers:
                    w.start()
            except _Failure as exc:
                _kill_all(workers)
                self._closed = True
                raise CoprocessorError(f"the simulator could not be started: {exc}") from None
            except BaseException:
                _kill_all(workers)
                self._closed = True
                raise
            for w in workers:
                self._idle.put(w)
            self._started = True
            pids = ", ".join(str(w.pid) for w in workers)
            self._log(f"coprocessor ready: {self.config.engine.describe()}, "
                      f"{'harness' if self.config.harness else 'direct'} streams, "
                      f"{self.pool_size} simulator(s) (pid {pids})")
        return self

    def close(self) -> None:
        """Stop the simulators; a job still running fails with CoprocessorError.
        Leaves no simulator process behind. ``start()`` may be called again."""
        with self._lock:
            self._closed = True
            if not self._started:
                return
            self._started = False
            workers = list(self._workers)
        idle = set()
        while True:
            try:
                idle.add(self._idle.get_nowait())
            except queue.Empty:
                break
        for w in workers:
            w.closed = True
            if w in idle:
                w.stop()  # polite: STOP, BYE, exit
            else:
                w.kill()  # busy: its compute() raises CoprocessorError

    @property
    def closed(self) -> bool:
        return self._closed or not self._started

    @property
    def pids(self) -> list[int]:
        return [w.pid for w in self._workers if w.proc is not None and w.proc.poll() is None]

    # ---- jobs
    def job_timeout(self, state_dim: int, num_features: int, padd_mode: int = 0) -> float:
        """The reply timeout for a job of this size."""
        words = (wire.expected_in_words(state_dim, num_features, padd_mode)
                 + wire.expected_out_words(state_dim, num_features))
        n, N = num_features, state_dim
        muls = 78 * N * n + 234 * n * (n - 1) + 390 * n
        cycles = muls / max(self.lanes, 1) + words
        return self.config.base_timeout_s + WORD_ALLOWANCE_S * words + CYCLE_ALLOWANCE_S * cycles

    def compute(self, P, dydxv, dydhd, padd) -> CoprocessorResult:
        """Augment the covariance on the simulated FPGA (arguments as block_augment).

        Raises ValidationError for a bad job (nothing is sent) and CoprocessorError
        if the simulator fails (it is restarted before this returns)."""
        t0 = time.perf_counter()
        job = validate_job(P, dydxv, dydhd, padd, limits=self.limits)
        engine = self.config.engine
        if job.num_features > engine.max_n or job.state_dim > engine.max_state:
            raise ValidationError(
                f"the job (n = {job.num_features}, N = {job.state_dim}) exceeds the engine "
                f"(MAX_N {engine.max_n}, MAX_STATE {engine.max_state}).")
        padd_mode = 0 if job.padd_shared else 1
        words = wire.input_words(job.P, job.dydxv, job.dydhd, job.padd)
        request = wire.JobRequest(job.state_dim, job.num_features, padd_mode, words)
        worker = self._acquire()
        try:
            with self._lock:
                self._seq = (self._seq + 1) & 0xFFFFFFFF
                seq = self._seq
            data = wire.encode_job(seq, request)
            timeout = self.job_timeout(job.state_dim, job.num_features, padd_mode)
            if not worker.alive() and not worker.closed:
                # died while idle: restart it first, the job has not been sent yet
                self._log(f"simulator {worker.index} (pid {worker.pid}) is not running "
                          f"({_exit_text(worker.proc.poll() if worker.proc else None)}); "
                          f"restarting it before the job")
                try:
                    worker.kill()
                    worker.start()
                except _Failure as exc:
                    raise CoprocessorError(f"the simulator is not running and could not be "
                                           f"restarted: {exc}") from None
            try:
                frame = worker.request(data, seq, timeout)
            except _Failure as exc:
                raise self._recover(worker, exc) from None
            return self._result(job, frame, worker, t0)
        finally:
            self._release(worker)

    def _acquire(self) -> _Worker:
        while True:
            if self.closed:
                raise CoprocessorError("the Coprocessor is closed; call start() first.")
            try:
                return self._idle.get(timeout=0.2)
            except queue.Empty:
                continue

    def _release(self, worker: _Worker) -> None:
        if worker.closed:
            worker.kill()
            return
        self._idle.put(worker)

    def _recover(self, worker: _Worker, exc: _Failure) -> CoprocessorError:
        message = str(exc).rstrip(".")
        if not exc.restart or self._closed or worker.closed:
            return CoprocessorError(f"{message}; the job is lost.")
        worker.kill()
        try:
            worker.start()
        except _Failure as again:
            self._log(f"simulator {worker.index}: restart failed: {again}")
            return CoprocessorError(f"{message}; the job is lost, and restarting the "
                                    f"simulator failed ({again}); the next job will try again.")
        self._log(f"simulator {worker.index}: {message}; restarted (pid {worker.pid})")
        return CoprocessorError(f"{message}; the job is lost. The simulator was killed and "
                                f"restarted (new pid {worker.pid}).")

    def _result(self, job: Job, frame: wire.Frame, worker: _Worker,
                t0: float) -> CoprocessorResult:
        if frame.kind == wire.Kind.ERROR:
            try:
                err = wire.decode_error(frame)
            except wire.ProtocolError as exc:
                raise self._recover(worker, _Failure(f"the simulator sent a malformed ERROR "
                                                     f"({exc})", restart=True)) from None
            if err.fatal:
                raise self._recover(worker, _Failure(f"the simulator lost the framing "
                                                     f"({err.message})", restart=True))
            raise CoprocessorError(f"the simulator could not compute the job: {err.message}.")
        try:
            reply = wire.decode_result(frame)
            covariance = assemble(job.P, job.num_features, reply.words)
        except (wire.ProtocolError, CoprocessorError) as exc:
            raise self._recover(worker, _Failure(f"the simulator's reply is malformed ({exc})",
                                                 restart=True)) from None
        hello = worker.hello
        lanes = hello.lanes if hello else self.lanes
        out_words = hello.out_words if hello else self.config.engine.out_words
        return CoprocessorResult(
            covariance=covariance, compute_cycles=reply.compute_cycles,
            total_cycles=reply.cycles, multiplications=reply.multiplications, lanes=lanes,
            fpga_time_s=reply.cycles / self.clock_hz, sim_wall_s=reply.sim_wall_s,
            wall_s=time.perf_counter() - t0, clock_hz=self.clock_hz,
            in_words=reply.in_count, out_words=reply.out_count,
            out_beats=-(-reply.out_count // out_words), sim_cycles=reply.sim_cycles,
            sim_cpu_s=reply.sim_cpu_s,
            simulator_pid=worker.pid)

    # ---- for tests
    def _worker_pids(self) -> list[int]:
        return [w.pid for w in self._workers]


def _kill_all(workers: list[_Worker]) -> None:
    for w in workers:
        w.closed = True
        w.kill()
