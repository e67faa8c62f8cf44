"""End to end through the node: the SLAM client (answers bit-identical to block_augment
and within 1e-12 of the client's own J P J'), replay of every committed bag with zero
mismatches, and the bag maker remaking a bag with the same requests."""

import numpy as np
import pytest
from conftest import BAGS, json_of, run_module

from cov_accel_node.bags import bag_io

SHORT_RUN = ["--frames", "12", "--features", "6", "--first-features", "12", "--max-state",
             "157", "--rate", "0", "--json", "--node", "connect", "--timeout", "60",
             "--png", "none"]


def _check_slam(stats: dict, backend: str) -> None:
    assert stats["ok"], stats
    assert stats["backends"] == [backend]
    assert stats["requests"] == 12 and stats["failed"] == 0
    assert stats["golden_compared"] == stats["requests"]
    assert stats["golden_mismatches"] == 0, "answers must equal block_augment bit for bit"
    assert stats["max_abs_error"] <= 1e-12, "within 1e-12 of the client's own J P J'"
    assert stats["max_state_dim"] == 157 and stats["features_deleted"] > 0


def test_slam_through_the_golden_node(golden_node):
    proc = run_module("cov_accel_node.slam.demo", *SHORT_RUN, domain=golden_node.domain)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    _check_slam(json_of(proc), "golden")


def test_slam_through_the_rtl_node(rtl_node):
    proc = run_module("cov_accel_node.slam.demo", *SHORT_RUN, domain=rtl_node.domain,
                      timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    stats = json_of(proc)
    _check_slam(stats, "rtl")
    assert stats["compute_cycles"] > 0


def test_map_published_and_recorded_through_the_golden_node(golden_node, tmp_path):
    """``--record`` against a node: the node's real service events (two per call, its
    client gid), the map and pose per frame; the map also arrives live on
    /cov_accel_slam/map in another process."""
    import threading

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from visualization_msgs.msg import MarkerArray

    from cov_accel_node.slam import markers
    from cov_accel_node.slam.map_output import DIRECT_GID, EVENT_TOPIC, TIMING_TOPIC

    context = Context()
    rclpy.init(context=context, domain_id=golden_node.domain)
    live = []
    try:
        listener = rclpy.create_node("map_listener", context=context)
        listener.create_subscription(MarkerArray, markers.MAP_TOPIC,
                                     lambda m: live.append(len(m.markers)), 10)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(listener)
        done = threading.Event()
        spinner = threading.Thread(target=lambda: [executor.spin_once(0.1)
                                                   for _ in iter(done.is_set, True)])
        spinner.start()
        bag, png = tmp_path / "bag", tmp_path / "map.png"
        run = [a for a in SHORT_RUN if a not in ("--png", "none")]
        proc = run_module("cov_accel_node.slam.demo", *run, "--record", bag, "--png", png,
                          domain=golden_node.domain)
        done.set()
        spinner.join()
        executor.shutdown()
    finally:
        rclpy.try_shutdown(context=context)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    stats = json_of(proc)
    _check_slam(stats, "golden")
    assert png.is_file() and stats["service_events_recorded"] == 2 * stats["requests"]
    counts, gids = {}, set()
    from cov_accel_msgs.srv import ComputeCovariance
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    with open(bag / "bag_0.mcap", "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == EVENT_TOPIC:
                event = deserialize_message(message.data, ComputeCovariance.Event)
                gids.add(bytes(event.info.client_gid))
    assert counts == {markers.MAP_TOPIC: 12, markers.POSE_TOPIC: 12,
                      EVENT_TOPIC: 24, TIMING_TOPIC: 12}
    assert len(gids) == 1 and DIRECT_GID not in gids  # the demo's client, seen by the node
    assert live and max(live) > 3, "no map arrived on /cov_accel_slam/map"


@pytest.mark.parametrize("bag", BAGS, ids=lambda p: p.name)
def test_replay_bag_through_the_golden_node(golden_node, bag, tmp_path):
    log = tmp_path / "replay.mcap"
    proc = run_module("cov_accel_node.bags.replay", bag, "--json", "--quiet", "--wait", "60",
                      "--timing-log", log, domain=golden_node.domain)
    summary = json_of(proc)
    assert proc.returncode == 0, summary["problems"]
    records, _ = bag_io.read_service_records(bag)
    assert summary["requests"] == summary["answered"] == len(records)
    assert summary["mismatches"] == 0 and summary["failed"] == 0
    assert summary["compared_bitwise"] == len(records)
    assert summary["dv_cols"] == {"0x1fff": len(records)}  # golden runs all 13 columns
    assert summary["requests_with_skipped_columns"] == 0
    assert log.is_file()


@pytest.mark.parametrize("bag", BAGS, ids=lambda p: p.name)
def test_replay_bag_through_the_rtl_node(rtl_node, bag):
    proc = run_module("cov_accel_node.bags.replay", bag, "--json", "--quiet", "--wait", "60",
                      "--timing-log", "none", domain=rtl_node.domain, timeout=900)
    summary = json_of(proc)
    assert proc.returncode == 0, summary["problems"]
    assert summary["mismatches"] == 0 and summary["compared_bitwise"] == summary["requests"]
    # the SLAM requests carry Civera's Jacobians: the rtl node skips the 6 zero columns
    assert summary["dv_cols"] == {"0x007f": summary["answered"]}
    assert summary["requests_with_skipped_columns"] == summary["answered"] > 0


def test_make_bags_remakes_the_growing_bag(tmp_path):
    """The committed bag can be remade: same calls, same requests."""
    (committed,) = [b for b in BAGS if b.name.startswith("slam_growing_")]
    backend = committed.name.rsplit("_", 1)[1]
    proc = run_module("cov_accel_node.bags.make_bags", "--backend", backend, "--only", "growing",
                      "--out", tmp_path, "--domain", 37, domain=37, timeout=900)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    fresh = tmp_path / committed.name
    old, _ = bag_io.read_service_records(committed)
    new, _ = bag_io.read_service_records(fresh)
    assert len(old) == len(new)
    for a, b in zip(old, new, strict=True):
        assert (a.request.state_dim, a.request.num_features) == (
            b.request.state_dim, b.request.num_features)
        pa, pb = np.frombuffer(a.request.p), np.frombuffer(b.request.p)
        assert np.max(np.abs(pa - pb)) <= 1e-9 * np.max(np.abs(pa))
        assert np.array_equal(np.frombuffer(a.request.dydxv), np.frombuffer(b.request.dydxv)) \
            or np.allclose(np.frombuffer(a.request.dydxv), np.frombuffer(b.request.dydxv),
                           rtol=1e-9, atol=1e-12)
