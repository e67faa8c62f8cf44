"""Make the committed bags: start the node, run the SLAM client, record the service events.

    cov_accel_make_bags                 # both bags into bags/, rtl backend if it imports
    cov_accel_make_bags --backend golden --only short --out /tmp/bags

For each bag this starts ``cov_accel_node`` (``introspection:=contents``) in its own
ROS domain on loopback, subscribes to ``/cov_accel/compute_covariance/_service_event``
with a raw (serialized) subscription, runs ``slam.run.run_slam`` against the service and
writes every event it receives, unchanged, into a rosbag2 bag (format version 9, MCAP
storage with zstd chunk compression, ``metadata.yaml``), as ``ros2 bag record --services
/cov_accel/compute_covariance`` would. The QoS stored in the metadata is the one the
node's event publisher offers (read from the ROS graph). It checks that it got both
events (request received, response sent) of every call before it keeps a bag.

The folder name says which backend answered: ``bags/slam_short_rtl``, ...
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from dataclasses import asdict
from pathlib import Path

from cov_accel_node.backends import rtl_available
from cov_accel_node.bags.bag_io import EVENT_TOPIC, EVENT_TYPE, ServiceBagWriter
from cov_accel_node.client import CovAccelClient
from cov_accel_node.node_process import NodeProcess, connect
from cov_accel_node.slam.ekf import SlamConfig
from cov_accel_node.slam.run import run_slam

# name -> (SLAM configuration, what it is)
SEQUENCES = {
    "short": (SlamConfig(frames=50, features_per_frame=2, first_frame_features=6,
                         max_state=97, update_features=8, seed=1),
              "about 50 frames, 2 new features per frame, map bounded at N = 97 (14 features)"),
    "growing": (SlamConfig(frames=10, features_per_frame=64,
                           schedule=(8, 16, 24, 32, 40, 48, 56, 64), max_state=613,
                           update_features=12, seed=2),
                "10 frames with n = 8, 16, .. 64, 64, 64 new features: the map grows to the "
                "limit N = 613 and stays there (old features deleted), n reaches 64"),
}
DEFAULT_DOMAIN = 47

# Fast DDS defaults for the processes this tool starts (the node and itself). The node
# offers its service events with the system-default QoS, which Fast DDS turns into
# KEEP_LAST 1: a request event of a large job that is still being repaired when the
# response event follows is dropped, and a lost fragment waits for the next heartbeat
# (3 s by default). A deeper default history and a 50 ms heartbeat make the recording
# complete and quick. Only entities whose ROS QoS leaves these to the DDS default are
# affected; the QoS stored in metadata.yaml is the one read from the graph.
FASTDDS_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="cov_accel_make_bags_writer" is_default_profile="true">
    <topic>
      <historyQos>
        <kind>KEEP_LAST</kind>
        <depth>100</depth>
      </historyQos>
    </topic>
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
"""


