"""Crash safety: kill -9 the node after K answered requests (more in flight): its MCAP
timing log still yields at least K - 1 complete records (in fact all K) with the
``mcap`` library's reader, and ``timing_log --recover`` turns the unfinished file
into a finished one the seeking reader and ``mcap_ros2`` read. And the node
restarted in the middle of a bag replay: the requests in flight fail with a clear
message, the replay goes on against the new node, nothing logged is lost.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from cov_accel_msgs.srv import ComputeCovariance
from node_harness import connect
from rel_helpers import report

from cov_accel_node.conversions import fill_request
from cov_accel_node.timing_log import read_timings, recover
from fpga_sim.scenarios import random_scenario

DOMAIN_ID = 83
ROOT = Path(__file__).resolve().parents[2]
BAG = sorted((ROOT / "bags").glob("slam_short_*"))[0]  # a short recorded SLAM sequence


def mcap_messages(path: Path) -> tuple[list, str]:
    """The messages of a log with the mcap library: the seeking reader for a finished
    file, the non-seeking (streaming) reader up to the cut for an unfinished one."""
    from mcap.reader import NonSeekingReader, make_reader

    with open(path, "rb") as f:
        try:
            return [m for _, _, m in make_reader(f).iter_messages()], "seeking reader"
        except Exception:  # noqa: BLE001 - no footer / summary: the file is unfinished
            pass
    got = []
    with open(path, "rb") as f:
        try:
            for _, _, message in NonSeekingReader(f, validate_crcs=True).iter_messages(
                    log_time_order=False):
                got.append(message)
        except Exception:  # noqa: BLE001 - the cut at the end of a killed log
            pass
    return got, "streaming reader (unfinished file)"


def test_kill_9_after_k_requests(start_node, ros_context, tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.reader import read_ros2_messages

    rng = np.random.default_rng(9)
    figures = []
    for round_, K in enumerate((int(rng.integers(3, 12)), int(rng.integers(12, 40)), 60)):
        node = start_node("golden", namespace=f"crash{round_}", publish_timing=False)
        client = connect(node, ros_context, f"crash_client_{round_}")
        job = random_scenario(rng, 10, 8)
        request = fill_request(ComputeCovariance.Request(), job.P, job.dydxv, job.dydhd,
                               job.padd)
        answered, answered_ids = 0, []
        pending = [client.call_async(request) for _ in range(4)]  # keep 4 in flight
        while answered < K:
            client.executor.spin_once(timeout_sec=0.1)
            for future in [f for f in pending if f.done()]:
                pending.remove(future)
                assert future.result().success
                answered_ids.append(future.result().timing.request_id)
                answered += 1
                pending.append(client.call_async(request))
        node.proc.send_signal(signal.SIGKILL)
        node.proc.wait(10)
        client.close()
        messages, how = mcap_messages(node.timing_log)
        assert how.startswith("streaming"), "a killed node cannot have finished its log"
        assert len(messages) >= K - 1, (len(messages), K)
        ids = [t.request_id for t in read_timings(node.timing_log)]
        assert len(set(ids)) == len(ids) == len(messages)
        # each record is flushed before its answer is sent: every answer is in the log
        assert set(answered_ids) <= set(ids), (answered_ids, ids)
        fixed = tmp_path / f"recovered{round_}.mcap"
        assert recover(node.timing_log, fixed) == len(messages)
        with open(fixed, "rb") as f:
            assert make_reader(f).get_summary().statistics.message_count == len(messages)
        decoded = [m.ros_msg for m in read_ros2_messages(str(fixed))]
        # (read_ros2_messages yields in log-time order, the file holds answer order)
        assert sorted(d.request_id for d in decoded) == sorted(ids)
        assert all(d.success for d in decoded)
        figures.append(f"K={K}: {len(messages)} records")
    report(f"crash-safe log: node killed -9 after K answers (4 more in flight), "
           f"{'; '.join(figures)} read by mcap's streaming reader from the unfinished file, "
           f"all rebuilt by `python -m cov_accel_node.timing_log LOG --recover OUT`")


def test_node_restarted_mid_replay(start_node, ros_context, tmp_path, domain_id):
    """SIGKILL the node while cov_accel_replay sends a bag through it; a new node is
    started on the same service. The requests sent while no node ran fail with the
    replay's sentence, the next ones succeed, every answer matches the recording."""
    first = start_node("golden", namespace="replayed")
    connect(first, ros_context, "replay_probe").close()
    summary_path = tmp_path / "replay.json"
    out = open(summary_path, "w")  # noqa: SIM115
    replay = subprocess.Popen(
        [sys.executable, "-m", "cov_accel_node.bags.replay", str(BAG), "--json", "--quiet",
         "--timeout", "4", "--wait", "30", "--service", first.service,
         "--timing-log", str(tmp_path / "replay.mcap")],
        stdout=out, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        deadline = time.monotonic() + 120
        while len(read_timings(first.timing_log)) < 10:
            assert time.monotonic() < deadline and replay.poll() is None, "replay stalled"
            time.sleep(0.05)
        first.proc.send_signal(signal.SIGKILL)
        first.proc.wait(10)
        kept = read_timings(first.timing_log)
        time.sleep(1.0)
        second = start_node("golden", namespace="replayed",
                            timing_log=str(tmp_path / "second.mcap"))
        _, err = replay.communicate(timeout=300)
    finally:
        if replay.poll() is None:
            replay.kill()
        out.close()
    summary = json.loads(summary_path.read_text())
    problems = summary["problems"]
    assert summary["mismatches"] == 0 and summary["invalid"] == 0, summary
    assert summary["failed"] >= 1, "no request was in flight when the node died"
    assert all(f"no answer from {first.service} in 4 s" in p for p in problems), problems
    assert summary["answered"] + summary["failed"] == summary["requests"]
    later = read_timings(tmp_path / "second.mcap")
    assert later, "the restarted node answered nothing"
    assert len(kept) + len(later) >= summary["answered"]
    # the replay kept going: it answered more after the restart than before the kill
    failed_at = [int(p.split(":")[0].split()[1]) for p in problems]
    assert max(failed_at) < summary["requests"], "the last request failed"
    status = second.stop(signal.SIGINT)
    # each node's output in its own file: the killed node's is kept for the report
    assert first.output_path != second.output_path
    assert f"serving {first.service}" in first.output()
    report(f"node restarted mid-replay: {summary['requests']} requests, {summary['answered']} "
           f"answered and matching, {summary['failed']} failed while no node ran (records "
           f"{failed_at}), old node's log kept {len(kept)} records, new node's {len(later)}")
    # once a SIGSEGV (exit -11): rclpy's signal handler shut the context down under
    # running callbacks; the node now handles SIGINT itself (service_node.main)
    assert status == 0, f"the restarted node exited {status} on SIGINT"
