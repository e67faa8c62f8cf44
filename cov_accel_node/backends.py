"""The compute backends behind the node: one small interface, three implementations.

* ``rtl``: the Verilator simulation of the coprocessor (``fpga_sim.Coprocessor``),
  started with the node and stopped with it; cycle counts are measured by the RTL.
* ``golden``: ``fpga_sim.block_augment``, the numpy model that is bit-identical
  to the RTL.
* ``conventional``: ``fpga_sim.conventional_augment``, Civera's sequential J P J'.

For the two software backends the cycle fields are the lower bound of
docs/design.md §4, not a measurement: ``ceil(multiplications / lanes)`` compute cycles,
the inputs streamed in first at one 64-bit word per cycle, the output stream (four
words per beat, as the engine's) overlapping the compute
(``fpga_sim.engine_format.ideal_cycles``).

Every backend models one hardware profile (``fpga_sim.profiles``): its clock (unless
``clock_hz`` is given) turns cycles into ``fpga_time_s``, and its host link turns the
job's input and output words into ``link_time_s``; ``device_time_s`` is their sum.

Every backend serialises its jobs onto the one coprocessor it models (the rtl
backend may own a pool of simulators); ``compute`` is safe to call from many
threads at once.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from cov_accel_node.diagnostics import BackendHealth, SimulatorState
from fpga_sim import (
    Job,
    Limits,
    block_augment,
    conventional_augment,
    conventional_multiplications,
    our_multiplications,
    profiles,
)
from fpga_sim.engine_format import (
    ALL_COLS,
    columns_skipped,
    ideal_cycles,
    in_words,
    out_words,
    padd_mode_of,
)

BACKENDS = ("rtl", "golden", "conventional")


class BackendError(RuntimeError):
    """A backend could not compute a valid job (simulator died, hung, ...)."""


@dataclass(frozen=True)
class BackendResult:
    covariance: np.ndarray  # (N + 6n, N + 6n) float64
    compute_cycles: int
    total_cycles: int
    multiplications: int
    lanes: int
    fpga_time_s: float  # total_cycles / clock_hz
    backend_wall_s: float  # wall time of the computation itself
    link_time_s: float = 0.0  # the job's words over the profile's host link
    device_time_s: float = 0.0  # fpga_time_s + link_time_s
    dv_cols: int = ALL_COLS  # DV_COLS mask the engine ran with (rtl; software: all 13)

    @property
    def skipped_columns(self) -> int:
        """The dydxv columns the engine left out (0 when it ran all 13)."""
        return columns_skipped(self.dv_cols)


class Backend:
    """Interface: ``start()``, ``compute(job)``, ``close()``; a context manager."""

    name = "?"

    def __init__(self, lanes: int | None = None, clock_hz: float | None = None,
                 profile: str | profiles.Profile | None = None):
        self.profile = profiles.get(profile)
        self.lanes = int(self.profile.lanes if lanes is None else lanes)
        self.clock_hz = float(self.profile.clock_hz if clock_hz is None else clock_hz)
        self.clock_given = clock_hz is not None
        self.clock_source = profiles.clock_source(self.profile,
                                                  None if clock_hz is None else self.clock_hz)

    def start(self, cancel: threading.Event | None = None) -> None:
        """Acquire what the backend needs (the simulator process for rtl); setting
        ``cancel`` from another thread abandons a start that is still running."""

    def close(self) -> None:
        """Release it; safe to call more than once."""

    def compute(self, job: Job) -> BackendResult:
        raise NotImplementedError

    def health(self) -> BackendHealth:
        """What /diagnostics reports; the numpy backends can always serve."""
        return BackendHealth(self.name, self.lanes, self.clock_hz, started=True)

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.close()


class _SoftwareBackend(Backend):
    """A numpy model run under a lock, as if on one coprocessor."""

    def __init__(self, lanes: int | None = None, clock_hz: float | None = None,
                 profile: str | profiles.Profile | None = None):
        super().__init__(lanes, clock_hz, profile)
        self._lock = threading.Lock()

    def _run(self, job: Job) -> np.ndarray:
        raise NotImplementedError

    def _multiplications(self, job: Job) -> int:
        raise NotImplementedError

    def compute(self, job: Job) -> BackendResult:
        with self._lock:
            start = time.perf_counter()
            covariance = self._run(job)
            wall = time.perf_counter() - start
        mults = self._multiplications(job)
        padd_mode = padd_mode_of(job.padd)
        compute_cycles, total = ideal_cycles(mults, self.lanes, job.state_dim,
                                             job.num_features, padd_mode)
        fpga = total / self.clock_hz
        link = self.profile.link_time_s(in_words(job.state_dim, job.num_features, padd_mode),
                                        out_words(job.state_dim, job.num_features))
        return BackendResult(covariance=covariance, compute_cycles=compute_cycles,
                             total_cycles=total, multiplications=mults, lanes=self.lanes,
                             fpga_time_s=fpga, backend_wall_s=wall, link_time_s=link,
                             device_time_s=fpga + link)


class GoldenBackend(_SoftwareBackend):
    name = "golden"

    def _run(self, job: Job) -> np.ndarray:
        return block_augment(job.P, job.dydxv, job.dydhd, job.padd)

    def _multiplications(self, job: Job) -> int:
        return our_multiplications(job.num_features, job.state_dim)


class ConventionalBackend(_SoftwareBackend):
    name = "conventional"

    def _run(self, job: Job) -> np.ndarray:
        return conventional_augment(job.P, job.dydxv, job.dydhd, job.padd)

    def _multiplications(self, job: Job) -> int:
        return conventional_multiplications(job.num_features, job.state_dim)


def rtl_available() -> bool:
    """True when ``fpga_sim.Coprocessor`` (the rtl backend) can be imported: the one
    check behind every 'auto' backend choice."""
    try:
        from fpga_sim import Coprocessor  # noqa: F401
    except ImportError:
        return False
    return True


class RtlBackend(Backend):
    """``fpga_sim.Coprocessor``: the Verilator model in a child process (or a pool)."""

    name = "rtl"

    def __init__(self, lanes: int | None, clock_hz: float | None, limits: Limits | None,
                 timeout_s: float | None, pool_size: int = 1, log=None, profile=None,
                 warn=None, skip_zero_columns: bool = True):
        super().__init__(lanes, clock_hz, profile)
        try:
            from fpga_sim import Coprocessor, CoprocessorError
        except ImportError as exc:
            raise BackendError(
                f"the rtl backend needs fpga_sim.Coprocessor, which does not import here "
                f"({exc}); use backend:=golden or backend:=conventional.") from None
        self._error_type = CoprocessorError
        self._cop = Coprocessor(lanes=self.lanes, clock_hz=self.clock_hz if self.clock_given
                                else None, timeout_s=timeout_s, limits=limits,
                                pool_size=pool_size, log=log, profile=self.profile, warn=warn,
                                skip_zero_columns=skip_zero_columns)
        self._started = False

    def start(self, cancel: threading.Event | None = None) -> None:
        try:
            self._cop.start(cancel)
        except self._error_type as exc:
            raise BackendError(str(exc)) from exc
        self._started = True

    def close(self) -> None:
        if self._started:
            self._started = False
            self._cop.close()

    def health(self) -> BackendHealth:
        cop = self._cop
        return BackendHealth(
            self.name, self.lanes, self.clock_hz, started=self._started and not cop.closed,
            build_id=cop.model.key if cop.model is not None else "",
            simulators=tuple(SimulatorState(s.index, s.pid, s.running, s.starts)
                             for s in cop.simulators()))

    def compute(self, job: Job) -> BackendResult:
        start = time.perf_counter()
        try:
            result = self._cop.compute_job(job)  # validated once, by the handler
        except self._error_type as exc:
            raise BackendError(str(exc)) from exc
        wall = getattr(result, "wall_s", None)
        return BackendResult(
            covariance=np.asarray(result.covariance, dtype=np.float64),
            compute_cycles=int(result.compute_cycles),
            total_cycles=int(result.total_cycles),
            multiplications=int(result.multiplications),
            lanes=int(result.lanes),
            fpga_time_s=float(result.fpga_time_s),
            backend_wall_s=float(wall) if wall is not None else time.perf_counter() - start,
            link_time_s=float(result.link_time_s), device_time_s=float(result.device_time_s),
            dv_cols=int(getattr(result, "dv_cols", ALL_COLS)))


def make_backend(name: str, lanes: int | None = None, clock_hz: float | None = None,
                 limits: Limits | None = None, timeout_s: float | None = None, pool_size: int = 1,
                 log=None, profile: str | profiles.Profile | None = None,
                 warn=None, skip_zero_columns: bool = True) -> Backend:
    """The backend called ``name`` (one of ``BACKENDS``), not yet started; ``lanes`` and
    ``clock_hz`` left at None come from ``profile`` (None: the default profile);
    ``skip_zero_columns``: the rtl engine leaves all-zero dv columns out (DV_COLS)."""
    if name == "golden":
        return GoldenBackend(lanes, clock_hz, profile)
    if name == "conventional":
        return ConventionalBackend(lanes, clock_hz, profile)
    if name == "rtl":
        return RtlBackend(lanes, clock_hz, limits, timeout_s, pool_size, log, profile, warn,
                          skip_zero_columns)
    raise ValueError(f"unknown backend {name!r}; expected one of {', '.join(BACKENDS)}")
