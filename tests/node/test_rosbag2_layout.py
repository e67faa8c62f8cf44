"""Bags and logs as rosbag2 Jazzy writes them: the schema text of every channel equals
what rosbag2's LocalMessageDefinitionSource builds from the installed interface files
(a transcription of its algorithm here, run on those files), the channel metadata and
the metadata record / metadata.yaml hold every field rosbag2's YAML decoder reads, in
its key order, the storage file is ``<bag>_0.mcap``; old-layout bags still replay.

A bag recorded before fields were appended to ``AccelTiming`` (the committed bags/ were
recorded before ``dv_cols``) is checked against the same transcription run on the
installed files with ``AccelTiming.msg`` cut back to the fields the bag has, and its type
hash against RIHS01 (a transcription of rosidl_generator_type_description's hash) of the
installed type description cut back the same way: both derived from the installed
interfaces, neither from a committed copy."""

from __future__ import annotations

import copy
import hashlib
import json
import os
import re
import sys
from pathlib import Path

import pytest
import yaml
from mcap.records import Channel, Schema
from mcap_check import doctor_problems, qos_problems, read_sections, rosbag2_metadata_problems

from cov_accel_node.bags import bag_io
from cov_accel_node.interfaces import rosbag2_definition, type_hash

OLD_LAYOUT = Path(__file__).parent / "fixtures" / "old_layout_short"
BAGS = sorted(p for p in (Path(__file__).parents[2] / "bags").iterdir() if p.is_dir())
EVENT_TYPE = "cov_accel_msgs/srv/ComputeCovariance_Event"
TIMING_TYPE = "cov_accel_msgs/msg/AccelTiming"
KEY_ORDER = ["version", "storage_identifier", "duration", "starting_time", "message_count",
             "topics_with_message_count", "compression_format", "compression_mode",
             "relative_file_paths", "files", "custom_data", "ros_distro"]


# -- a transcription of rosbag2 Jazzy's local_message_definition_source.cpp --------------
# (get_full_text, append_recursive, parse_msg_dependencies, delimiter), with the installed
# share directories standing in for ament_index_cpp::get_package_share_directory

def _share_directory(package: str) -> Path:
    prefixes = os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) + [sys.prefix]
    for prefix in prefixes:
        if prefix and (Path(prefix) / "share" / package).is_dir():
            return Path(prefix) / "share" / package
    raise LookupError(package)


class Rosbag2DefinitionSource:
    FIELD_TYPE = r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+"
    TYPENAME = r"^([a-zA-Z0-9_]+)/(?:msg/|srv/)?([a-zA-Z0-9_]+)$"
    PRIMITIVE_TYPES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8",
                       "int16", "uint16", "int32", "uint32", "int64", "uint64", "string"}

    def __init__(self, files=None):
        self.specs = {}
        self.files = files or {}  # (package, name) -> the text of an older version of a file

    @classmethod
    def parse_msg_dependencies(cls, text, package_context):
        dependencies = set()
        for match in re.finditer(cls.FIELD_TYPE, text):
            t = match.group(1)
            if t in cls.PRIMITIVE_TYPES:
                continue
            dependencies.add(t if "/" in t else package_context + "/" + t)
        return dependencies

    @staticmethod
    def delimiter(fmt, topic_type):
        return "=" * 80 + "\n" + {"msg": "MSG: ", "srv": "SRV: "}[fmt] + topic_type + "\n"

    def load_message_spec(self, topic_type, fmt):
        key = (topic_type, fmt)
        if key not in self.specs:
            m = re.match(self.TYPENAME, topic_type)
            package, name = m.group(1), m.group(2)
            if (package, name) in self.files:
                text = self.files[(package, name)]
            else:
                path = _share_directory(package) / fmt / f"{name}.{fmt}"
                with open(path, encoding="utf-8", newline="") as f:
                    text = f.read()
            self.specs[key] = (sorted(self.parse_msg_dependencies(text, package)), text)
        return self.specs[key]

    def get_full_text(self, root_type):
        seen_deps = set()

        def append_recursive(topic_type, fmt):
            deps, text = self.load_message_spec(topic_type, fmt)
            result = text
            for dep in deps:
                if (dep, fmt) not in seen_deps:
                    seen_deps.add((dep, fmt))
                    result += "\n" + self.delimiter(fmt, dep) + append_recursive(dep, fmt)
            return result

        if "/srv/" not in root_type:
            return append_recursive(root_type, "msg")
        seen_deps.add((root_type, "srv"))
        result = self.delimiter("srv", root_type)
        deps, text = self.load_message_spec(root_type, "srv")
        result += text
        for dep in deps:
            if (dep, "msg") not in seen_deps:
                seen_deps.add((dep, "msg"))
                result += "\n" + self.delimiter("msg", dep) + append_recursive(dep, "msg")
        return result


