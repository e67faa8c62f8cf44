"""One simulator process and its socket: start, handshake, one request, kill.

``SimulatorProcess`` supervises a cocotb simulator (``fpga_sim.sim_server``) started as
a child in its own process group, connected to a Unix socket in a private 0700
directory. It turns every way the simulator can fail (death, hang, a broken frame) into
``SimulatorFailure`` with a sentence and whether a restart is needed; the pool and the
restart policy are the Coprocessor's (``fpga_sim.coprocessor``).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from fpga_sim import protocol as wire
from fpga_sim.protocol import PERIOD_ENV, SOCKET_ENV

if TYPE_CHECKING:
    from fpga_sim.build import BuiltModel, EngineConfig

SERVER_MODULE = "fpga_sim.sim_server"
PACKAGE_PARENT = Path(__file__).resolve().parent.parent  # where the embedded Python finds us


def simulator_env(model: BuiltModel, test_module: str, extra: Mapping[str, str] | None = None,
                  base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment cocotb needs to run ``model`` with ``test_module``
    (what ``Runner.test`` sets, without running the simulator through it)."""
    import cocotb_tools.config
    import find_libpython

    env = dict(os.environ if base is None else base)
    # The ROS wheels' .pth re-executes every Python it finds without this guard;
    # the simulator's embedded Python must not (docs/design.md §6).
    env.setdefault("_ROS_WHEELS_BOOTSTRAP_COMPLETE", "1")
    libpython = env.get("LIBPYTHON_LOC") or find_libpython.find_libpython()
    if libpython is None:
        raise RuntimeError("cannot find libpython for the simulator's embedded Python")
    libs = str(cocotb_tools.config.libs_dir)
    env["PATH"] = env.get("PATH", "") + os.pathsep + libs
    env["PYTHONPATH"] = os.pathsep.join([str(PACKAGE_PARENT)] + [p for p in sys.path if p])
    env["PYGPI_PYTHON_BIN"] = sys.executable
    env["GPI_USERS"] = ";".join([libpython, cocotb_tools.config.pygpi_entry_point()])
    env["COCOTB_TOPLEVEL"] = model.toplevel
    env["COCOTB_TEST_MODULES"] = test_module
    env["TOPLEVEL_LANG"] = "verilog"
    env["COCOTB_TRUST_INERTIAL_WRITES"] = "1"
    env.setdefault("COCOTB_RESULTS_FILE", os.devnull)
    env.pop("PYTEST_CURRENT_TEST", None)
    if extra:
        env.update(extra)
    return env


@dataclass
class SimulatorConfig:
    """What every simulator process of one Coprocessor is started with."""

    engine: EngineConfig
    harness: bool
    clock_hz: float
    base_timeout_s: float
    startup_timeout_s: float
    cache: Path | None
    extra_env: dict[str, str] = field(default_factory=dict)


class SimulatorFailure(Exception):
    """The simulator failed; ``restart`` says whether it must be restarted."""

    def __init__(self, message: str, restart: bool):
        super().__init__(message)
        self.restart = restart


def kill_group(proc: subprocess.Popen | None) -> None:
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


def exit_text(code: int | None) -> str:
    if code is None:
        return "still running"
    if code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


class SimulatorProcess:
    """One simulator process and its socket."""

    def __init__(self, index: int, model: BuiltModel, config: SimulatorConfig, log,
                 cancel: threading.Event | None = None):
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
        self.cancel = cancel  # ends a start-up that waits for the simulator to connect

    # ---- life cycle
    def start(self) -> None:
        with self._state:
            if self.closed:
                raise SimulatorFailure("the Coprocessor is closed.", restart=False)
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
            raise SimulatorFailure(f"the simulator did not say HELLO ({exc}); {self._log_tail()}",
                                   restart=False) from None
        engine = self.config.engine
        if (hello.lanes, hello.max_n, hello.max_state, hello.out_words) != (
                engine.lanes, engine.max_n, engine.max_state, engine.out_words):
            raise SimulatorFailure(
                f"the simulator's engine has LANES={hello.lanes} MAX_N={hello.max_n} "
                f"MAX_STATE={hello.max_state} OUT_WORDS={hello.out_words}, not the "
                f"configured {engine.describe()}.", restart=False)
        self.hello = hello

    def _accept(self, deadline: float, what: str) -> socket.socket:
        assert self.listener is not None
        while True:
            if self.cancel is not None and self.cancel.is_set():
                raise SimulatorFailure(f"{what} was cancelled", restart=False)
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise SimulatorFailure(f"the simulator did not connect within "
                                       f"{self.config.startup_timeout_s:.0f} s of {what}; "
                                       f"{self._log_tail()}", restart=False)
            self.listener.settimeout(min(remaining, 0.2))
            try:
                conn, _ = self.listener.accept()
                return conn
            except TimeoutError:
                code = self.proc.poll() if self.proc else None
                if code is not None:
                    raise SimulatorFailure(
                        f"the simulator exited during {what} ({exit_text(code)}); "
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
        kill_group(self.proc)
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

    def request(self, data: bytes, seq: int, timeout: float,
                while_waiting: Callable[[], None] | None = None) -> wire.Frame:
        """Send one request and return its reply frame (RESULT or ERROR for ``seq``).
        ``while_waiting`` is called once, after the request has gone and before the reply
        is read: work for this thread while the simulator computes.

        Unsolicited ERROR frames (replies to garbage someone else wrote into the
        socket) are skipped; if the server lost the framing and reconnected, the
        request is sent again on the new connection (it was never executed)."""
        if self.closed:
            raise SimulatorFailure("the Coprocessor was closed while the job was running.",
                                   restart=False)
        if not self.alive():
            raise SimulatorFailure("the simulator is not running.", restart=True)
        pid = self.pid
        deadline = time.monotonic() + timeout
        resent = False
        reconnect_first = False
        while True:
            try:
                if reconnect_first:
                    self._reconnect(deadline)
                wire.send_frame(self.conn, data, deadline)
                if while_waiting is not None:
                    while_waiting()
                    while_waiting = None
                while True:
                    frame = wire.recv_frame(self.conn, deadline)
                    if frame.kind == wire.Kind.ERROR:
                        err = wire.decode_error(frame)
                        if err.fatal:
                            if resent:
                                raise SimulatorFailure(f"the simulator lost the framing twice "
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
                        raise SimulatorFailure(f"the simulator answered job {frame.seq} instead of "
                                               f"job {seq}", restart=True)
                    return frame
            except TimeoutError:
                if self.closed:
                    raise SimulatorFailure("the Coprocessor was closed while the job was running.",
                                           restart=False) from None
                raise SimulatorFailure(f"the simulator (pid {pid}) did not answer within "
                                       f"{timeout:.1f} s (hung or stopped)", restart=True) from None
            except (wire.PeerClosed, OSError) as exc:
                if self.closed:
                    raise SimulatorFailure("the Coprocessor was closed while the job was running.",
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
                how = exit_text(code) if code is not None else f"connection lost: {exc}"
                raise SimulatorFailure(f"the simulator process (pid {pid}) died during the job "
                                       f"({how})", restart=True) from None
            except wire.ProtocolError as exc:
                raise SimulatorFailure(f"the simulator sent a malformed frame ({exc})",
                                       restart=True) from None

    def _reconnect(self, deadline: float) -> None:
        if self.conn is not None:
            self.conn.close()
        self.conn = self._accept(deadline, "reconnecting")
        self.hello = wire.decode_hello(wire.recv_frame(self.conn, deadline))
