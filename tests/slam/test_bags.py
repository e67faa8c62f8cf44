"""The committed bags: rosbag2 layout, read by rosbags and by mcap (independent readers),
every recorded call complete and valid; replay refuses what it must not read.

The committed bags are recorded in the installed layout (tests/node/test_rosbag2_layout.py
checks their schema text and type hash); bags of older ``AccelTiming`` layouts still read."""

import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import BAGS, MAX_BAG_BYTES

from cov_accel_node.bags import bag_io
from cov_accel_node.bags.replay import main as replay_main
from fpga_sim import Coprocessor, block_augment, validate_request

EVENT_TOPIC = "/cov_accel/compute_covariance/_service_event"
EVENT_TYPE = "cov_accel_msgs/srv/ComputeCovariance_Event"


def test_there_are_a_short_and_a_growing_bag():
    names = [b.name for b in BAGS]
    assert any(n.startswith("slam_short_") for n in names), names
    assert any(n.startswith("slam_growing_") for n in names), names


@pytest.mark.parametrize("bag", BAGS, ids=lambda p: p.name)
def test_layout_and_metadata(bag: Path):
    size = sum(p.stat().st_size for p in bag.iterdir())
    assert size < MAX_BAG_BYTES
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    files = info["relative_file_paths"]
    assert files == [f"{bag.name}_0.mcap"] and (bag / files[0]).is_file()
    assert info["ros_distro"] == "jazzy"
    (topic,) = info["topics_with_message_count"]
    meta = topic["topic_metadata"]
    assert meta["name"] == EVENT_TOPIC and meta["type"] == EVENT_TYPE
    assert meta["serialization_format"] == "cdr"
    # the hash of the layout recorded, the same in metadata.yaml as in the MCAP channel
    # rosbag2 reads at play
    assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", meta["type_description_hash"])
    from mcap.reader import make_reader

    with open(bag / files[0], "rb") as stream:
        (channel,) = make_reader(stream).get_summary().channels.values()
    assert channel.metadata["topic_type_hash"] == meta["type_description_hash"]
    assert meta["offered_qos_profiles"][0]["reliability"] == "reliable"
    assert topic["message_count"] == info["message_count"] > 0


_TIMING_BLOCK = re.compile(r"(^MSG: cov_accel_msgs/AccelTiming\n)(.*?)(?=\n*(?:^={80}$|\Z))",
                           flags=re.MULTILINE | re.DOTALL)


def _event_definition(recorded_schema: str) -> str:
    """The installed _Event definition (ros2msg form) with the recorded AccelTiming."""
    recorded = _TIMING_BLOCK.search(recorded_schema).group(2)
    return _TIMING_BLOCK.sub(lambda m: m.group(1) + recorded,
                             bag_io.ros2msg_definition(EVENT_TYPE), count=1)


def test_event_definition_splices_the_recorded_accel_timing():
    installed = bag_io.ros2msg_definition(EVENT_TYPE)
    assert _event_definition(bag_io.rosbag2_definition(EVENT_TYPE)) == installed
    older = bag_io.rosbag2_definition(EVENT_TYPE).replace("uint8 dv_cols_skipped", "")
    assert "dv_cols_skipped" in installed and "dv_cols_skipped" not in _event_definition(older)


@pytest.mark.parametrize("bag", BAGS, ids=lambda p: p.name)
def test_read_with_rosbags(bag: Path):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    from rosbags.typesys.msg import normalize_msgtype

    store = get_typestore(Stores.EMPTY)
    kinds = {}
    with Reader(bag) as reader:
        (conn,) = reader.connections
        assert conn.topic == EVENT_TOPIC and conn.msgtype == EVENT_TYPE
        # rosbag2 stores the service (SRV: block) as the schema of the event topic, which
        # rosbags' parser does not read (ros2/rosbag2#2365): the types come from the
        # installed interface files instead, as the _Event message, with the AccelTiming
        # the bag recorded (its schema's block: an older layout lacks fields appended since)
        assert conn.msgdef.data.startswith("=" * 80 + "\nSRV: ")
        store.register(get_types_from_msg(_event_definition(conn.msgdef.data), conn.msgtype))
        msgtype = normalize_msgtype(conn.msgtype)  # rosbags: pkg/srv/msg/X
        for _, _, raw in reader.messages():
            event = store.deserialize_cdr(raw, msgtype)
            key = (bytes(event.info.client_gid), event.info.sequence_number)
            kinds.setdefault(key, []).append(int(event.info.event_type))
            if event.info.event_type == bag_io.REQUEST_RECEIVED:
                (req,) = event.request
                assert len(event.response) == 0
                assert req.p.size == req.state_dim ** 2
                assert req.dydxv.size == 78 * req.num_features
            elif event.info.event_type == bag_io.RESPONSE_SENT:
                (resp,) = event.response
                assert resp.success and resp.p.size == resp.state_dim ** 2
                assert resp.timing.backend in bag.name
    assert kinds and all(sorted(v) == [1, 2] for v in kinds.values()), \
        "every call has its request-received and response-sent event"


