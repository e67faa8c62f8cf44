"""Node life cycle: SIGTERM ends it cleanly (finished log), SIGKILL loses no
record already answered, and the log can be rebuilt."""

from __future__ import annotations

import signal
import time

import numpy as np
import yaml
from mcap_check import doctor_problems, metadata_records, rosbag2_metadata_problems
from node_harness import alive, connect

from cov_accel_node.client import ServiceTimeout
from cov_accel_node.timing_log import read_timings, recover
from fpga_sim.scenarios import random_scenario

DOMAIN_ID = 63


FIRST_CALL_TIMEOUT_S = 10.0
FIRST_CALL_TRIES = 3


def _serve(node, ros_context, count: int, name: str) -> tuple[list[int], int]:
    """``count`` requests answered; (their request ids, the first call's lost answers).
    Only the first call is sent again when its answer does not come: the first answer
    after discovery can be lost in DDS (ros2/rmw_fastrtps#390, see
    cov_accel_node.client.DISCOVERY_SETTLE_S); the node has then computed and logged it."""
    client = connect(node, ros_context, name)
    ids = []
    lost = 0
    try:
        rng = np.random.default_rng(count)
        for k in range(count):
            job = random_scenario(rng, k % 2, 1 + k % 3)
            while True:
                try:
                    response, _, _ = client.compute(
                        job.P, job.dydxv, job.dydhd, job.padd,
                        timeout_s=FIRST_CALL_TIMEOUT_S if k == 0 else 60.0)
                    break
                except ServiceTimeout:
                    lost += 1
                    if k > 0 or lost == FIRST_CALL_TRIES:
                        raise
            assert response.success, response.message
            ids.append(response.timing.request_id)
    finally:
        client.close()
    return ids, lost


def test_sigterm_finishes_log(start_node, ros_context):
    node = start_node("golden", namespace="term")
    ids, lost = _serve(node, ros_context, 6, "term_client")
    assert node.stop(signal.SIGTERM) == 0
    assert "timing log closed" in node.output()
    from mcap.reader import make_reader

    # every request the node computed is in the log: the 6 answered and, first, the
    # first call's attempts whose answer DDS lost (request ids 1..lost)
    with open(node.timing_log, "rb") as f:
        assert make_reader(f).get_summary().statistics.message_count == 6 + lost
    records = read_timings(node.timing_log)
    assert [t.request_id for t in records] == list(range(1, lost + 1)) + ids
    assert ids == list(range(lost + 1, lost + 7))
    assert {(t.dv_cols, t.dv_cols_skipped) for t in records} == {(0x1FFF, 0)}  # golden: all 13
    assert doctor_problems(node.timing_log) == []


def test_idle_node_leaves_a_complete_log(start_node):
    """A node stopped before answering anything: the log's data section holds the
    schema and channel its summary names, and the rosbag2 metadata record."""
    node = start_node("golden", namespace="idle")
    deadline = time.monotonic() + 60
    while "serving /idle/cov_accel/compute_covariance" not in node.output():
        assert node.proc.poll() is None and time.monotonic() < deadline, node.output()
        time.sleep(0.1)
    assert node.stop(signal.SIGTERM) == 0
    assert "timing log closed" in node.output()
    assert doctor_problems(node.timing_log) == []
    assert read_timings(node.timing_log) == []
    (record,) = [r for r in metadata_records(node.timing_log) if r.name == "rosbag2"]
    text = record.metadata["serialized_metadata"]
    assert rosbag2_metadata_problems(text) == []
    meta = yaml.safe_load(text)
    assert meta["message_count"] == 0
    (topic,) = meta["topics_with_message_count"]
    assert topic["topic_metadata"]["name"] == "/idle/cov_accel/timing"


def test_sigkill_keeps_answered_records(start_node, ros_context, tmp_path):
    node = start_node("golden", namespace="kill", publish_timing=False)
    ids, lost = _serve(node, ros_context, 5, "kill_client")
    node.proc.kill()
    node.proc.wait(10)
    assert [t.request_id for t in read_timings(node.timing_log)] == \
        list(range(1, lost + 1)) + ids
    assert recover(node.timing_log, tmp_path / "recovered.mcap") == 5 + lost


def test_signal_at_any_moment(start_node, ros_context):
    """SIGINT or SIGTERM at random moments (starting up, idle, requests in flight):
    the node always exits 0 with its log closed."""
    from cov_accel_msgs.srv import ComputeCovariance

    from cov_accel_node.client import CovAccelClient
    from cov_accel_node.conversions import fill_request

    rng = np.random.default_rng(2024)
    job = random_scenario(rng, 5, 16)
    request = fill_request(ComputeCovariance.Request(), job.P, job.dydxv, job.dydhd, job.padd)
    for round_ in range(8):
        node = start_node("golden", namespace=f"sig{round_}", validate=True)
        client = CovAccelClient(f"sig_client_{round_}", service=node.service,
                                context=ros_context)
        try:
            deadline = time.monotonic() + float(rng.uniform(0.0, 2.5))
            futures = []
            while time.monotonic() < deadline:
                if client.client.service_is_ready() and len(futures) < 20:
                    futures.append(client.call_async(request))
                client.executor.spin_once(timeout_sec=0.02)
            sig = signal.SIGINT if round_ % 2 == 0 else signal.SIGTERM
            status = node.stop(sig, timeout_s=30)
            output = node.output()
            if "starting the golden backend" not in output:
                # the signal came while Python was still loading (before rclpy.init):
                # the default action ends the process; nothing had been started
                assert status in (0, 1, -sig), output
                assert not node.timing_log.exists()
                continue
            assert status == 0, f"round {round_}, {sig!r}: exit {status}\n{output}"
            if "timing log:" in output:
                assert "timing log closed" in output, output
        finally:
            client.close()


def test_signal_during_the_model_build_ends_it(start_node, tmp_path, monkeypatch):
    """SIGINT while the rtl backend is still building its model (an empty build cache):
    the build is cancelled, its compiler processes end with it, the node exits 0."""
    monkeypatch.setenv("COV_ACCEL_SIM_CACHE", str(tmp_path / "empty_cache"))
    node = start_node("rtl", namespace="cold_build", lanes=1, max_n=2, max_state=19)
    deadline = time.monotonic() + 120
    while "[build] building" not in node.output():
        assert node.proc.poll() is None, node.output()
        assert time.monotonic() < deadline, "the build did not start:\n" + node.output()
        time.sleep(0.2)
    time.sleep(2.0)  # verilator (or the compiler) is running now
    builders = node.remember_descendants()
    assert builders, "no build process seen"
    status = node.stop(signal.SIGINT, timeout_s=30)
    output = node.output()
    assert status == 0, output
    assert "stopping it" in output and "cancelled" in output, output
    time.sleep(0.5)
    assert not [pid for pid in builders if alive(pid)], "a build process outlived the node"
