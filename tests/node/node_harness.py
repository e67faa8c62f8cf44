"""Harness of the node tests (used by conftest.py and the test modules):
start ``cov_accel_node`` as a separate process on a private ROS domain
(localhost discovery only), talk to it from rclpy clients in the test process,
stop it with a signal.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)

from cov_accel_node.client import CovAccelClient  # noqa: E402

STARTUP_TIMEOUT_S = float(os.environ.get("COV_ACCEL_TEST_STARTUP_S", "600"))
REPORT_TAIL_LINES = 80  # of each node's output, in the report of a failed test
STARTED: list[NodeProcess] = []  # every node process of this pytest session, in order


def node_command() -> list[str]:
    """The console script (what `ros2 run cov_accel cov_accel_node` starts)."""
    script = shutil.which("cov_accel_node")
    if script:
        return [script]
    return [sys.executable, "-m", "cov_accel_node.service_node"]


def descendants(pid: int) -> set[int]:
    """All live descendants of ``pid`` (from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                stat = f.read()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(entry))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def proc_stat(pid: int) -> dict:
    """state, utime + stime (clock ticks), RSS (kB), open fds of a live process."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    rss_kb = 0
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                rss_kb = int(line.split()[1])
    try:
        fds = len(os.listdir(f"/proc/{pid}/fd"))
    except OSError:
        fds = -1
    return {"state": fields[0], "cpu_ticks": int(fields[11]) + int(fields[12]),
            "rss_kb": rss_kb, "fds": fds}


def alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            state = f.read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


class NodeProcess:
    """One ``cov_accel_node`` child process."""

    def __init__(self, workdir: Path, domain_id: int, backend: str = "golden",
                 namespace: str | None = None, **params):
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.domain_id = domain_id
        self.timing_log = self.workdir / f"timing_{backend}_{namespace or 'root'}.mcap"
        params.setdefault("timing_log", str(self.timing_log))
        params["backend"] = backend
        args = node_command() + ["--ros-args"]
        for key, value in params.items():
            if value is None:  # leave the node's default
                continue
            if isinstance(value, bool):
                value = "true" if value else "false"
            args += ["-p", f"{key}:={value}"]
        if namespace:
            args += ["-r", f"__ns:=/{namespace}"]
        self.service = f"/{namespace}/cov_accel/compute_covariance" if namespace \
            else "/cov_accel/compute_covariance"
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
                   ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
        # a second node of the same backend and namespace (a restart) gets its own file
        stem = f"node_{backend}_{namespace or 'root'}"
        self.output_path = self.workdir / f"{stem}.log"
        for k in range(2, 1000):
            if not self.output_path.exists():
                break
            self.output_path = self.workdir / f"{stem}-{k}.log"
        self._output = open(self.output_path, "w")  # noqa: SIM115
        self.proc = subprocess.Popen(args, cwd=self.workdir, env=env, stdout=self._output,
                                     stderr=subprocess.STDOUT, start_new_session=True)
        self.known_descendants: set[int] = set()
        STARTED.append(self)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def output(self) -> str:
        if not self._output.closed:
            self._output.flush()
        return self.output_path.read_text()

    def remember_descendants(self) -> set[int]:
        self.known_descendants |= descendants(self.pid)
        return self.known_descendants

    def stop(self, sig=signal.SIGINT, timeout_s: float = 30.0) -> int:
        """Signal the node and wait for it; returns the exit code."""
        if self.proc.poll() is None:
            self.remember_descendants()
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.kill()
                raise AssertionError(f"node did not exit {timeout_s} s after {sig!r}:\n"
                                     + self.output()) from None
        self._output.close()
        return self.proc.returncode

    def kill(self) -> None:
        """Last resort: kill the node's whole session (it was started in its own)."""
        if self.proc.poll() is None:
            self.remember_descendants()
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait(10)
        for pid in self.known_descendants:
            if alive(pid):
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        if not self._output.closed:
            self._output.close()


@pytest.fixture(autouse=True)
def _node_report_mark(request):
    """Remembers which nodes existed when the test began (for ``pytest_runtest_makereport``)."""
    request.node.nodes_before = len(STARTED)
    yield


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """A failed test's report gains the tail of the output of each node it started or
    that was still running (a DDS timeout says nothing on its own of what the node did)."""
    outcome = yield
    report = outcome.get_result()
    if report.when != "call" or not report.failed:
        return
    before = getattr(item, "nodes_before", len(STARTED))
    for k, node in enumerate(STARTED):
        if k < before and node.proc.poll() is not None:
            continue
        try:
            lines = node.output().splitlines()[-REPORT_TAIL_LINES:]
        except OSError as exc:
            lines = [f"(output unreadable: {exc})"]
        report.sections.append((f"node {node.service} (pid {node.pid}), last "
                                f"{len(lines)} lines", "\n".join(lines)))


@contextmanager
def ros_context_on(domain_id: int):
    """An rclpy context of the test process on ``domain_id``."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture(scope="module")
def ros_context(domain_id):
    """Fixture: an rclpy context of the test process on the module's domain (``domain_id``
    is each conftest's own fixture)."""
    with ros_context_on(domain_id) as context:
        yield context


@contextmanager
def node_starter(base: Path, domain_id: int, default_namespace: str | None = None,
                 namespace_suffix: str = "", stop_timeout_s: float = 15.0) -> Iterator:
    """Factory ``start(backend=..., namespace=..., **params)`` -> NodeProcess; every node
    still running when the block ends is stopped (SIGINT, then kill)."""
    started: list[NodeProcess] = []

    def start(backend: str = "golden", namespace: str | None = None, **params):
        namespace = namespace or default_namespace
        if namespace_suffix:
            namespace = f"{namespace}{namespace_suffix}"
        node = NodeProcess(base, domain_id, backend, namespace, **params)
        started.append(node)
        return node

    try:
        yield start
    finally:
        for node in started:
            try:
                if node.proc.poll() is None:
                    node.stop(signal.SIGINT, timeout_s=stop_timeout_s)
            except AssertionError:
                pass
            finally:
                node.kill()


def connect(node: NodeProcess, context, name: str = "test_client",
            timeout_s: float = STARTUP_TIMEOUT_S) -> CovAccelClient:
    """A client of ``node``'s service, after the service is up."""
    client = CovAccelClient(name, service=node.service, context=context)
    deadline = time.monotonic() + timeout_s
    while not client.wait_for_service(1.0):
        if node.proc.poll() is not None:
            client.close()
            raise AssertionError(f"node exited with {node.proc.returncode}:\n{node.output()}")
        if time.monotonic() > deadline:
            client.close()
            raise AssertionError(f"service {node.service} not up in {timeout_s} s:\n"
                                 + node.output())
    return client


def bits_equal(a: np.ndarray, b: np.ndarray) -> bool:
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def rel_error(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| relative to max |b| (the matrix scale)."""
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))