def rosbag2_schema(topic_type: str, timing_upto: str | None = None) -> str:
    """SequentialWriter::create_topic: a service-event topic's definition is the service's.
    ``timing_upto``: with AccelTiming as it was when that field was its last."""
    if topic_type.endswith("_Event") and "/srv/" in topic_type:
        topic_type = topic_type[: -len("_Event")]
    files = {}
    if timing_upto is not None:
        files[("cov_accel_msgs", "AccelTiming")] = older_accel_timing_msg(timing_upto)
    return Rosbag2DefinitionSource(files).get_full_text(topic_type)


# -- older layouts of AccelTiming, derived from the installed files ----------------------

def _field_name(line: str) -> str | None:
    words = line.split("#", 1)[0].split()
    return words[1] if len(words) >= 2 and "=" not in line.split("#", 1)[0] else None


def older_accel_timing_msg(last_field: str) -> str:
    """The installed AccelTiming.msg as it was when ``last_field`` was its last field: the
    lines of the fields appended since (declarations and their comment lines) cut off."""
    path = _share_directory("cov_accel_msgs") / "msg" / "AccelTiming.msg"
    with open(path, encoding="utf-8", newline="") as f:
        lines = f.read().splitlines(keepends=True)
    names = [_field_name(line) for line in lines]
    start = names.index(last_field) + 1
    end = next((i for i in range(start, len(lines)) if names[i] is not None), len(lines))
    return "".join(lines[:end])


def recorded_timing_fields(schema_text: str) -> list[str]:
    """The AccelTiming field names of a recorded rosbag2 schema text."""
    match = re.search(r"^MSG: cov_accel_msgs/AccelTiming\n(.*?)(?=^={80}$|\Z)", schema_text,
                      flags=re.MULTILINE | re.DOTALL)
    assert match, "the schema holds no AccelTiming"
    return [n for n in map(_field_name, match.group(1).splitlines()) if n is not None]


def rihs01(type_name: str, timing_upto: str | None = None) -> str:
    """The RIHS01 hash of an installed type (rosidl_generator_type_description's
    calculate_type_hash: sha256 of the JSON of its type description and of every type it
    refers to, sorted by name, default values dropped, separators ', ' and ': '), with
    AccelTiming's fields cut after ``timing_upto`` when given."""
    package, kind, name = type_name.split("/")
    base = re.sub(r"_(Request|Response|Event)$", "", name) if kind == "srv" else name
    data = json.loads((_share_directory(package) / kind / f"{base}.json").read_text())
    msg = data["type_description_msg"]
    descriptions = {d["type_name"]: copy.deepcopy(d)
                    for d in [msg["type_description"], *msg["referenced_type_descriptions"]]}
    if timing_upto is not None:
        fields = descriptions[TIMING_TYPE]["fields"]
        names = [f["name"] for f in fields]
        descriptions[TIMING_TYPE]["fields"] = fields[: names.index(timing_upto) + 1]
    referenced: set[str] = set()

    def visit(t: str) -> None:
        for field in descriptions[t]["fields"]:
            nested = field["type"]["nested_type_name"]
            if nested and nested not in referenced:
                referenced.add(nested)
                visit(nested)

    visit(type_name)
    hashable = {"type_description": descriptions[type_name],
                "referenced_type_descriptions": [descriptions[t] for t in sorted(referenced)]}
    for description in [hashable["type_description"], *hashable["referenced_type_descriptions"]]:
        for field in description["fields"]:
            del field["default_value"]
    text = json.dumps(hashable, skipkeys=False, ensure_ascii=True, check_circular=True,
                      allow_nan=False, indent=None, separators=(", ", ": "), sort_keys=False)
    return "RIHS01_" + hashlib.sha256(text.encode("utf-8")).hexdigest()