def record_sequence(name: str, config: SlamConfig, backend: str, out_dir: Path,
                    force: bool = False, log=print) -> dict:
    """Record one sequence into ``out_dir/slam_<name>_<backend>``; returns a report."""
    import rclpy
    from cov_accel_msgs.srv import ComputeCovariance
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    bag_path = out_dir / f"slam_{name}_{backend}"
    if bag_path.exists():
        if not force:
            raise FileExistsError(f"{bag_path} exists; use --force to remake it")
        shutil.rmtree(bag_path)
    out_dir.mkdir(parents=True, exist_ok=True)

    node = NodeProcess(backend)
    log(f"[{name}] starting cov_accel_node (backend {backend}), log {node.log_path}")
    node.start()
    writer = None
    report = {}
    rclpy.init()
    caller = None
    try:
        caller = CovAccelClient(f"cov_accel_make_bags_{name}")
        connect(caller, node, 900.0)
        received = {"events": 0}

        def on_event(data: bytes) -> None:
            writer.write(EVENT_TOPIC, time.time_ns(), data)
            received["events"] += 1

        deadline = time.monotonic() + 30.0
        while not caller.node.get_publishers_info_by_topic(EVENT_TOPIC):
            if time.monotonic() > deadline:
                raise RuntimeError(f"nobody publishes {EVENT_TOPIC}: is introspection on?")
            caller.spin_once(0.1)
        offered = [info.qos_profile
                   for info in caller.node.get_publishers_info_by_topic(EVENT_TOPIC)]
        writer = ServiceBagWriter(bag_path)
        writer.add_topic(EVENT_TOPIC, EVENT_TYPE, offered)
        writer.set_custom_data("cov_accel.backend", backend)
        writer.set_custom_data("cov_accel.sequence", name)
        slam_cfg = {k: v for k, v in asdict(config).items() if k != "camera"}
        writer.set_custom_data("cov_accel.slam_config", json.dumps(slam_cfg, sort_keys=True))
        writer.set_custom_data("cov_accel.command", f"cov_accel_make_bags --backend {backend} "
                                                    f"--only {name}")
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.RELIABLE)
        caller.node.create_subscription(ComputeCovariance.Event, EVENT_TOPIC, on_event, qos,
                                        raw=True)
        # let discovery match the subscription with the publisher before the first call
        settle = time.monotonic() + 2.0
        while time.monotonic() < settle:
            caller.spin_once(0.1)

        def progress(text):
            log(f"[{name}] {text}")

        stats = run_slam(config, caller, rate_hz=0.0, check_golden=True, progress=progress)
        expected = 2 * stats["requests"]
        deadline = time.monotonic() + 30.0
        while received["events"] < expected and time.monotonic() < deadline:
            caller.spin_once(0.1)
        report = {"bag": str(bag_path), "requests": stats["requests"],
                  "events": received["events"], "expected_events": expected,
                  "max_state_dim": stats["max_state_dim"],
                  "max_new_features": stats["max_new_features"],
                  "max_rel_error": stats["max_rel_error"],
                  "golden_mismatches": stats["golden_mismatches"], "slam_ok": stats["ok"]}
        if not stats["ok"]:
            raise RuntimeError(f"the SLAM run failed: {stats['failures']}")
        if received["events"] != expected:
            raise RuntimeError(f"recorded {received['events']} service events, expected "
                               f"{expected} (2 per call)")
    except BaseException:
        if writer is not None:
            writer.close()
            writer = None
        shutil.rmtree(bag_path, ignore_errors=True)  # never leave half a bag behind
        raise
    finally:
        if writer is not None:
            writer.close()
        if caller is not None:
            caller.close()
        rclpy.try_shutdown()
        code = node.stop()
        log(f"[{name}] node stopped ({code})")
    size = sum(p.stat().st_size for p in bag_path.iterdir())
    report["bytes"] = size
    log(f"[{name}] wrote {bag_path} ({size / 1e6:.2f} MB, {report['events']} events)")
    return report


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="cov_accel_make_bags", description=__doc__.split(
        "\n\n")[0])
    parser.add_argument("--out", default="bags", help="output folder (default bags/)")
    parser.add_argument("--backend", choices=("auto", "rtl", "golden", "conventional"),
                        default="auto",
                        help="node backend; auto: rtl when fpga_sim.Coprocessor imports, "
                             "else golden (default)")
    parser.add_argument("--only", choices=sorted(SEQUENCES), action="append",
                        help="make only this bag (repeatable)")
    parser.add_argument("--force", action="store_true", help="replace existing bags")
    parser.add_argument("--domain", type=int, default=None,
                        help=f"ROS_DOMAIN_ID to use (default {DEFAULT_DOMAIN})")
    args = parser.parse_args(argv)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if "FASTRTPS_DEFAULT_PROFILES_FILE" not in os.environ:
        import tempfile

        profile = Path(tempfile.mkdtemp(prefix="cov_accel_make_bags_")) / "fastdds.xml"
        profile.write_text(FASTDDS_PROFILE)
        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile)
    os.environ["ROS_DOMAIN_ID"] = str(args.domain if args.domain is not None
                                      else DEFAULT_DOMAIN)
    backend = ("rtl" if rtl_available() else "golden") if args.backend == "auto" else args.backend
    reports = []
    for name in args.only or list(SEQUENCES):
        config, _ = SEQUENCES[name]
        try:
            reports.append(record_sequence(name, config, backend, Path(args.out), args.force))
        except Exception as exc:
            print(f"cov_accel_make_bags: {name}: {exc}", file=sys.stderr)
            return 1
    print(json.dumps(reports, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
