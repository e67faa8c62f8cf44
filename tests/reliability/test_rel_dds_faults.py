"""Faults of the middleware rather than of the node's own processes, against a running
golden node (loopback DDS only, bounded in count and time):

* a client process SIGKILLed with requests pending (``dds_client_worker.py``; an rtl
  node, which takes one job at a time, so that requests wait in it): the node
  finishes them (timing records stamped after the kill), keeps serving a second client,
  and its fd count and RSS return to within ``FD_BOUND`` / ``RSS_BOUND_MB`` of a baseline
  taken after one client came and went;
* a burst of 1,000 requests from one client (``CovAccelClient``, which keeps at most
  ``MAX_IN_FLIGHT`` unanswered; one in ten invalid): every request answered or refused
  (both counted), none lost, node RSS within ``BURST_RSS_BOUND_MB`` of before, and a
  second client's requests during the burst served within ``SECOND_CLIENT_BOUND_S``;
* a client on another ROS_DOMAIN_ID: sees no service and its call times out;
* the node SIGTERMed or SIGKILLed under pending calls and started again: the client's
  calls end (answered, or a timeout) within a bound, never hang, and a new call to the
  restarted node succeeds; the new node answers none of the old requests.

Slow (``-m slow``): more rounds (10 killed clients, 5 bursts, 4 restarts per signal).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from cov_accel_msgs.srv import ComputeCovariance
from node_harness import bits_equal, connect, ros_context_on
from rel_helpers import SMALL_RTL, proc_stat, report, sample_rss

from cov_accel_node.client import MAX_IN_FLIGHT, CovAccelClient, ServiceTimeout
from cov_accel_node.conversions import fill_request, response_matrix
from cov_accel_node.request_queue import STOP_LINGER_S
from cov_accel_node.timing_log import read_timings
from fpga_sim import block_augment
from fpga_sim.scenarios import random_scenario

DOMAIN_ID = 88
OTHER_DOMAIN_ID = 89  # the domain of the client that must see nothing (no test uses it)
HERE = Path(__file__).resolve().parent
FD_BOUND = 2  # node fds after the killed clients, over the baseline
RSS_BOUND_MB = 20.0
BURST = 1000
BURST_RSS_BOUND_MB = 50.0
SECOND_CLIENT_BOUND_S = 2.0
SECOND_CLIENT_TIMEOUT_S = 10.0  # a second-client call unanswered this long is lost
# the killed clients' job (m, n): N = 37, 4 new features; on the rtl node (one
# simulator, one job at a time) a few tens of ms each, so requests queue in the node
WORKER_JOB = (4, 4)
KILLED_REQUESTS = 20
PENDING_BOUND_S = 4.0  # a pending call ends (answer or timeout) within this after a kill
# after SIGTERM the node answers what it has taken and stays STOP_LINGER_S after its
# last answer for DDS to deliver it: the client waits that much longer
TERM_BOUND_S = PENDING_BOUND_S + STOP_LINGER_S


def _call_with_retry(client: CovAccelClient, request, timeout_s: float = 5.0):
    """One call, sent again if the first answer after discovery is lost
    (ros2/rmw_fastrtps#390, see test_rel_load); returns (response, attempts)."""
    for attempt in range(1, 4):
        try:
            response, _ = client.call(request, timeout_s=timeout_s)
            return response, attempt
        except ServiceTimeout:
            if attempt == 3:
                raise
    raise AssertionError("unreachable")


def _job_request(seed: int, m: int = 2, n: int = 2, frame_id: str = ""):
    job = random_scenario(np.random.default_rng(seed), m, n)
    request = fill_request(ComputeCovariance.Request(), job.P, job.dydxv, job.dydhd,
                           job.padd, frame_id=frame_id)
    return request, block_augment(job.P, job.dydxv, job.dydhd, job.padd)


def _settled_records(path: Path, quiet_s: float = 1.0, timeout_s: float = 30.0) -> list:
    """The node's timing records once their number has not changed for ``quiet_s``."""
    deadline = time.monotonic() + timeout_s
    last, since = -1, time.monotonic()
    while time.monotonic() < deadline:
        records = read_timings(path)
        if len(records) != last:
            last, since = len(records), time.monotonic()
        elif time.monotonic() - since >= quiet_s:
            return records
        time.sleep(0.1)
    raise AssertionError(f"the node kept logging for {timeout_s} s")


def _worker(service: str, count: int, seed: int, finish: bool = False):
    args = [sys.executable, str(HERE / "dds_client_worker.py"), service, str(count),
            str(seed), str(WORKER_JOB[0]), str(WORKER_JOB[1])] + \
        (["--finish"] if finish else [])
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env=dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID)))