@pytest.mark.parametrize("type_name", [EVENT_TYPE, TIMING_TYPE,
                                       "cov_accel_msgs/srv/ComputeCovariance_Response"])
def test_rihs01_transcription_gives_the_installed_hashes(type_name):
    assert rihs01(type_name) == type_hash(type_name)


def test_older_accel_timing_is_a_prefix_of_the_installed_one():
    installed = (_share_directory("cov_accel_msgs") / "msg" / "AccelTiming.msg").read_text()
    fields = [n for n in map(_field_name, installed.splitlines()) if n is not None]
    assert fields[-2:] == ["dv_cols", "dv_cols_skipped"]
    assert older_accel_timing_msg(fields[-1]) == installed
    before = older_accel_timing_msg("device_time_s")
    assert installed.startswith(before) and before.endswith("(serial: transfers not overlapped)\n")
    assert [n for n in map(_field_name, before.splitlines()) if n] == fields[:-2]
    assert rihs01(EVENT_TYPE, "device_time_s") != type_hash(EVENT_TYPE)


@pytest.mark.parametrize("type_name", [EVENT_TYPE, "cov_accel_msgs/msg/AccelTiming",
                                       "std_msgs/msg/Float64", "std_msgs/msg/Header"])
def test_schema_text_is_rosbag2s(type_name):
    assert rosbag2_definition(type_name) == rosbag2_schema(type_name)


def test_service_schema_shape():
    text = rosbag2_definition(EVENT_TYPE)
    assert text.startswith("=" * 80 + "\nSRV: cov_accel_msgs/srv/ComputeCovariance\n")
    srv = (_share_directory("cov_accel_msgs") / "srv" / "ComputeCovariance.srv").read_text()
    assert srv in text
    headers = re.findall(r"^(MSG|SRV): (\S+)$", text, flags=re.MULTILINE)
    assert headers == [("SRV", "cov_accel_msgs/srv/ComputeCovariance"),
                       ("MSG", "cov_accel_msgs/AccelTiming"), ("MSG", "std_msgs/Header"),
                       ("MSG", "builtin_interfaces/Time")]
    # every delimiter after the first is preceded by a blank line
    assert text.count("\n\n" + "=" * 80 + "\nMSG: ") == 3


def _check_mcap(path: Path, topics: dict[str, str], older: bool = False) -> dict[str, str]:
    """Checks an MCAP file of ours; returns topic -> the type hash it records. ``older``:
    the file may hold an AccelTiming of an older layout (fields appended since missing),
    compared with the installed files cut back to its fields."""
    assert doctor_problems(path) == []
    data, _ = read_sections(path)
    schemas = {r.id: r for r in data if isinstance(r, Schema)}
    channels = {r.topic: r for r in data if isinstance(r, Channel)}
    assert set(channels) == set(topics)
    hashes = {}
    for topic, type_name in topics.items():
        schema = schemas[channels[topic].schema_id]
        assert (schema.name, schema.encoding) == (type_name, "ros2msg")
        text = schema.data.decode()
        upto = None
        if older and "MSG: cov_accel_msgs/AccelTiming\n" in text:
            upto = recorded_timing_fields(text)[-1]
        assert text == rosbag2_schema(type_name, upto)
        meta = channels[topic].metadata
        assert list(meta) == ["offered_qos_profiles", "topic_type_hash"]
        assert meta["topic_type_hash"] == (type_hash(type_name) if upto is None
                                           else rihs01(type_name, upto))
        assert qos_problems(meta["offered_qos_profiles"]) == []
        hashes[topic] = meta["topic_type_hash"]
    return hashes


