"""Fixtures of the node tests; the helpers live in node_harness.py.

Every test module sets ``DOMAIN_ID`` (60..79): its node processes and its rclpy
context use that ROS domain, with localhost-only discovery.
"""

from __future__ import annotations

import signal

import pytest
import rclpy
from node_harness import NodeProcess
from rclpy.context import Context


@pytest.fixture(scope="module")
def domain_id(request) -> int:
    value = getattr(request.module, "DOMAIN_ID", None)
    assert value is not None and 60 <= value <= 79, "set DOMAIN_ID (60..79) in the module"
    return value


@pytest.fixture(scope="module")
def ros_context(domain_id):
    """An rclpy context of the test process on the module's domain."""
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture(scope="module")
def start_node(tmp_path_factory, domain_id):
    """Factory: ``start_node(backend=..., namespace=..., **params)`` -> NodeProcess;
    every node still running at the end of the module is stopped (SIGINT, then kill)."""
    started: list[NodeProcess] = []
    base = tmp_path_factory.mktemp("node")

    def factory(backend: str = "golden", namespace: str | None = None, **params):
        node = NodeProcess(base, domain_id, backend, namespace, **params)
        started.append(node)
        return node

    try:
        yield factory
    finally:
        for node in started:
            try:
                if node.proc.poll() is None:
                    node.stop(signal.SIGINT, timeout_s=15)
            except AssertionError:
                pass
            finally:
                node.kill()