@pytest.mark.parametrize("bag", BAGS, ids=lambda p: p.name)
def test_read_with_mcap(bag: Path):
    from cov_accel_msgs.srv import ComputeCovariance
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    (path,) = bag.glob("*.mcap")
    with open(path, "rb") as stream:
        reader = make_reader(stream, validate_crcs=True)
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        (schema,) = summary.schemas.values()
        (channel,) = summary.channels.values()
        assert (schema.name, schema.encoding) == (EVENT_TYPE, "ros2msg")
        assert channel.topic == EVENT_TOPIC and channel.message_encoding == "cdr"
        assert schema.data.decode().startswith(
            "=" * 80 + "\nSRV: cov_accel_msgs/srv/ComputeCovariance\n")
        chunks = summary.chunk_indexes
        assert chunks and all(c.compression == "zstd" for c in chunks)
        # an older AccelTiming (fields appended since): rclpy decodes the response events
        # once those fields are appended as 'not recorded' (bag_io.installed_layout)
        missing = bag_io.check_schema(schema.name, schema.encoding, schema.data)
        count = 0
        for _, _, message in reader.iter_messages():
            data = bag_io.installed_layout(message.data, ComputeCovariance.Event, missing)
            event = deserialize_message(data, ComputeCovariance.Event)
            assert event.info.event_type in (1, 2)
            if event.info.event_type == 2 and missing:
                assert event.response[0].timing.dv_cols == 0  # not recorded
            count += 1
        assert count == summary.statistics.message_count


@pytest.mark.parametrize("bag", BAGS, ids=lambda p: p.name)
def test_recorded_calls_are_valid_and_golden(bag: Path):
    records, counts = bag_io.read_service_records(bag)
    assert counts["calls"] == counts["calls_with_response"] == len(records) > 0
    assert counts["calls_without_request"] == 0
    dims = []
    for record in records:
        req, resp = record.request, record.response
        job = validate_request(req.state_dim, req.p, req.num_features, req.dydxv, req.dydhd,
                               req.padd)
        dims.append((job.state_dim, job.num_features, job.output_dim))
        want = block_augment(job.P, job.dydxv, job.dydhd, job.padd)
        got = np.frombuffer(resp.p, dtype=np.float64).reshape(want.shape)
        assert np.array_equal(got.view(np.uint64), want.view(np.uint64))
    assert max(d[2] for d in dims) <= 613
    if bag.name.startswith("slam_growing_"):
        assert max(d[2] for d in dims) == 613 and max(d[1] for d in dims) == 64
        assert [d[2] for d in dims[:4]] == sorted(d[2] for d in dims[:4]), "the map grows"
    else:
        assert len(dims) >= 45


