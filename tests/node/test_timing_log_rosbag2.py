"""The timing log as rosbag2 Jazzy writes an MCAP file: complete in its data section
(every schema and channel of the summary is there, with zero records too), the
``offered_qos_profiles`` and ``topic_type_hash`` channel metadata, the ``rosbag2``
metadata record, all readable by rosbag2's decoder (every field it reads)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest
import yaml
from cov_accel_msgs.msg import AccelTiming
from mcap.records import Channel, Schema
from mcap_check import (
    doctor_problems,
    metadata_records,
    qos_problems,
    read_sections,
    rosbag2_metadata_problems,
)
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from cov_accel_node.bags import rosbag2_yaml
from cov_accel_node.interfaces import type_hash
from cov_accel_node.timing_log import TIMING_TYPE, TimingLog, iter_records, read_timings


def _timing(i: int) -> AccelTiming:
    t = AccelTiming()
    t.header.stamp.sec, t.header.stamp.nanosec = 1_700_000_000 + i, 5
    t.request_id, t.backend, t.success = i, "golden", True
    return t


def _serialized_metadata(path) -> dict:
    (record,) = [r for r in metadata_records(path) if r.name == "rosbag2"]
    text = record.metadata["serialized_metadata"]
    assert rosbag2_metadata_problems(text) == []
    return yaml.safe_load(text)


@pytest.mark.parametrize("count", [0, 1, 5])
def test_log_is_doctor_clean(tmp_path, count):
    path = tmp_path / f"log{count}.mcap"
    with TimingLog(path) as log:
        for i in range(1, count + 1):
            log.write(_timing(i))
    assert doctor_problems(path) == []
    data, summary = read_sections(path)
    # the schema and the channel precede every chunk: in the data section even at zero
    kinds = [type(r).__name__ for r in data]
    assert kinds[:3] == ["Header", "Schema", "Channel"], kinds
    assert [r.name for r in summary if isinstance(r, Schema)] == [TIMING_TYPE]
    meta = _serialized_metadata(path)
    assert meta["message_count"] == count
    assert meta["relative_file_paths"] == [path.name]
    assert meta["files"][0]["message_count"] == count
    assert meta["ros_distro"] == "jazzy" and meta["storage_identifier"] == "mcap"
    (topic,) = meta["topics_with_message_count"]
    assert topic["message_count"] == count
    assert topic["topic_metadata"]["name"] == "/cov_accel/timing"
    assert topic["topic_metadata"]["type"] == TIMING_TYPE
    assert topic["topic_metadata"]["type_description_hash"] == type_hash(TIMING_TYPE)
    stamps = [1_700_000_000_000_000_005 + i * 1_000_000_000 for i in range(1, count + 1)]
    if count:
        assert meta["starting_time"]["nanoseconds_since_epoch"] == stamps[0]
        assert meta["duration"]["nanoseconds"] == stamps[-1] - stamps[0]
    else:  # rosbag2 leaves the starting time at the largest time point
        assert meta["starting_time"]["nanoseconds_since_epoch"] == (1 << 63) - 1
        assert meta["duration"]["nanoseconds"] == 0
    assert [t.request_id for t in read_timings(path)] == list(range(1, count + 1))


def test_idle_log_opens_in_readers(tmp_path):
    path = tmp_path / "idle.mcap"
    TimingLog(path).close()
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary.statistics.message_count == 0 and len(summary.channels) == 1
    with Reader(path) as reader:
        (conn,) = reader.connections
        assert conn.topic == "/cov_accel/timing" and conn.msgtype == TIMING_TYPE
        assert reader.message_count == 0


def test_channel_metadata_is_rosbag2s(tmp_path):
    path = tmp_path / "extra.mcap"
    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=3,
                     reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    with TimingLog(path, extra_topics={"/rt": "std_msgs/msg/Float64"},
                   qos={"/rt": qos}) as log:
        log.write(_timing(1))
    assert doctor_problems(path) == []
    data, _ = read_sections(path)
    channels = {r.topic: r for r in data if isinstance(r, Channel)}
    assert set(channels) == {"/cov_accel/timing", "/rt"}
    for topic, type_name in (("/cov_accel/timing", TIMING_TYPE),
                             ("/rt", "std_msgs/msg/Float64")):
        meta = channels[topic].metadata
        assert set(meta) == {"offered_qos_profiles", "topic_type_hash"}
        assert meta["topic_type_hash"] == type_hash(type_name)
        assert meta["topic_type_hash"].startswith("RIHS01_")
        assert qos_problems(meta["offered_qos_profiles"]) == []
    (timing_qos,) = yaml.safe_load(channels["/cov_accel/timing"].metadata[
        "offered_qos_profiles"])
    assert timing_qos == {  # the node's timing publisher
        "history": "keep_last", "depth": 100, "reliability": "reliable",
        "durability": "volatile", "deadline": {"sec": 0, "nsec": 0},
        "lifespan": {"sec": 0, "nsec": 0}, "liveliness": "system_default",
        "liveliness_lease_duration": {"sec": 0, "nsec": 0},
        "avoid_ros_namespace_conventions": False}
    (rt_qos,) = yaml.safe_load(channels["/rt"].metadata["offered_qos_profiles"])
    assert (rt_qos["history"], rt_qos["depth"], rt_qos["reliability"],
            rt_qos["durability"]) == ("keep_all", 3, "best_effort", "transient_local")
    meta = _serialized_metadata(path)
    assert [t["message_count"] for t in meta["topics_with_message_count"]] == [1, 0]
    assert meta["topics_with_message_count"][1]["topic_metadata"][
        "offered_qos_profiles"] == [rt_qos]


def test_yaml_is_yaml_cpp_block_style():
    """The text rosbag2 (yaml-cpp's Dump) writes: block style, two-space indentation,
    sequences indented under their key, empty collections in flow style, empty strings
    quoted."""
    text = rosbag2_yaml.dump({"a": 1, "b": {"c": "x/y"}, "d": [{"e": "", "f": False}],
                              "g": {}, "h": [], "i": ["1.5", "true"]})
    assert text == ('a: 1\nb:\n  c: x/y\nd:\n  - e: ""\n    f: false\ng: {}\nh: []\n'
                    'i:\n  - "1.5"\n  - "true"')
    assert rosbag2_yaml.dump([]) == "[]"


def test_crash_with_zero_records_keeps_schema_and_channel(tmp_path):
    """Killed before any record: the unfinished file still names its schema and
    channel (what `mcap recover` needs to rebuild an empty log with its topic)."""
    path = tmp_path / "crash0.mcap"
    script = textwrap.dedent(f"""
        import os
        from cov_accel_node.timing_log import TimingLog
        TimingLog({str(path)!r})
        os._exit(0)
    """)
    subprocess.run([sys.executable, "-c", script], check=True, timeout=60)
    assert list(iter_records(path)) == []
    from mcap.stream_reader import StreamReader

    with open(path, "rb") as f:
        records = []
        try:
            for record in StreamReader(f, skip_magic=False).records:
                records.append(record)
        except Exception:  # the file ends without a footer
            pass
    assert [type(r).__name__ for r in records] == ["Header", "Schema", "Channel"]
