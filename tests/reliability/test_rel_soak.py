"""Soak (slow): a SLAM client at its frame rate (30 Hz, Civera-style feature
initialisation through ``cov_accel_slam_demo``'s ``run_slam``) against the rtl node
for ``COV_ACCEL_SOAK_MINUTES`` (default 30; ``bash scripts/soak.sh --minutes M``).
Every answer is checked bit for bit against ``block_augment``; the node's and the
simulator's memory and file descriptors are sampled every few seconds and printed.

Bounds (after a warm-up of 10 % of the run, at least one minute): node RSS grows by at
most 50 MB, simulator RSS by at most 20 MB, neither gains more than 2 file descriptors,
the simulator is never restarted, and no process of the node outlives it.
"""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest
import rclpy
from node_harness import alive, descendants
from rel_helpers import SMALL_RTL, proc_stat, report, simulator_pids

from cov_accel_node.client import CovAccelClient
from cov_accel_node.slam.ekf import SlamConfig
from cov_accel_node.slam.run import run_slam

# (a soak run beside other ROS tests on one machine takes a domain of its own:
# `bash scripts/soak.sh --domain D`)
DOMAIN_ID = int(os.environ.get("COV_ACCEL_SOAK_DOMAIN_ID", "85"))
MINUTES = float(os.environ.get("COV_ACCEL_SOAK_MINUTES", "30"))
RATE_HZ = float(os.environ.get("COV_ACCEL_SOAK_RATE", "30"))  # the SLAM frame rate asked
NODE_RSS_BOUND_MB = 50
SIM_RSS_BOUND_MB = 20
FD_BOUND = 2

pytestmark = pytest.mark.slow


def test_soak(start_node, domain_id):
    node = start_node("rtl", namespace=None, publish_timing=False, request_timeout_s=20.0,
                      **SMALL_RTL)
    rclpy.init(domain_id=domain_id)
    samples: list[dict] = []
    stop = threading.Event()
    try:
        caller = CovAccelClient("soak_slam_client", node.service, timeout_s=120)
        assert caller.wait(600), node.output()
        (sim,) = simulator_pids(node.pid)
        period = max(2.0, MINUTES * 60 / 120)
        t0 = time.monotonic()

        def sample():
            while not stop.is_set():
                n, s = proc_stat(node.pid), proc_stat(sim)
                samples.append({"t": time.monotonic() - t0, "node_mb": n["rss_kb"] / 1024,
                                "sim_mb": s["rss_kb"] / 1024, "node_fds": n["fds"],
                                "sim_fds": s["fds"], "procs": len(descendants(node.pid)),
                                "sims": simulator_pids(node.pid)})
                stop.wait(period)

        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
        runs, requests, frames, latencies = 0, 0, 0, []
        while time.monotonic() - t0 < MINUTES * 60:
            config = SlamConfig(frames=300, features_per_frame=4, first_frame_features=16,
                                max_state=SMALL_RTL["max_state"], seed=runs)
            stats = run_slam(config, caller, rate_hz=RATE_HZ, check_golden=True)
            assert stats["ok"], stats["failures"]
            assert stats["golden_mismatches"] == 0
            runs += 1
            requests += stats["requests"]
            frames += stats["frames"]
            latencies.append(stats["latency_p95_s"])
        elapsed = time.monotonic() - t0
        stop.set()
        sampler.join(30)
        caller.close()
    finally:
        stop.set()
        rclpy.try_shutdown()
    children = node.remember_descendants()
    assert node.stop(signal.SIGINT, timeout_s=60) == 0, node.output()
    time.sleep(1)
    left = [pid for pid in children if alive(pid)]

    print("\nsoak samples (t s, node RSS MB, sim RSS MB, node fds, sim fds, processes)")
    for s in samples:
        print(f"  {s['t']:7.0f} {s['node_mb']:8.1f} {s['sim_mb']:8.1f} {s['node_fds']:5d} "
              f"{s['sim_fds']:5d} {s['procs']:3d}")
    warm = max(60.0, 0.1 * elapsed)
    base = [s for s in samples if s["t"] >= warm][:1] or samples[-1:]
    after = [s for s in samples if s["t"] >= warm]
    b = base[0]
    growth = {key: max(s[key] for s in after) - b[key]
              for key in ("node_mb", "sim_mb", "node_fds", "sim_fds")}
    report(f"soak: {elapsed / 60:.1f} min, {runs} SLAM runs, {frames} frames (target "
           f"{RATE_HZ:g} Hz, "
           f"achieved {frames / elapsed:.1f} Hz), {requests} requests, all bit-exact; worst "
           f"run p95 latency "
           f"{max(latencies) * 1e3:.1f} ms")
    report(f"soak memory after {warm:.0f} s warm-up: node {b['node_mb']:.1f} MB -> max "
           f"{max(s['node_mb'] for s in after):.1f} MB (+{growth['node_mb']:.1f}, bound "
           f"{NODE_RSS_BOUND_MB}); simulator {b['sim_mb']:.1f} -> max "
           f"{max(s['sim_mb'] for s in after):.1f} MB (+{growth['sim_mb']:.1f}, bound "
           f"{SIM_RSS_BOUND_MB}); fds node +{growth['node_fds']}, simulator "
           f"+{growth['sim_fds']} (bound {FD_BOUND}); {len(samples)} samples; processes "
           f"left after stop: {len(left)}")
    first, last = samples[0], samples[-1]
    report(f"soak start -> end: node {first['node_mb']:.1f} -> {last['node_mb']:.1f} MB, "
           f"{first['node_fds']} -> {last['node_fds']} fds; simulator {first['sim_mb']:.1f} "
           f"-> {last['sim_mb']:.1f} MB, {first['sim_fds']} -> {last['sim_fds']} fds")
    assert growth["node_mb"] <= NODE_RSS_BOUND_MB
    assert growth["sim_mb"] <= SIM_RSS_BOUND_MB
    assert growth["node_fds"] <= FD_BOUND and growth["sim_fds"] <= FD_BOUND
    assert all(s["sims"] == [sim] for s in samples), "the simulator was restarted"
    assert not left, f"processes outlived the node: {left}"