@pytest.mark.parametrize("bag", BAGS, ids=lambda p: p.name)
def test_committed_bag_is_rosbag2s(bag: Path):
    text = (bag / "metadata.yaml").read_text()
    root = yaml.safe_load(text)
    assert list(root) == ["rosbag2_bagfile_information"]
    info = root["rosbag2_bagfile_information"]
    assert list(info) == KEY_ORDER
    inner = yaml.safe_dump(info)  # the decoder reads the same node
    assert rosbag2_metadata_problems(inner) == []
    assert info["ros_distro"] == "jazzy"
    assert info["relative_file_paths"] == [f"{bag.name}_0.mcap"]
    assert info["files"][0]["path"] == f"{bag.name}_0.mcap"
    assert info["files"][0]["message_count"] == info["message_count"]
    (topic,) = info["topics_with_message_count"]
    assert list(topic) == ["topic_metadata", "message_count"]
    assert list(topic["topic_metadata"]) == ["name", "type", "serialization_format",
                                             "offered_qos_profiles", "type_description_hash"]
    # recorded in the installed layout (schema text and type hash), so `ros2 bag play`
    # decodes them: remake them with cov_accel_make_bags when an interface changes (older
    # layouts still read: test_old_layout_still_reads, test_written_bag_round_trip)
    hashes = _check_mcap(bag / f"{bag.name}_0.mcap", {bag_io.EVENT_TOPIC: EVENT_TYPE})
    assert topic["topic_metadata"]["type_description_hash"] == hashes[bag_io.EVENT_TOPIC]
    (record,) = [r for r in read_sections(bag / f"{bag.name}_0.mcap")[0]
                 if type(r).__name__ == "Metadata" and r.name == "rosbag2"]
    assert yaml.safe_load(record.metadata["serialized_metadata"]) == info


def test_written_bag_round_trip(tmp_path):
    from cov_accel_msgs.srv import ComputeCovariance
    from rclpy.qos import QoSProfile

    layouts = {}
    src = [(topic, type_name, stamp, bag_io.installed_layout(data, ComputeCovariance.Event,
                                                             layouts[topic]))
           for topic, type_name, stamp, data in bag_io.iter_messages(OLD_LAYOUT, layouts)]
    assert layouts[bag_io.EVENT_TOPIC], "the fixture has the older AccelTiming"
    bag = tmp_path / "copy"
    writer = bag_io.ServiceBagWriter(bag)
    writer.add_topic(bag_io.EVENT_TOPIC, EVENT_TYPE, [QoSProfile(depth=100)])
    writer.set_custom_data("k", "v: {x}")
    for topic, _, stamp, data in src:
        writer.write(topic, stamp, data)
    writer.close()
    assert writer.mcap_files() == [bag / "copy_0.mcap"]
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert list(info) == KEY_ORDER and info["custom_data"] == {"k": "v: {x}"}
    assert info["message_count"] == len(src) == 4
    assert info["starting_time"]["nanoseconds_since_epoch"] == src[0][2]
    assert info["duration"]["nanoseconds"] == src[-1][2] - src[0][2]
    _check_mcap(bag / "copy_0.mcap", {bag_io.EVENT_TOPIC: EVENT_TYPE})
    assert [m[3] for m in bag_io.iter_messages(bag)] == [m[3] for m in src]
    records, counts = bag_io.read_service_records(bag)
    assert counts["calls"] == counts["calls_with_response"] == 2


def test_old_layout_still_reads():
    """The layout written before (rosbags' writer: `<bag>.mcap`, the _Event message text as
    schema, ros_distro rosbags) still replays."""
    info = yaml.safe_load((OLD_LAYOUT / "metadata.yaml").read_text())[
        "rosbag2_bagfile_information"]
    assert info["ros_distro"] == "rosbags"
    assert info["relative_file_paths"] == ["old_layout_short.mcap"]
    records, counts = bag_io.read_service_records(OLD_LAYOUT)
    assert counts["calls"] == counts["calls_with_response"] == 2
    assert [r.request.state_dim for r in records] == [13, 49]


def test_timing_log_schema_is_rosbag2s(tmp_path):
    from cov_accel_node.timing_log import TimingLog

    path = tmp_path / "log.mcap"
    with TimingLog(path, extra_topics={"/rt": "std_msgs/msg/Float64"}):
        pass
    _check_mcap(path, {"/cov_accel/timing": "cov_accel_msgs/msg/AccelTiming",
                       "/rt": "std_msgs/msg/Float64"})


def test_old_layout_replays(capsys):
    from cov_accel_node.bags.replay import main as replay_main

    rc = replay_main([str(OLD_LAYOUT), "--direct", "--backend", "golden", "--timing-log",
                      "none", "--quiet", "--json"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert '"mismatches": 0' in out