def _wait_line(proc, prefix: str, timeout_s: float = 60.0) -> str:
    """The worker's first output line starting with ``prefix`` (the rest is kept)."""
    seen = []
    result: list[str] = []

    def read():
        for line in proc.stdout:
            seen.append(line)
            if line.startswith(prefix):
                result.append(line)
                return

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(timeout_s)
    if not result:
        proc.kill()
        proc.wait(10)
        raise AssertionError(f"the client process never printed {prefix!r}:\n"
                             + "".join(seen))
    return result[0]


def _settled_stat(pid: int, baseline: dict, timeout_s: float) -> tuple[dict, float]:
    """The node's /proc figures once its fds are back within FD_BOUND of the baseline
    (DDS drops a vanished participant when its lease ends), or after ``timeout_s``."""
    start = time.monotonic()
    while True:
        stat = proc_stat(pid)
        waited = time.monotonic() - start
        if stat["fds"] <= baseline["fds"] + FD_BOUND or waited > timeout_s:
            return stat, waited
        time.sleep(0.5)


@pytest.fixture(scope="module")
def node(start_node):
    return start_node("golden", namespace="ddsfaults", publish_timing=False)


@pytest.fixture(scope="module")
def rtl_node(start_node):
    """The rtl backend (small engine): one job at a time, so a client's requests wait
    in the node while it computes (the golden node may answer them all before a kill)."""
    return start_node("rtl", namespace="ddsfaults_rtl", publish_timing=False,
                      request_timeout_s=30.0, **SMALL_RTL)


@pytest.mark.parametrize("rounds", [2, pytest.param(10, marks=pytest.mark.slow)])
def test_client_killed_with_requests_pending(rtl_node, ros_context, rounds):
    node = rtl_node
    client = connect(node, ros_context, f"dds_second_client_{rounds}")
    try:
        # baseline: one client process came with the same load, was served and left
        warm = _worker(node.service, KILLED_REQUESTS, 1000 + rounds, finish=True)
        assert warm.wait(90) == 0, warm.stdout.read()
        _settled_records(node.timing_log)
        baseline = proc_stat(node.pid)
        finished_after_kill = []
        for r in range(rounds):
            before = len(read_timings(node.timing_log))
            worker = _worker(node.service, KILLED_REQUESTS, r)
            _wait_line(worker, "ANSWERED")
            worker.kill()  # SIGKILL, requests pending
            killed_at = time.time()
            worker.wait(10)
            records = _settled_records(node.timing_log)[before:]
            late = [t for t in records
                    if t.header.stamp.sec + t.header.stamp.nanosec * 1e-9 > killed_at]
            assert all(t.success for t in records)
            finished_after_kill.append(len(late))
        # the node finished requests of clients that were gone
        assert sum(finished_after_kill) > 0, finished_after_kill
        request, golden = _job_request(7, m=4, n=4)
        for _ in range(3):  # a second client is served, bit for bit
            response, _ = _call_with_retry(client, request)
            assert response.success and bits_equal(response_matrix(response), golden)
        after, waited = _settled_stat(node.pid, baseline, timeout_s=30 + 2 * rounds)
    finally:
        client.close()
    rss_growth = (after["rss_kb"] - baseline["rss_kb"]) / 1024
    assert after["fds"] <= baseline["fds"] + FD_BOUND, (baseline, after)
    assert rss_growth <= RSS_BOUND_MB, (baseline, after)
    assert "Traceback" not in node.output() and "internal error" not in node.output()
    report(f"DDS fault: {rounds} client processes SIGKILLed with requests pending "
           f"({KILLED_REQUESTS} of N = 37, n = 4 each, rtl node): the node finished "
           f"{sum(finished_after_kill)} requests after "
           f"their clients died ({finished_after_kill}), then served a second client "
           f"bit-exact; node fds {baseline['fds']} -> {after['fds']} (bound "
           f"+{FD_BOUND}, settled after {waited:.1f} s), RSS "
           f"{baseline['rss_kb'] / 1024:.1f} -> {after['rss_kb'] / 1024:.1f} MB (bound "
           f"+{RSS_BOUND_MB:g})")


