"""``cov_accel_node`` as a child process, for the tools that start their own node
(the SLAM demo, the bag maker): started in its own process group, stopped with SIGINT.
"""

from __future__ import annotations

import os
import signal
import subprocess
import tempfile
import time
from pathlib import Path

from cov_accel_node.client import SERVICE, CovAccelClient


class NodeProcess:
    """``cov_accel_node`` as a child process (its own process group), stopped with SIGINT."""

    def __init__(self, backend: str = "rtl", timing_log: str | os.PathLike | None = None,
                 extra_params: dict | None = None, log_path: str | os.PathLike | None = None):
        self.backend = backend
        self.workdir = Path(tempfile.mkdtemp(prefix="cov_accel_slam_"))
        self.timing_log = Path(timing_log) if timing_log else (
            self.workdir / "cov_accel_timing.mcap")
        self.log_path = Path(log_path) if log_path else self.workdir / "node.log"
        params = {"backend": backend, "timing_log": str(self.timing_log),
                  "introspection": "contents"}
        params.update(extra_params or {})
        self.argv = ["cov_accel_node", "--ros-args"]
        for key, value in params.items():
            self.argv += ["-p", f"{key}:={value}"]
        self.proc = None

    def start(self) -> None:
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(self.argv, stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True)

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout_s: float = 30.0) -> int | None:
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.terminate()
                try:
                    self.proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait()
        self._log.close()
        return self.proc.returncode

    def log_tail(self, lines: int = 30) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""


def connect(caller: CovAccelClient, node: NodeProcess | None, timeout_s: float) -> None:
    """Wait for the service; fail early with the node's log when the node exits."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if caller.wait(1.0):
            return
        if node is not None and not node.alive():
            raise RuntimeError(f"cov_accel_node exited ({node.proc.returncode}):\n"
                               f"{node.log_tail()}")
    raise TimeoutError(f"the service {SERVICE} did not appear within {timeout_s:g} s")