@pytest.mark.parametrize("bag", BAGS, ids=lambda p: p.name)
def test_replay_direct_matches(bag: Path, capsys):
    rc = replay_main([str(bag), "--direct", "--backend", "golden", "--timing-log", "none",
                      "--quiet", "--json"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert '"mismatches": 0' in out


def test_replay_rejects_a_file_that_is_not_mcap(tmp_path, capsys):
    bad = tmp_path / "notes.mcap"
    bad.write_bytes(b"SQLite format 3\x00" + b"\x00" * 100)
    assert replay_main([str(bad), "--direct", "--timing-log", "none"]) == 2
    assert "not an MCAP file" in capsys.readouterr().err


def test_replay_rejects_unknown_schemas(tmp_path, capsys):
    from mcap.writer import Writer

    path = tmp_path / "other.mcap"
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("std_msgs/msg/String", "ros2msg", b"string data\n")
        channel = writer.register_channel("/chatter", "cdr", schema)
        writer.add_message(channel, log_time=1, publish_time=1,
                           data=b"\x00\x01\x00\x00\x03\x00\x00\x00hi\x00")
        writer.finish()
    assert replay_main([str(path), "--direct", "--timing-log", "none"]) == 2
    assert "unknown schema 'std_msgs/msg/String'" in capsys.readouterr().err


def _write_event_channel(path, schema_text: str) -> None:
    """An MCAP file with one service-event channel of the given schema text, no messages."""
    from mcap.writer import Writer

    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema(EVENT_TYPE, "ros2msg", schema_text.encode())
        writer.register_channel(EVENT_TOPIC, "cdr", schema)
        writer.finish()


def test_replay_rejects_a_changed_layout(tmp_path, capsys):
    """A schema named like ours whose fields differ is refused, not mis-decoded."""
    text = bag_io.ros2msg_definition(EVENT_TYPE).replace("float64[] dydhd", "float32[] dydhd")
    path = tmp_path / "changed.mcap"
    _write_event_channel(path, text)
    assert replay_main([str(path), "--direct", "--timing-log", "none"]) == 2
    assert "differ from the installed cov_accel_msgs" in capsys.readouterr().err
    # the same in rosbag2's form (the service text under SRV:)
    text = bag_io.rosbag2_definition(EVENT_TYPE).replace("float64[] dydhd", "float32[] dydhd")
    assert "float32[] dydhd" in text
    path = tmp_path / "changed_srv.mcap"
    _write_event_channel(path, text)
    assert replay_main([str(path), "--direct", "--timing-log", "none"]) == 2
    assert "differ from the installed cov_accel_msgs" in capsys.readouterr().err


def test_replay_reads_plain_requests_and_a_corrupt_message_is_an_error(tmp_path, capsys):
    """Plain ComputeCovariance_Request messages are replayed and checked against
    block_augment; a message that does not decode is a clear error."""
    from mcap.writer import Writer
    from rclpy.serialization import serialize_message

    from cov_accel_node.slam.run import make_request

    rng = np.random.default_rng(5)
    a = rng.standard_normal((19, 19))
    P = a @ a.T
    P = (P + P.T) / 2
    dv = rng.standard_normal((3, 6, 13))
    dd = rng.standard_normal((3, 6, 3))
    request = make_request(P, dv, dd, np.eye(3))
    request_type = "cov_accel_msgs/srv/ComputeCovariance_Request"
    for name, payloads, rc, text in (
            ("plain", [serialize_message(request)] * 2, 0, '"mismatches": 0'),
            ("corrupt", [b"\x00\x01\x00\x00\xff\xff"], 2, "could not be decoded")):
        path = tmp_path / f"{name}.mcap"
        with open(path, "wb") as stream:
            writer = Writer(stream)
            writer.start(profile="ros2", library="test")
            schema = writer.register_schema(request_type, "ros2msg",
                                            bag_io.ros2msg_definition(request_type).encode())
            channel = writer.register_channel("/requests", "cdr", schema)
            for i, data in enumerate(payloads):
                writer.add_message(channel, log_time=i, publish_time=i, data=data)
            writer.finish()
        got = replay_main([str(path), "--direct", "--timing-log", "none", "--json", "--quiet"])
        captured = capsys.readouterr()
        assert got == rc, captured.out + captured.err
        assert text in captured.out + captured.err


def test_replay_timing_log_is_readable(tmp_path, capsys):
    from mcap.reader import make_reader

    log = tmp_path / "replay_timing.mcap"
    assert replay_main([str(BAGS[0]), "--direct", "--backend", "golden", "--limit", "3",
                        "--timing-log", str(log), "--quiet"]) == 0
    with open(log, "rb") as stream:
        reader = make_reader(stream)
        topics = [c.topic for _, c, _ in reader.iter_messages()]
    assert topics.count("/cov_accel/timing") == 3
    assert topics.count("/cov_accel_replay/round_trip") == 3
    assert "timing log:" in capsys.readouterr().out


@pytest.mark.parametrize("bag", BAGS, ids=lambda p: p.name)
def test_recorded_answers_are_what_the_rtl_computes(bag: Path):
    """Bags recorded with the golden backend hold exactly what the RTL engine returns
    (the Verilator model through the coprocessor client, without the node)."""
    records, _ = bag_io.read_service_records(bag)
    with Coprocessor(lanes=36, clock_hz=125e6) as cop:
        for record in records:
            req = record.request
            job = validate_request(req.state_dim, req.p, req.num_features, req.dydxv,
                                   req.dydhd, req.padd)
            got = cop.compute(job.P, job.dydxv, job.dydhd, job.padd).covariance
            want = np.frombuffer(record.response.p, dtype=np.float64).reshape(got.shape)
            assert np.array_equal(np.asarray(got).view(np.uint64), want.view(np.uint64))
