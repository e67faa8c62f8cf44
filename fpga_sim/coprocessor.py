"""The simulated FPGA as a device: ``Coprocessor``.

::

    from fpga_sim import Coprocessor
    with Coprocessor() as cop:                     # the default hardware profile
        r = cop.compute(P, dydxv, dydhd, padd)     # same arguments as block_augment
        r.covariance, r.compute_cycles, r.total_cycles, r.fpga_time_s, r.wall_s
        r.link_time_s, r.device_time_s, r.clock_source
    Coprocessor(profile="xczu7ev-l36")             # another profile (fpga_sim.profiles)
    Coprocessor(lanes=6, clock_hz=100e6)           # explicit values override the profile's

The hardware profile (``fpga_sim.profiles``) gives the engine parameters (LANES,
OUT_WORDS, MAX_N, MAX_STATE) unless they are given, the clock unless ``clock_hz`` is
given, and the host link model: ``fpga_time_s = total_cycles / clock_hz``,
``link_time_s`` the job's words over the profile's link, ``device_time_s`` their sum.
``start()`` warns (``warn``) when the simulated RTL is not the RTL the profile's clock
was measured on, or when ``lanes`` differs from the profile's.

``start()`` builds the Verilator model if the cache does not hold it yet
(``fpga_sim.build``), starts ``pool_size`` simulator processes
(``fpga_sim.simulator``: each a cocotb ``fpga_sim.sim_server`` connected to its own
Unix socket in a private 0700 directory) and waits for their HELLO. ``compute``
validates the job with the shared ``validate_job`` (raising ``ValidationError``);
``compute_job`` takes a job already validated (the node validates once per request).
Either hands the job to an idle simulator and waits for the reply within a timeout
that grows with the job size.
If the simulator dies, hangs or breaks the protocol, it is killed (its whole
process group), restarted, and ``compute`` raises ``CoprocessorError`` with a
sentence saying what happened; the next job runs on the fresh simulator.
``compute`` is thread-safe: callers queue for a free simulator.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fpga_sim import engine_format as fmt
from fpga_sim import profiles
from fpga_sim import protocol as wire
from fpga_sim.profiles import Profile
from fpga_sim.simulator import SimulatorConfig, SimulatorFailure, SimulatorProcess, exit_text
from fpga_sim.validation import Job, Limits, ValidationError, validate_job

if TYPE_CHECKING:
    from fpga_sim.build import BuiltModel

# fpga_sim.build is imported when needed, not at import time: `import fpga_sim` stays
# light, and `python -m fpga_sim.build` does not find itself imported already.

# Timeout model: base + (words moved + modeled cycles) x allowance. The allowances
# are about 10x what this machine needs (bench.bridge prints the measured rates).
WORD_ALLOWANCE_S = 20e-6
CYCLE_ALLOWANCE_S = 40e-6
DEFAULT_BASE_TIMEOUT_S = 10.0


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
    fpga_time_s: float  # total_cycles / clock_hz: the engine alone, streams included
    sim_wall_s: float  # wall time inside the simulator for this job
    wall_s: float  # wall time of compute(), validation to assembled matrix
    clock_hz: float = 125e6
    in_words: int = 0  # input stream words (= input transfer cycles at 64 bit)
    out_words: int = 0  # output stream words
    out_beats: int = 0  # output beats (OUT_WORDS words each)
    sim_cycles: int = 0  # simulated cycles the job took, AXI4-Lite accesses included
    sim_cpu_s: float = 0.0  # CPU time the simulator process spent on the job
    driver_wakeups: int = 0  # times the cocotb driver was woken for the job
    simulator_pid: int = 0
    link_time_s: float = 0.0  # in_words + out_words over the profile's host link model
    device_time_s: float = 0.0  # fpga_time_s + link_time_s
    clock_source: str = ""  # where clock_hz comes from (profile record, or given)
    dv_cols: int = fmt.ALL_COLS  # the DV_COLS mask the engine ran with

    @property
    def skipped_columns(self) -> int:
        """dv columns left out of the L and F chains (all-zero in every dv_k)."""
        return fmt.CAMERA_STATE - bin(self.dv_cols & fmt.ALL_COLS).count("1")


@dataclass(frozen=True)
class SimulatorStatus:
    """One simulator slot of the pool, for health reports (the node's /diagnostics)."""

    index: int
    pid: int  # 0: never started
    running: bool
    starts: int  # processes started in this slot: starts - 1 restarts


def _default_log(message: str) -> None:
    print(f"[fpga_sim] {message}", file=sys.stderr, flush=True)


# ------------------------------------------------------------ coprocessor

class Coprocessor:
    """The simulated FPGA coprocessor (see the module docstring).

    ``profile`` names the hardware profile (``fpga_sim.profiles``; None: the default
    profile, one whose clock is placed and routed; an unknown name is a ValueError
    listing the known ones). ``lanes``, ``out_words`` (OUT_WORDS, 64-bit words per output
    beat: 1, 2, 4, 8), ``in_words`` (IN_WORDS, per input beat: 1, 2, 4), ``limits.max_n``
    (MAX_N) and ``limits.max_state`` (MAX_STATE) choose the engine build and ``clock_hz``
    the clock; each left at None comes from the profile. ``skip_zero_columns`` (default
    True): each job's all-zero dv columns are left out of the L and F chains (DV_COLS,
    ``engine_format.dv_cols_of``) and of the input stream (DV_PACKED), bit-exact for
    finite inputs, which validation guarantees. ``timeout_s`` is the base reply timeout
    (None: 10 s), to which an allowance per word moved and per modeled cycle is added;
    ``pool_size`` simulator processes serve jobs in parallel. ``warn`` receives the
    start-up warnings (default: ``log`` with a "warning:" prefix).
    """

    def __init__(self, lanes: int | None = None, clock_hz: float | None = None,
                 timeout_s: float | None = None, limits: Limits | None = None,
                 pool_size: int = 1, log: Callable[[str], None] | None = None, *,
                 out_words: int | None = None, in_words: int | None = None,
                 skip_zero_columns: bool = True, profile: str | Profile | None = None,
                 harness: bool = True, startup_timeout_s: float = 120.0,
                 cache: Path | None = None, build_log: Callable[[str], None] | None = None,
                 extra_env: dict[str, str] | None = None,
                 warn: Callable[[str], None] | None = None):
        if pool_size < 1:
            raise ValueError(f"pool_size must be at least 1, got {pool_size}")
        self.profile = profiles.get(profile)
        if clock_hz is not None and not clock_hz > 0:
            raise ValueError(f"clock_hz must be positive, got {clock_hz}")
        lanes = self.profile.lanes if lanes is None else lanes
        out_words = self.profile.out_words if out_words is None else out_words
        in_words = self.profile.in_words if in_words is None else in_words
        limits = limits or Limits(max_n=self.profile.max_n, max_state=self.profile.max_state)
        self.limits = limits
        self.lanes = lanes
        self.clock_hz = float(self.profile.clock_hz if clock_hz is None else clock_hz)
        self.clock_source = profiles.clock_source(self.profile,
                                                  None if clock_hz is None else self.clock_hz)
        self.pool_size = pool_size
        self.skip_zero_columns = bool(skip_zero_columns)
        self._log = log or _default_log
        self._warn = warn or (lambda text: self._log(f"warning: {text}"))
        self._build_log = build_log or self._log
        from fpga_sim.build import EngineConfig

        self.config = SimulatorConfig(
            engine=EngineConfig(lanes=lanes, max_n=limits.max_n,
                                max_state=limits.max_state, out_words=out_words,
                                in_words=in_words),
            harness=harness, clock_hz=self.clock_hz,
            base_timeout_s=DEFAULT_BASE_TIMEOUT_S if timeout_s is None else float(timeout_s),
            startup_timeout_s=startup_timeout_s, cache=cache, extra_env=dict(extra_env or {}))
        self.model: BuiltModel | None = None
        self._workers: list[SimulatorProcess] = []
        self._idle: queue.Queue[SimulatorProcess] = queue.Queue()
        self._lock = threading.Lock()
        self._seq = 0
        self._started = False
        self._closed = False
        self._finalizer = None

    def profile_warnings(self) -> list[str]:
        """Why the profile's clock may not describe this simulation: other RTL, or other
        engine parameters than the profile's (empty when it does)."""
        out = []
        mismatch = profiles.rtl_mismatch(self.profile)
        if mismatch:
            out.append(mismatch)
        engine, p = self.config.engine, self.profile
        differ = [f"{name} {mine} (profile {theirs})" for name, mine, theirs in (
            ("LANES", engine.lanes, p.lanes), ("OUT_WORDS", engine.out_words, p.out_words),
            ("IN_WORDS", engine.in_words, p.in_words),
            ("MAX_N", engine.max_n, p.max_n), ("MAX_STATE", engine.max_state, p.max_state))
            if mine != theirs]
        if differ:
            out.append(f"the simulated engine differs from profile {p.name}: "
                       f"{', '.join(differ)}; its clock and resources describe another "
                       f"configuration")
        return out

    # ---- life cycle
    def __enter__(self) -> Coprocessor:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self, cancel: threading.Event | None = None) -> Coprocessor:
        """Build if needed and start the simulators (idempotent). Setting ``cancel``
        from another thread ends a model build or a simulator start-up at once
        (CoprocessorError), leaving no process behind."""
        with self._lock:
            if self._started and not self._closed:
                return self
            self._closed = False
            from fpga_sim.build import build_engine

            try:
                self.model = build_engine(self.config.engine, harness=self.config.harness,
                                          cache=self.config.cache, log=self._build_log,
                                          cancel=cancel)
            except (RuntimeError, OSError) as exc:
                self._closed = True
                raise CoprocessorError(f"the simulator model could not be built: {exc}") from None
            workers = [SimulatorProcess(i, self.model, self.config, self._log, cancel)
                       for i in range(self.pool_size)]
            self._workers = workers
            self._idle = queue.Queue()
            self._finalizer = weakref.finalize(self, _kill_all, list(workers))
            try:
                for w in workers:
                    w.start()
            except SimulatorFailure as exc:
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
                      f"{self.pool_size} simulator(s) (pid {pids}); profile "
                      f"{self.profile.name}, {self.clock_hz / 1e6:g} MHz ({self.clock_source})")
            for text in self.profile_warnings():
                self._warn(text)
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
    def hello(self) -> wire.Hello | None:
        """The engine's capabilities as the first simulator reported them (LANES,
        OUT_WORDS, FP_LATENCY, GEOMETRY, ...), None before start()."""
        return self._workers[0].hello if self._workers else None

    @property
    def pids(self) -> list[int]:
        return [w.pid for w in self._workers if w.proc is not None and w.proc.poll() is None]

    def simulators(self) -> list[SimulatorStatus]:
        """Pid, running and start count of each simulator slot (empty before start())."""
        return [SimulatorStatus(w.index, w.pid, w.proc is not None and w.proc.poll() is None,
                                w.starts) for w in self._workers]

    # ---- jobs
    def job_timeout(self, state_dim: int, num_features: int, padd_mode: int = 0) -> float:
        """The reply timeout for a job of this size."""
        words = (fmt.in_words(state_dim, num_features, padd_mode)
                 + fmt.out_words(state_dim, num_features))
        muls = fmt.multiplications_issued(state_dim, num_features)  # dense: an upper bound
        cycles = muls / max(self.lanes, 1) + words
        return self.config.base_timeout_s + WORD_ALLOWANCE_S * words + CYCLE_ALLOWANCE_S * cycles

    def compute(self, P, dydxv, dydhd, padd) -> CoprocessorResult:
        """Augment the covariance on the simulated FPGA (arguments as block_augment).

        Raises ValidationError for a bad job (nothing is sent) and CoprocessorError
        if the simulator fails (it is restarted before this returns)."""
        t0 = time.perf_counter()
        return self.compute_job(validate_job(P, dydxv, dydhd, padd, limits=self.limits), t0)

    def compute_job(self, job: Job, t0: float | None = None) -> CoprocessorResult:
        """``compute`` for a job ``validate_job`` or ``validate_request`` already checked
        (``wall_s`` counts from ``t0``, default now). ValidationError only when the job
        does not fit this engine build."""
        t0 = time.perf_counter() if t0 is None else t0
        engine = self.config.engine
        if job.num_features > engine.max_n or job.state_dim > engine.max_state:
            raise ValidationError(
                f"the job (n = {job.num_features}, N = {job.state_dim}) exceeds the engine "
                f"(MAX_N {engine.max_n}, MAX_STATE {engine.max_state}).")
        padd_mode = fmt.padd_mode_of(job.padd)
        if self.skip_zero_columns:
            # the zero columns are left out of the chains and of the stream (DV_PACKED)
            dv_cols = fmt.dv_cols_of(job.dydxv)
            words = fmt.input_words(job.P, job.dydxv, job.dydhd, job.padd, dv_cols)
            register = dv_cols | fmt.DV_PACKED if dv_cols != fmt.ALL_COLS else dv_cols
        else:
            dv_cols = register = fmt.ALL_COLS
            words = fmt.input_words(job.P, job.dydxv, job.dydhd, job.padd)
        request = wire.JobRequest(job.state_dim, job.num_features, padd_mode, words, register)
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
                          f"({exit_text(worker.proc.poll() if worker.proc else None)}); "
                          f"restarting it before the job")
                try:
                    worker.kill()
                    worker.start()
                except SimulatorFailure as exc:
                    raise CoprocessorError(f"the simulator is not running and could not be "
                                           f"restarted: {exc}") from None
            prepared = []

            def prepare():  # while the simulator computes: the result matrix, P in it
                prepared.append(fmt.result_matrix(job.P, job.num_features))

            try:
                frame = worker.request(data, seq, timeout, while_waiting=prepare)
            except SimulatorFailure as exc:
                raise self._recover(worker, exc) from None
            return self._result(job, frame, worker, t0, dv_cols,
                                prepared[0] if prepared else None)
        finally:
            self._release(worker)

    def _acquire(self) -> SimulatorProcess:
        while True:
            if self.closed:
                raise CoprocessorError("the Coprocessor is closed; call start() first.")
            try:
                return self._idle.get(timeout=0.2)
            except queue.Empty:
                continue

    def _release(self, worker: SimulatorProcess) -> None:
        if worker.closed:
            worker.kill()
            return
        self._idle.put(worker)

    def _recover(self, worker: SimulatorProcess, exc: SimulatorFailure) -> CoprocessorError:
        message = str(exc).rstrip(".")
        if not exc.restart or self._closed or worker.closed:
            return CoprocessorError(f"{message}; the job is lost.")
        worker.kill()
        try:
            worker.start()
        except SimulatorFailure as again:
            self._log(f"simulator {worker.index}: restart failed: {again}")
            return CoprocessorError(f"{message}; the job is lost, and restarting the "
                                    f"simulator failed ({again}); the next job will try again.")
        self._log(f"simulator {worker.index}: {message}; restarted (pid {worker.pid})")
        return CoprocessorError(f"{message}; the job is lost. The simulator was killed and "
                                f"restarted (new pid {worker.pid}).")

    def _result(self, job: Job, frame: wire.Frame, worker: SimulatorProcess,
                t0: float, dv_cols: int = fmt.ALL_COLS,
                out: np.ndarray | None = None) -> CoprocessorResult:
        if frame.kind == wire.Kind.ERROR:
            try:
                err = wire.decode_error(frame)
            except wire.ProtocolError as exc:
                failure = SimulatorFailure(f"the simulator sent a malformed ERROR ({exc})",
                                           restart=True)
                raise self._recover(worker, failure) from None
            if err.fatal:
                raise self._recover(worker, SimulatorFailure(
                    f"the simulator lost the framing ({err.message})", restart=True))
            raise CoprocessorError(f"the simulator could not compute the job: {err.message}.")
        try:
            reply = wire.decode_result(frame)
            covariance = fmt.assemble(job.P, job.num_features, reply.words, out)
        except (wire.ProtocolError, ValueError) as exc:
            failure = SimulatorFailure(f"the simulator's reply is malformed ({exc})",
                                       restart=True)
            raise self._recover(worker, failure) from None
        hello = worker.hello
        lanes = hello.lanes if hello else self.lanes
        out_words = hello.out_words if hello else self.config.engine.out_words
        fpga_time_s = reply.cycles / self.clock_hz
        link_time_s = self.profile.link_time_s(reply.in_count, reply.out_count)
        return CoprocessorResult(
            covariance=covariance, compute_cycles=reply.compute_cycles,
            total_cycles=reply.cycles, multiplications=reply.multiplications, lanes=lanes,
            fpga_time_s=fpga_time_s, sim_wall_s=reply.sim_wall_s,
            wall_s=time.perf_counter() - t0, clock_hz=self.clock_hz,
            in_words=reply.in_count, out_words=reply.out_count,
            out_beats=-(-reply.out_count // out_words), sim_cycles=reply.sim_cycles,
            sim_cpu_s=reply.sim_cpu_s, driver_wakeups=reply.wakeups,
            simulator_pid=worker.pid, link_time_s=link_time_s,
            device_time_s=fpga_time_s + link_time_s, clock_source=self.clock_source,
            dv_cols=dv_cols)

    # ---- for tests
    def _worker_pids(self) -> list[int]:
        return [w.pid for w in self._workers]


def _kill_all(workers: list[SimulatorProcess]) -> None:
    for w in workers:
        w.closed = True
        w.kill()
