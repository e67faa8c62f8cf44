"""Fixtures of the node tests; the helpers live in node_harness.py.

Every test module sets ``DOMAIN_ID`` (60..79): its node processes and its rclpy
context use that ROS domain, with localhost-only discovery.
"""

from __future__ import annotations

import pytest

# shared fixtures and the report hook of a failed test
from node_harness import (  # noqa: F401
    _node_report_mark,
    node_starter,
    pytest_runtest_makereport,
    ros_context,
)


@pytest.fixture(scope="module")
def domain_id(request) -> int:
    value = getattr(request.module, "DOMAIN_ID", None)
    assert value is not None and 60 <= value <= 79, "set DOMAIN_ID (60..79) in the module"
    return value


@pytest.fixture(scope="module")
def start_node(tmp_path_factory, domain_id):
    """Factory: ``start_node(backend=..., namespace=..., **params)`` -> NodeProcess;
    every node still running at the end of the module is stopped (SIGINT, then kill)."""
    with node_starter(tmp_path_factory.mktemp("node"), domain_id) as start:
        yield start
