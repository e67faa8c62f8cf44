"""Shared helpers of the SLAM / bag / replay tests: the committed bags, a node in its own
ROS domain on loopback, and running the console entry points as subprocesses."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BAGS = sorted(p.parent for p in (ROOT / "bags").glob("*/metadata.yaml"))
MAX_BAG_BYTES = 20 * 1000 * 1000


def ros_env(domain: int) -> dict:
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain)
    return env


def run_module(module: str, *args, domain: int, timeout: float = 300.0):
    """Run ``python -m module args``; returns the CompletedProcess (text)."""
    return subprocess.run([sys.executable, "-m", module, *map(str, args)], env=ros_env(domain),
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def json_of(proc) -> dict:
    try:
        return json.loads(proc.stdout)
    except json.JSONDecodeError:
        raise AssertionError(f"no JSON on stdout (exit {proc.returncode}):\n{proc.stdout}\n"
                             f"{proc.stderr[-3000:]}") from None


class Node:
    """cov_accel_node in its own domain; ``wait`` until its service is offered."""

    def __init__(self, backend: str, domain: int, tmp: Path):
        from cov_accel_node.node_process import NodeProcess

        self.domain = domain
        self.backend = backend
        saved = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
        os.environ.update(ros_env(domain))
        try:
            self.proc = NodeProcess(backend, timing_log=tmp / f"timing_{backend}.mcap",
                                    log_path=tmp / f"node_{backend}.log")
            self.proc.start()
        finally:
            for key, value in saved.items():
                if value is None:
                    os.environ.pop(key, None)
                else:
                    os.environ[key] = value

    def wait(self, timeout: float) -> None:
        log = self.proc.log_path
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if not self.proc.alive():
                pytest.fail(f"cov_accel_node ({self.backend}) exited:\n{self.proc.log_tail()}")
            if log.exists() and "serving /cov_accel/compute_covariance" in log.read_text(
                    errors="replace"):
                return
            time.sleep(0.5)
        pytest.fail(f"cov_accel_node ({self.backend}) did not offer its service in "
                    f"{timeout:g} s:\n{self.proc.log_tail()}")

    def stop(self) -> None:
        self.proc.stop()


@pytest.fixture(scope="module")
def golden_node(tmp_path_factory):
    node = Node("golden", 36, tmp_path_factory.mktemp("golden_node"))
    try:
        node.wait(60)
        yield node
    finally:
        node.stop()


@pytest.fixture(scope="module")
def rtl_node(tmp_path_factory):
    node = Node("rtl", 38, tmp_path_factory.mktemp("rtl_node"))
    try:
        node.wait(600)  # the first start builds the Verilator model
        yield node
    finally:
        node.stop()
