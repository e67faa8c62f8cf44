"""Load: 8 clients x 50 requests (mixed n and N) at once against one node. Every
answer is bit for bit ``block_augment`` of its own request (the request's frame_id
comes back in the timing record, so an answer given to the wrong client would show),
none is lost (400 distinct request ids, 400 timing records); throughput and latency
p50 / p95 / p99 are reported. CI: golden backend. ``-m slow``: the same on the rtl
backend with a pool of two simulators (small engine configuration).
"""

from __future__ import annotations

import signal
import threading
import time

import numpy as np
import pytest
from cov_accel_msgs.srv import ComputeCovariance
from node_harness import bits_equal, connect
from rel_helpers import SMALL_RTL, report

from cov_accel_node.client import ServiceTimeout
from cov_accel_node.conversions import fill_request, response_matrix
from cov_accel_node.timing_log import read_timings
from fpga_sim import block_augment
from fpga_sim.scenarios import random_scenario

DOMAIN_ID = 82
CLIENTS = 8
PER_CLIENT = 50


def _jobs(seed: int, count: int, max_m: int, ns: tuple[int, ...]):
    rng = np.random.default_rng(seed)
    jobs = []
    for k in range(count):
        n = int(rng.choice(ns))
        m = int(rng.integers(0, max_m + 1))
        job = random_scenario(rng, m, n, per_feature_padd=bool(k % 3 == 0), dense=bool(k % 2))
        request = fill_request(ComputeCovariance.Request(), job.P, job.dydxv, job.dydhd,
                               job.padd, frame_id=f"client {seed} request {k}")
        jobs.append((request, block_augment(job.P, job.dydxv, job.dydhd, job.padd)))
    return jobs


def _load(node, ros_context, label: str, max_m: int, ns: tuple[int, ...]) -> None:
    work = [_jobs(c, PER_CLIENT, max_m, ns) for c in range(CLIENTS)]
    clients = [connect(node, ros_context, f"load_client_{c}") for c in range(CLIENTS)]
    # one call each first: the service matches a client's response reader only after
    # discovery, and rmw_fastrtps drops a response sent before that (ros2/rmw_fastrtps#390)
    # and that first response can be lost: a short timeout, then send it again
    for client in clients:
        for attempt in range(3):
            try:
                client.call(work[0][0][0], timeout_s=20)
                break
            except ServiceTimeout:
                if attempt == 2:
                    raise
    results: dict[int, list] = {c: [] for c in range(CLIENTS)}
    errors: list[str] = []
    go = threading.Barrier(CLIENTS + 1)

    def run(c: int) -> None:
        go.wait()
        for request, golden in work[c]:
            try:
                response, latency = clients[c].call(request, timeout_s=300)
            except Exception as exc:  # noqa: BLE001 - reported below
                errors.append(f"client {c}: {exc!r}")
                return
            results[c].append((request, golden, response, latency))

    threads = [threading.Thread(target=run, args=(c,)) for c in range(CLIENTS)]
    for t in threads:
        t.start()
    go.wait()
    t0 = time.perf_counter()
    for t in threads:
        t.join(900)
    wall = time.perf_counter() - t0
    for client in clients:
        client.close()
    if errors:
        assert node.stop(signal.SIGINT, timeout_s=60) == 0
        logged = {t.header.frame_id for t in read_timings(node.timing_log)}
        lost = []
        for c in range(CLIENTS):
            for request, _ in work[c][len(results[c]):][:1]:
                where = request.header.frame_id
                how = ("answered by the node, the response never came" if where in logged
                       else "never reached the node")
                lost.append(f"{where} ({how})")
        raise AssertionError(f"{errors}; lost: {lost}")
    latencies, ids = [], []
    for c in range(CLIENTS):
        assert len(results[c]) == PER_CLIENT, f"client {c} got {len(results[c])} answers"
        for request, golden, response, latency in results[c]:
            where = request.header.frame_id
            assert response.success, f"{where}: {response.message}"
            assert response.timing.header.frame_id == where, "answer of another request"
            assert bits_equal(response_matrix(response), golden), f"{where}: wrong matrix"
            latencies.append(latency)
            ids.append(response.timing.request_id)
    total = CLIENTS * PER_CLIENT
    if len(set(ids)) != total:
        from collections import defaultdict
        by_id = defaultdict(list)
        for c in range(CLIENTS):
            for request, _, response, _ in results[c]:
                by_id[response.timing.request_id].append(request.header.frame_id)
        dup = {k: v for k, v in by_id.items() if len(v) > 1}
        raise AssertionError(f"{total - len(set(ids))} duplicate request ids: "
                             f"{list(dup.items())[:5]}")
    p50, p95, p99 = np.percentile(latencies, [50, 95, 99]) * 1e3
    report(f"load ({label}): {CLIENTS} clients x {PER_CLIENT} requests (n in {ns}, N 13.."
           f"{13 + 6 * max_m}): {total}/{total} bit-exact, none lost or mixed up; "
           f"{total / wall:.1f} requests/s; latency p50 {p50:.1f} ms, p95 {p95:.1f} ms, "
           f"p99 {p99:.1f} ms, max {max(latencies) * 1e3:.1f} ms")
    return ids


def test_eight_clients_golden(start_node, ros_context):
    node = start_node("golden", namespace="load_golden", publish_timing=False)
    ids = _load(node, ros_context, "golden", 20, (1, 2, 4, 8, 16, 32))
    assert node.stop(signal.SIGINT, timeout_s=60) == 0
    logged = [t.request_id for t in read_timings(node.timing_log)]
    assert len(logged) == len(ids) + CLIENTS and set(ids) <= set(logged)  # + the warm-ups


@pytest.mark.slow
def test_eight_clients_rtl_pool(start_node, ros_context):
    node = start_node("rtl", namespace="load_rtl", publish_timing=False, pool_size=2,
                      request_timeout_s=30.0, **SMALL_RTL)
    ids = _load(node, ros_context, "rtl, pool of 2 simulators", 10, (1, 2, 4, 8, 16))
    assert node.stop(signal.SIGINT, timeout_s=60) == 0
    logged = [t.request_id for t in read_timings(node.timing_log)]
    assert len(logged) == len(ids) + CLIENTS and set(ids) <= set(logged)  # + the warm-ups