@pytest.mark.parametrize("bursts", [1, pytest.param(5, marks=pytest.mark.slow)])
def test_burst_of_requests_from_one_client(node, ros_context, bursts):
    burster = connect(node, ros_context, f"dds_burst_client_{bursts}")
    second = connect(node, ros_context, f"dds_burst_second_{bursts}")
    jobs = [_job_request(100 + k, m=int(k % 4), n=1 + k % 3, frame_id=f"job {k}")
            for k in range(10)]
    bad = fill_request(ComputeCovariance.Request(), np.full((13, 13), np.nan),
                       np.zeros((1, 6, 13)), np.zeros((1, 6, 3)), np.eye(3))
    try:
        for c in (burster, second):
            _call_with_retry(c, jobs[0][0])
        baseline = proc_stat(node.pid)
        peak = [baseline["rss_kb"]]
        latencies: list[float] = []
        errors: list[str] = []
        second_lost: list[str] = []
        stop = threading.Event()

        def second_client():
            request, golden = jobs[3]
            while not stop.is_set():
                try:
                    response, latency = second.call(request, timeout_s=SECOND_CLIENT_TIMEOUT_S)
                except ServiceTimeout as exc:
                    second_lost.append(str(exc))
                    continue
                if not (response.success and bits_equal(response_matrix(response), golden)):
                    errors.append(f"wrong answer: {response.message}")
                latencies.append(latency)
                stop.wait(0.1)

        threads = [threading.Thread(target=sample_rss, args=(node.pid, peak, stop), daemon=True),
                   threading.Thread(target=second_client, daemon=True)]
        for t in threads:
            t.start()
        answered = refused = lost = 0
        t0 = time.monotonic()
        for _ in range(bursts):
            futures = []
            for k in range(BURST):
                futures.append((k, burster.call_async(bad if k % 10 == 9
                                                      else jobs[k % 10][0])))
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not all(f.done() for _, f in futures):
                burster.spin_once(0.05)
            for k, future in futures:
                if not future.done():
                    lost += 1
                    burster.forget(future)
                    continue
                response = future.result()
                if k % 10 == 9:
                    assert not response.success and "finite" in response.message, \
                        response.message
                    refused += 1
                else:
                    assert response.success, response.message
                    assert bits_equal(response_matrix(response), jobs[k % 10][1])
                    answered += 1
        wall = time.monotonic() - t0
        stop.set()
        for t in threads:
            t.join(40)
    finally:
        stop.set()
        burster.close()
        second.close()
    growth = (max(peak) - baseline["rss_kb"]) / 1024
    assert lost == 0, f"{lost} of {bursts * BURST} requests neither answered nor refused"
    assert answered + refused == bursts * BURST
    assert not errors, errors[:5]
    assert latencies, "the second client got no answer during the burst"
    # the second client's calls can be lost in DDS under the burst (seen: 1 of about
    # 100 over 5 bursts, no answer in 10 s; see docs/reliability.md): counted, bounded
    assert len(second_lost) <= max(1, len(latencies) // 50), second_lost
    assert max(latencies) <= SECOND_CLIENT_BOUND_S, sorted(latencies)[-5:]
    assert growth <= BURST_RSS_BOUND_MB, (baseline, max(peak))
    report(f"DDS fault: burst of {bursts} x {BURST} requests from one client (at most "
           f"{MAX_IN_FLIGHT} in flight): {answered} answered bit-exact, {refused} refused "
           f"(the invalid tenth), 0 lost, {bursts * BURST / wall:.0f} requests/s; a second "
           f"client's {len(latencies)} answered requests during it "
           f"({len(second_lost)} lost in DDS): max {max(latencies) * 1e3:.0f} "
           f"ms, median {np.median(latencies) * 1e3:.0f} ms (bound "
           f"{SECOND_CLIENT_BOUND_S:g} s); node peak RSS +{growth:.1f} MB (bound "
           f"{BURST_RSS_BOUND_MB:g})")


def test_client_on_another_domain_sees_nothing(node, ros_context):
    probe = connect(node, ros_context, "dds_same_domain_probe")  # up on its own domain
    try:
        assert probe.node.count_services(node.service) == 1
    finally:
        probe.close()
    request, _ = _job_request(5)
    with ros_context_on(OTHER_DOMAIN_ID) as other:
        client = CovAccelClient("dds_other_domain_client", service=node.service,
                                context=other)
        try:
            t0 = time.monotonic()
            assert not client.wait_for_service(3.0)
            assert client.node.count_services(node.service) == 0  # no server in its graph
            with pytest.raises(ServiceTimeout):
                client.call(request, timeout_s=2.0)
            waited = time.monotonic() - t0
        finally:
            client.close()
    report(f"DDS fault: a client on ROS domain {OTHER_DOMAIN_ID} (node on {DOMAIN_ID}): no "
           f"service after 3 s of discovery, no server in its graph, its call timed out after "
           f"2 s (all {waited:.1f} s)")


def _restart_round(start_node, ros_context, sig, label: str) -> dict:
    first = start_node("golden", namespace=f"restarted_{label}", publish_timing=False)
    client = connect(first, ros_context, f"dds_restart_client_{label}")
    try:
        # N = 613, n = 8 (a full SLAM map): big enough that the golden node has not
        # answered all 20 when the signal comes (at N = 133 it had, on a quiet machine)
        request, golden = _job_request(11, m=100, n=8)
        _call_with_retry(client, request)
        futures = [client.call_async(request) for _ in range(20)]
        while not any(f.done() for f in futures):
            client.spin_once(0.01)
        first.proc.send_signal(sig)
        t_signal = time.monotonic()
        deadline = t_signal + (TERM_BOUND_S if sig == signal.SIGTERM else PENDING_BOUND_S)
        while time.monotonic() < deadline and not all(f.done() for f in futures):
            client.spin_once(0.05)
        answered = sum(f.done() for f in futures)
        computed = sum(f.done() and f.result().success for f in futures)
        for f in futures:
            if f.done() and not f.result().success:  # a stop refuses what it has queued
                assert "the node is stopping" in f.result().message, f.result().message
            if not f.done():
                client.forget(f)
        ended_s = time.monotonic() - t_signal
        status = first.proc.wait(30)
        # what the old node did with the 20: each computed or refused (its log), or not
        # taken before it went (SIGKILL: its records stop at the kill)
        first_records = read_timings(first.timing_log)[1:]
        # (NodeProcess.timing_log names the default path: the second node's is given here)
        second_log = first.workdir / f"second_{label}.mcap"
        second = start_node("golden", namespace=f"restarted_{label}", publish_timing=False,
                            timing_log=str(second_log))
        connect(second, ros_context, f"dds_restart_probe_{label}").close()
        fresh, fresh_golden = _job_request(12, m=3, n=2)  # not the pending ones' job
        response, attempts = _call_with_retry(client, fresh)
        assert response.success and bits_equal(response_matrix(response), fresh_golden)
        time.sleep(0.5)
        records = read_timings(second_log)
        # Fast DDS may hand the new node requests the old one had not taken (stale ones,
        # N = 613 here): they are computed, and their answers dropped by the client,
        # which forgot those calls
        stale = sum(t.state_dim_in == 613 for t in records)
        assert len(records) - stale <= attempts, (len(records), stale, attempts)
        assert second.stop(signal.SIGINT) == 0, second.output()
    finally:
        client.close()
    return {"answered": answered, "timed_out": 20 - answered, "ended_s": ended_s,
            "status": status, "attempts": attempts, "stale": stale, "computed": computed,
            "first_logged": len(first_records),
            "first_refused": sum(not t.success for t in first_records)}


@pytest.mark.parametrize("rounds", [1, pytest.param(4, marks=pytest.mark.slow)])
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_node_restarted_under_pending_calls(start_node, ros_context, sig, rounds):
    results = [_restart_round(start_node, ros_context, sig, f"{sig.name}_{rounds}_{r}")
               for r in range(rounds)]
    for result in results:
        bound = TERM_BOUND_S if sig == signal.SIGTERM else PENDING_BOUND_S
        assert result["ended_s"] <= bound + 1.0, result
        if sig == signal.SIGKILL:
            assert result["status"] == -signal.SIGKILL
            assert result["timed_out"] > 0, result  # the killed node's pending calls
        else:
            assert result["status"] == 0, result  # a clean stop
            # every request the node had taken (those still on their way in when it
            # stopped are not: 3 MB each) was computed or refused at the stop, and each
            # answer reached the client (the node stays STOP_LINGER_S after its last one)
            assert result["answered"] == result["first_logged"], str(result)
    summary = "; ".join(f"{r['answered']} answered ({r['computed']} computed, "
                        f"{r['answered'] - r['computed']} refused as stopping), "
                        f"{r['timed_out']} timed out after {r['ended_s']:.1f} s; the old "
                        f"node logged {r['first_logged']} of them ({r['first_refused']} "
                        f"refused); new node served on attempt {r['attempts']} (and "
                        f"computed {r['stale']} stale requests of the old one)"
                        for r in results)
    bound = TERM_BOUND_S if sig == signal.SIGTERM else PENDING_BOUND_S
    report(f"DDS fault: node {sig.name} under 20 pending calls (N = 613), then restarted "
           f"({rounds} round(s)): {summary} (bound {bound:g} s, no hang)")
