"""Helpers of the reliability tests (imported by conftest.py and the test modules;
a uniquely named module, since several test folders have a conftest.py):
process sampling from /proc, a simulator served by the test itself, a golden node
with a timing log whose output the test reads (the log-fault and disk-fill tests),
the figures printed at the end of the run."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

# shared with the node tests (conftest.py puts tests/node on the path)
from node_harness import node_command, proc_stat

# the small engine configuration the bridge tests also build (shared build cache)
SMALL_RTL = {"lanes": 6, "max_n": 16, "max_state": 133}


# ----------------------------------------------------------------- /proc sampling

def sample_rss(pid: int, peak: list, stop, period_s: float = 0.05) -> None:
    """Append ``pid``'s RSS (kB) to ``peak`` every ``period_s`` until ``stop`` (a
    threading.Event) is set: a thread's target, for a peak-memory bound during a load."""
    while not stop.is_set():
        peak.append(proc_stat(pid)["rss_kb"])
        stop.wait(period_s)


def wait_busy(pid: int, ticks: int = 2, timeout_s: float = 30.0) -> bool:
    """Wait until ``pid`` has used ``ticks`` more clock ticks of CPU (it is computing);
    False if that does not happen in time. The simulator idles blocked on its socket,
    so CPU use means a job is in flight."""
    start = proc_stat(pid)["cpu_ticks"]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            if proc_stat(pid)["cpu_ticks"] - start >= ticks:
                return True
        except OSError:
            return False
        time.sleep(0.003)
    return False


def simulator_pids(node_pid: int) -> list[int]:
    """The node's simulator processes (children whose environment names a sim socket)."""
    from node_harness import descendants

    from fpga_sim.protocol import SOCKET_ENV

    found = []
    for pid in sorted(descendants(node_pid)):
        try:
            with open(f"/proc/{pid}/environ", "rb") as f:
                env = f.read().split(b"\0")
        except OSError:
            continue
        if any(item.startswith(SOCKET_ENV.encode() + b"=") for item in env):
            found.append(pid)
    return found


def simulator_socket(pid: int) -> Path:
    from fpga_sim.protocol import SOCKET_ENV

    with open(f"/proc/{pid}/environ", "rb") as f:
        for item in f.read().split(b"\0"):
            if item.startswith(SOCKET_ENV.encode() + b"="):
                return Path(item.split(b"=", 1)[1].decode())
    raise AssertionError(f"process {pid} has no {SOCKET_ENV}")


# ----------------------------------------------------------------- a bare simulator

class SimServer:
    """The simulator (``fpga_sim.sim_server``) with the test as its parent: the test
    listens on a Unix socket in a private directory and speaks the wire protocol."""

    def __init__(self, workdir: Path, lanes: int = 6, max_n: int = 16, max_state: int = 133):
        from fpga_sim import protocol as wire
        from fpga_sim.build import EngineConfig, build_engine
        from fpga_sim.simulator import simulator_env

        self.wire = wire
        model = build_engine(EngineConfig(lanes=lanes, max_n=max_n, max_state=max_state),
                             harness=True, log=lambda m: None)
        self.dir = Path(workdir) / "sock"
        self.dir.mkdir(mode=0o700)
        path = str(self.dir / "s")
        self.listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.listener.bind(path)
        self.listener.listen(2)
        self.listener.settimeout(60)
        env = simulator_env(model, "fpga_sim.sim_server",
                            extra={wire.SOCKET_ENV: path, "COCOTB_LOG_LEVEL": "WARNING",
                                   "COCOTB_RESULTS_FILE": str(Path(workdir) / "results.xml")})
        self.log_path = Path(workdir) / "sim.log"
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in close()
        self.proc = subprocess.Popen([str(model.executable)], env=env, cwd=workdir,
                                     stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        self.conn = None
        self.reconnects = 0
        self.accept()

    def accept(self) -> None:
        """Take the simulator's (next) connection and its HELLO."""
        if self.conn is not None:
            self.conn.close()
        self.conn, _ = self.listener.accept()
        self.hello = self.wire.decode_hello(
            self.wire.recv_frame(self.conn, time.monotonic() + 30))

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()
        self.listener.close()
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(10)
        self._log.close()


# ----------------------------------------------------------------- a logging node

class LoggingNode:
    """A golden node with its timing log at ``timing_log``, in the namespace
    ``/<namespace>_<test pid>`` of ``domain_id`` (localhost discovery), started in a
    session of its own: the node's command line itself, or ``launcher(node_args)``, a
    command that runs it (a shell that runs it in a mount namespace); its output (stdout and stderr)
    is read through a pipe by a thread. ``service`` is what ``connect`` calls,
    ``output()`` what it printed so far."""

    def __init__(self, timing_log, namespace: str, domain_id: int, launcher=None,
                 preexec_fn=None):
        ns = f"/{namespace}_{os.getpid()}"
        self.service = f"{ns}/cov_accel/compute_covariance"
        args = node_command() + ["--ros-args", "-p", "backend:=golden",
                                 "-p", f"timing_log:={timing_log}", "-r", f"__ns:={ns}"]
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1",
                   ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        self.proc = subprocess.Popen(launcher(args) if launcher else args, env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     preexec_fn=preexec_fn, start_new_session=True)
        self._lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self._lines.append(line.decode(errors="replace"))

    def output(self) -> str:
        return "".join(self._lines)

    def _stop(self, node_pid: int | None) -> int:
        """SIGINT to ``node_pid`` (if given and the launcher still runs), then the
        launcher's exit status; its whole session is killed after 30 s."""
        if node_pid is not None and self.proc.poll() is None:
            try:
                os.kill(node_pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        try:
            self.proc.wait(30)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(10)
        self._reader.join(10)
        return self.proc.returncode

    def stop(self) -> int:
        """SIGINT to the node (the launcher is the node here), its exit status."""
        return self._stop(self.proc.pid)


# ----------------------------------------------------------------- figures

FIGURES: list[str] = []


def report(line: str) -> None:
    """A figure for the end of the run (cases tried, faults survived, latency, memory)."""
    FIGURES.append(line)
    print(line, flush=True)
