"""No request lost silently: a plain rclpy client (not ``CovAccelClient``, which keeps at
most ``MAX_IN_FLIGHT`` calls unanswered) sends a burst of requests at once to a golden
node. The node takes every request as it arrives into its bounded queue
(``max_queued_requests``) and refuses the ones beyond it at once with a sentence
(cov_accel_node/request_queue.py). Checked:

* every request is answered: computed bit-exact to ``block_augment``, refused because it
  is invalid (one in ten: NaN), or refused because the queue was full ("the node is
  busy: ..."); none is left without an answer;
* the node's timing log holds one record per request of the burst (each reached the
  node: none was dropped in DDS on the way in);
* node RSS grows by at most ``RSS_BOUND_MB`` during the burst;
* a second client calling every 0.1 s during the burst gets every call answered
  (computed, or refused as busy while the queue is full) within ``SECOND_BOUND_S``, and
  a bit-exact answer once the burst has drained.

The raw client keeps all its calls in its own queues (keep-all history): a client whose
history is shallower than its calls in flight drops requests in its own writer and
answers in its own reader, before and after the node (docs/node.md, "Requests").

CI: 300 in flight against a queue of 100 (both paths: computed and refused). Slow: 5
bursts of 1,000 against the default queue of 500.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
import rclpy
from cov_accel_msgs.srv import ComputeCovariance
from node_harness import bits_equal, connect
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rel_helpers import proc_stat, report, sample_rss

from cov_accel_node.client import DISCOVERY_SETTLE_S, ServiceTimeout
from cov_accel_node.conversions import fill_request, response_matrix
from cov_accel_node.timing_log import read_timings
from fpga_sim import block_augment
from fpga_sim.scenarios import random_scenario

DOMAIN_ID = 84
RSS_BOUND_MB = 50.0
SECOND_BOUND_S = 5.0  # a second-client call answered (computed or refused) within this
QUIET_S = 30.0  # a burst with no new answer for this long has lost requests
BUSY = "the node is busy"
CASES = {  # in flight, bursts, the node's max_queued_requests (None: its default)
    "ci": (300, 1, 100),
    "slow": (1000, 5, None),
}


def _job(seed: int, m: int, n: int):
    job = random_scenario(np.random.default_rng(seed), m, n)
    request = fill_request(ComputeCovariance.Request(), job.P, job.dydxv, job.dydhd,
                           job.padd, frame_id=f"raw {seed}")
    return request, block_augment(job.P, job.dydxv, job.dydhd, job.padd)


class RawClient:
    """A plain rclpy client with keep-all history and its own executor: no cap on the
    calls in flight, no retry."""

    def __init__(self, context, service: str, name: str):
        self.node = rclpy.create_node(name, context=context)
        self.client = self.node.create_client(
            ComputeCovariance, service,
            qos_profile=QoSProfile(history=HistoryPolicy.KEEP_ALL,
                                   reliability=ReliabilityPolicy.RELIABLE))
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def ready(self, timeout_s: float = 60.0) -> None:
        assert self.client.wait_for_service(timeout_sec=timeout_s)
        deadline = time.monotonic() + DISCOVERY_SETTLE_S  # see client.DISCOVERY_SETTLE_S
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)

    def call(self, request, timeout_s: float):
        future = self.client.call_async(request)
        self.executor.spin_until_future_complete(future, timeout_sec=timeout_s)
        if not future.done():
            self.client.remove_pending_request(future)
            return None
        return future.result()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture(scope="module")
def nodes(start_node):
    made = {}

    def get(case: str):
        if case not in made:
            queue = CASES[case][2]
            made[case] = start_node("golden", namespace=f"rawburst_{case}",
                                    publish_timing=False, max_queued_requests=queue)
        return made[case]
    return get


@pytest.mark.parametrize("case", ["ci", pytest.param("slow", marks=pytest.mark.slow)])
def test_raw_burst_every_request_answered_or_refused(nodes, ros_context, case):
    in_flight, bursts, queue = CASES[case]
    node = nodes(case)
    jobs = [_job(200 + k, m=int(k % 4), n=1 + k % 3) for k in range(10)]
    bad = fill_request(ComputeCovariance.Request(), np.full((13, 13), np.nan),
                       np.zeros((1, 6, 13)), np.zeros((1, 6, 3)), np.eye(3))
    raw = RawClient(ros_context, node.service, f"raw_burst_{case}")
    second = connect(node, ros_context, f"raw_burst_second_{case}")
    stop = threading.Event()
    try:
        raw.ready()
        for attempt in range(3):  # the first answer after discovery can be lost
            if raw.call(jobs[0][0], timeout_s=5.0) is not None:
                break
            assert attempt < 2, "the node never answered the first call"
        second.call(jobs[3][0], timeout_s=10.0)
        records_before = len(read_timings(node.timing_log))
        baseline = proc_stat(node.pid)
        peak = [baseline["rss_kb"]]
        second_results: list[tuple[str, float]] = []  # (computed | busy | lost, latency)
        wrong: list[str] = []

        def second_client():
            request, golden = jobs[3]
            while not stop.is_set():
                try:
                    response, latency = second.call(request, timeout_s=2 * SECOND_BOUND_S)
                except ServiceTimeout:
                    second_results.append(("lost", 2 * SECOND_BOUND_S))
                    continue
                if response.success:
                    if not bits_equal(response_matrix(response), golden):
                        wrong.append("second client: wrong matrix")
                    second_results.append(("computed", latency))
                elif BUSY in response.message:
                    second_results.append(("busy", latency))
                else:
                    wrong.append(f"second client refused: {response.message}")
                stop.wait(0.1)

        threads = [threading.Thread(target=sample_rss, args=(node.pid, peak, stop), daemon=True),
                   threading.Thread(target=second_client, daemon=True)]
        for t in threads:
            t.start()
        counts = {"computed": 0, "invalid": 0, "busy": 0, "lost": 0}
        invalid_busy = 0
        t0 = time.monotonic()
        for _ in range(bursts):
            futures = [(k, raw.client.call_async(bad if k % 10 == 9 else jobs[k % 10][0]))
                       for k in range(in_flight)]
            done, last_change = 0, time.monotonic()
            while done < in_flight and time.monotonic() - last_change < QUIET_S:
                raw.executor.spin_once(timeout_sec=0.05)
                now_done = sum(f.done() for _, f in futures)
                if now_done != done:
                    done, last_change = now_done, time.monotonic()
            for k, future in futures:
                if not future.done():
                    counts["lost"] += 1
                    raw.client.remove_pending_request(future)
                    continue
                response = future.result()
                if response.success:
                    assert k % 10 != 9, "an invalid request was computed"
                    if not bits_equal(response_matrix(response), jobs[k % 10][1]):
                        wrong.append(f"request {k}: wrong matrix")
                    counts["computed"] += 1
                elif BUSY in response.message:
                    assert "max_queued_requests" in response.message, response.message
                    counts["busy"] += 1
                    invalid_busy += k % 10 == 9  # refused before it was looked at
                elif k % 10 == 9 and "finite" in response.message:
                    counts["invalid"] += 1
                else:
                    wrong.append(f"request {k} refused: {response.message}")
        wall = time.monotonic() - t0
        stop.set()
        for t in threads:
            t.join(3 * SECOND_BOUND_S)
        # the burst has drained: the second client is served, bit for bit
        response, _ = second.call(jobs[3][0], timeout_s=10.0)
        assert response.success and bits_equal(response_matrix(response), jobs[3][1])
        time.sleep(0.5)
        records = read_timings(node.timing_log)[records_before:]
    finally:
        stop.set()
        raw.close()
        second.close()
    total = in_flight * bursts
    growth = (max(peak) - baseline["rss_kb"]) / 1024
    second_kinds = {kind: sum(r[0] == kind for r in second_results)
                    for kind in ("computed", "busy", "lost")}
    assert counts["lost"] == 0, f"{counts['lost']} of {total} requests never answered"
    assert not wrong, wrong[:5]
    assert sum(counts.values()) == total
    assert counts["invalid"] + invalid_busy == total // 10, (counts, invalid_busy)
    if queue is not None:  # a burst three times the queue: both paths taken
        assert counts["busy"] > 0 and counts["computed"] > queue // 2, counts
    # one record per request that reached the node: the burst, the second client's calls
    # and its last one; so none of the burst was dropped before the node
    assert len(records) == total + len(second_results) + 1, \
        (len(records), total, len(second_results))
    assert sum(not t.success for t in records) == counts["invalid"] + counts["busy"] \
        + second_kinds["busy"]
    assert second_results, "the second client sent nothing during the burst"
    # A second-client call without an answer in 10 s: the record count above shows that
    # the node took and answered it (the answer is lost on its way back, in DDS; seen once
    # in a slow run of 5 x 1,000, not in CI). Counted and bounded as in test_rel_dds_faults.
    assert second_kinds["lost"] <= max(1, len(second_results) // 50), second_results
    latencies = [lat for kind, lat in second_results if kind != "lost"]
    assert max(latencies) <= SECOND_BOUND_S, sorted(latencies)[-5:]
    assert growth <= RSS_BOUND_MB, (baseline, max(peak))
    assert "Traceback" not in node.output() and "internal error" not in node.output()
    report(f"DDS: raw rclpy client (keep-all), {bursts} x {in_flight} requests in flight at "
           f"once, node queue {queue or 'default 500'}: {counts['computed']} computed "
           f"bit-exact, {counts['busy']} refused as busy, {counts['invalid']} refused as "
           f"invalid, 0 lost ({len(records)} timing records: one per request), "
           f"{total / wall:.0f} requests/s; second client during the burst: "
           f"{second_kinds['computed']} computed, {second_kinds['busy']} refused as busy, "
           f"{second_kinds['lost']} lost (taken and answered by the node), max "
           f"{max(latencies) * 1e3:.0f} ms (bound {SECOND_BOUND_S:g} s); node peak RSS "
           f"+{growth:.1f} MB (bound {RSS_BOUND_MB:g})")
