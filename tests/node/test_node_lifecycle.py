"""Node life cycle: SIGTERM ends it cleanly (finished log), SIGKILL loses no
record already answered, and the log can be rebuilt."""

from __future__ import annotations

import signal

import numpy as np
from node_harness import connect

from cov_accel_node.scenarios import random_scenario
from cov_accel_node.timing_log import read_timings, recover

DOMAIN_ID = 63


def _serve(node, ros_context, count: int, name: str) -> list[int]:
    client = connect(node, ros_context, name)
    ids = []
    try:
        rng = np.random.default_rng(count)
        for k in range(count):
            job = random_scenario(rng, k % 2, 1 + k % 3)
            response, _, _ = client.compute(job.P, job.dydxv, job.dydhd, job.padd)
            assert response.success, response.message
            ids.append(response.timing.request_id)
    finally:
        client.close()
    return ids


def test_sigterm_finishes_log(start_node, ros_context):
    node = start_node("golden", namespace="term")
    ids = _serve(node, ros_context, 6, "term_client")
    assert node.stop(signal.SIGTERM) == 0
    assert "timing log closed" in node.output()
    from mcap.reader import make_reader

    with open(node.timing_log, "rb") as f:
        assert make_reader(f).get_summary().statistics.message_count == 6
    assert [t.request_id for t in read_timings(node.timing_log)] == ids


def test_sigkill_keeps_answered_records(start_node, ros_context, tmp_path):
    node = start_node("golden", namespace="kill", publish_timing=False)
    ids = _serve(node, ros_context, 5, "kill_client")
    node.proc.kill()
    node.proc.wait(10)
    assert [t.request_id for t in read_timings(node.timing_log)] == ids
    assert recover(node.timing_log, tmp_path / "recovered.mcap") == 5
