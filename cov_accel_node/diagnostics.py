"""The coprocessor's health as one ``/diagnostics`` status, without ROS.

The node (``service_node``) publishes ``diagnostic_msgs/DiagnosticArray`` at 1 Hz with
one ``DiagnosticStatus`` built from ``CoprocessorDiagnostics.status``; everything that
decides the level and the key-values lives here so it is tested without a ROS graph.

Levels (the values of ``diagnostic_msgs/DiagnosticStatus``):

* ``ERROR``: the backend cannot serve: not started, closed, or no simulator process
  running (the coprocessor restarts a dead simulator on the next request; until then the
  device is down);
* ``WARN``: it serves, but a simulator was restarted within the last ``restart_window_s``
  (a crash, a hang or a protocol error cost a job), or some simulators of a pool are down;
* ``OK`` otherwise.
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from fpga_sim.engine_format import ALL_COLS, columns_skipped
from fpga_sim.shapes import CAMERA_STATE

OK, WARN, ERROR = 0, 1, 2  # diagnostic_msgs/DiagnosticStatus OK, WARN, ERROR
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}
RESTART_WINDOW_S = 60.0
LATENCY_WINDOW = 1000  # requests the p95 latency is taken over


@dataclass(frozen=True)
class SimulatorState:
    """One simulator process of the rtl backend."""

    index: int
    pid: int  # 0: never started
    running: bool
    starts: int  # processes started for this slot; starts - 1 restarts


@dataclass(frozen=True)
class BackendHealth:
    """What the backend says about itself (``Backend.health()``)."""

    backend: str
    lanes: int
    clock_hz: float
    started: bool
    build_id: str = ""  # the Verilator model's cache key (rtl); "" for the numpy backends
    simulators: tuple[SimulatorState, ...] = ()  # empty for the numpy backends


class RequestStats:
    """Requests served and refused, their latency (the node's service wall time) and the
    dv columns the engine skipped (DV_COLS); thread-safe, the service callbacks run in
    several executor threads."""

    def __init__(self, window: int = LATENCY_WINDOW):
        self._lock = threading.Lock()
        self._latencies: deque[float] = deque(maxlen=window)
        self.served = 0
        self.refused = 0
        self.last_latency_s = float("nan")
        self.last_dv_cols = 0  # DV_COLS of the last request served; 0: none yet
        self.served_with_skipped_columns = 0

    def record(self, success: bool, latency_s: float | None, dv_cols: int = 0) -> None:
        """One answered request; ``latency_s`` None when it was not measured; ``dv_cols``
        the DV_COLS mask it ran with (AccelTiming.dv_cols; 0: not known)."""
        with self._lock:
            if success:
                self.served += 1
                if dv_cols:
                    self.last_dv_cols = int(dv_cols) & ALL_COLS
                    self.served_with_skipped_columns += self.last_dv_cols != ALL_COLS
            else:
                self.refused += 1
            if latency_s is not None:
                self.last_latency_s = float(latency_s)
                self._latencies.append(float(latency_s))

    def columns(self) -> tuple[int, int]:
        """(DV_COLS of the last request served, 0 if none; requests served with columns
        skipped)."""
        with self._lock:
            return self.last_dv_cols, self.served_with_skipped_columns

    def snapshot(self) -> tuple[int, int, float, float]:
        """(served, refused, last latency s, p95 latency s over the window; NaN if none)."""
        with self._lock:
            p95 = float(np.percentile(self._latencies, 95)) if self._latencies else float("nan")
            return self.served, self.refused, self.last_latency_s, p95


@dataclass(frozen=True)
class Status:
    level: int
    message: str
    values: list[tuple[str, str]] = field(default_factory=list)

    @property
    def level_name(self) -> str:
        return LEVEL_NAMES[self.level]


def _ms(seconds: float) -> str:
    return "-" if seconds != seconds else f"{seconds * 1e3:.3f}"  # NaN: no request yet


def describe_dv_cols(dv_cols: int) -> str:
    """'0x007f (6 of 13 skipped)'; '-' for 0 (no request yet, or not recorded)."""
    if not dv_cols:
        return "-"
    return f"0x{dv_cols:04x} ({columns_skipped(dv_cols)} of {CAMERA_STATE} skipped)"


class CoprocessorDiagnostics:
    """Turns backend health snapshots into statuses, remembering when restarts happened.

    ``status`` is called at 1 Hz with a monotonic ``now``; a restart is dated at the
    first snapshot that shows it (so at most one period late)."""

    def __init__(self, clock_source: str, timing_log: str,
                 restart_window_s: float = RESTART_WINDOW_S):
        if not restart_window_s > 0:
            raise ValueError(f"restart_window_s must be positive, got {restart_window_s}")
        self.clock_source = clock_source
        self.timing_log = timing_log
        self.restart_window_s = float(restart_window_s)
        self._starts: dict[int, int] = {}  # simulator index -> starts seen
        self._restart_times: deque[float] = deque()
        self.restarts = 0

    def _observe_restarts(self, health: BackendHealth, now: float) -> None:
        for sim in health.simulators:
            seen = self._starts.get(sim.index, 1)
            if sim.starts > seen:
                self.restarts += sim.starts - seen
                self._restart_times.extend([now] * (sim.starts - seen))
            self._starts[sim.index] = max(seen, sim.starts)
        while self._restart_times and now - self._restart_times[0] > self.restart_window_s:
            self._restart_times.popleft()

    def status(self, health: BackendHealth | None, stats: RequestStats, now: float,
               backend_name: str = "", lanes: int = 0, clock_hz: float = 0.0) -> Status:
        """The status at ``now``; ``health`` None while the backend is not there (the
        other arguments then describe the configured one)."""
        if health is not None:
            self._observe_restarts(health, now)
            backend_name, lanes, clock_hz = health.backend, health.lanes, health.clock_hz
        level, message = self._level(health, now)
        served, refused, last, p95 = stats.snapshot()
        last_cols, with_skips = stats.columns()
        sims = health.simulators if health is not None else ()
        pids = ", ".join(str(s.pid) for s in sims if s.running) or "-"
        values = [
            ("backend", backend_name),
            ("lanes", str(lanes)),
            ("clock_hz", f"{clock_hz:.0f}"),
            ("clock_source", self.clock_source),
            ("build_id", (health.build_id if health is not None else "") or "-"),
            ("simulator_pids", pids),
            ("restarts", str(self.restarts)),
            ("restarts_last_window", str(len(self._restart_times))),
            ("requests_served", str(served)),
            ("requests_refused", str(refused)),
            ("last_latency_ms", _ms(last)),
            ("p95_latency_ms", _ms(p95)),
            ("last_dv_cols", describe_dv_cols(last_cols)),
            ("requests_with_skipped_columns", str(with_skips)),
            ("timing_log", self.timing_log),
        ]
        return Status(level, message, values)

    def _level(self, health: BackendHealth | None, now: float) -> tuple[int, str]:
        if health is None or not health.started:
            return ERROR, "backend not running: requests are refused"
        sims = health.simulators
        if sims:
            down = [s for s in sims if not s.running]
            if len(down) == len(sims):
                which = ", ".join(str(s.pid) for s in down)
                return ERROR, (f"no simulator running (pid {which} gone); the next request "
                               f"restarts it")
            if down:
                return WARN, f"{len(down)} of {len(sims)} simulators not running"
        if self._restart_times:
            ago = now - self._restart_times[-1]
            return WARN, (f"{len(self._restart_times)} simulator restart(s) in the last "
                          f"{self.restart_window_s:g} s (latest {ago:.0f} s ago)")
        if sims:
            return OK, f"{len(sims)} simulator(s) running"
        return OK, f"{health.backend} backend ready"
