"""Fixtures of the reliability tests (project issue 9).

The node is started as a separate process with the helpers of ``tests/node``
(``node_harness``: ``NodeProcess``, ``connect``, ``bits_equal``), the random jobs of
``tests/bridge`` (``bridge_jobs``) are reused, and this file adds what only these
tests need: a module-wide ROS domain (80..99, localhost discovery only), a simulator
served by the test itself (``SimServer``, for the wire fuzz) and process sampling
from /proc (memory, file descriptors, CPU time).

Every test here talks only to processes on this machine (loopback DDS, Unix
sockets), is bounded in count and time, and stops what it started.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
for helper_dir in (HERE.parent / "node", HERE.parent / "bridge"):
    if str(helper_dir) not in sys.path:
        sys.path.insert(0, str(helper_dir))

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)

# shared fixtures and the report hook of a failed test
from node_harness import (  # noqa: E402, F401
    _node_report_mark,
    node_starter,
    pytest_runtest_makereport,
    ros_context,
)
from rel_helpers import FIGURES  # noqa: E402

# ----------------------------------------------------------------- ROS domain / node

@pytest.fixture(scope="module")
def domain_id(request) -> int:
    value = getattr(request.module, "DOMAIN_ID", None)
    # 80..99: the test files; 150..230: a run beside them (the soak's --domain)
    assert value is not None and (80 <= value <= 99 or 150 <= value <= 230), \
        "set DOMAIN_ID (80..99) in the module"
    saved = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = str(value)  # for subprocesses started by the module
    try:
        yield value
    finally:
        if saved is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = saved


@pytest.fixture(scope="module")
def start_node(tmp_path_factory, domain_id):
    """Factory: ``start_node(backend=..., namespace=..., **params)`` -> NodeProcess
    (its namespace gets this process's id appended; ``node.service`` is its service);
    every node still running at the end of the module is stopped (SIGINT, then kill)."""
    # the test process id in the namespace: two runs of these tests at once on this
    # machine (same domain ids) must not answer each other's requests
    with node_starter(tmp_path_factory.mktemp("node"), domain_id, default_namespace="rel",
                      namespace_suffix=f"_{os.getpid()}", stop_timeout_s=20) as start:
        yield start


def pytest_terminal_summary(terminalreporter):
    if FIGURES:
        terminalreporter.section("reliability figures")
        for line in FIGURES:
            terminalreporter.write_line(line)
