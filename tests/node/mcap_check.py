"""Checks of an MCAP file as `mcap doctor` makes them, and of the rosbag2 records in it.

``doctor_problems(path)`` reads the data section record by record (chunks opened) and
the summary, and lists what `mcap doctor` reports: a schema or channel of the summary
missing from the data section (or different there), a channel whose schema is not
there before it, a message whose channel is not there before it, statistics that do
not count the messages of the data section.

``rosbag2_metadata_problems(text)`` / ``qos_problems(text)``: every field rosbag2
Jazzy's YAML decoder (``rosbag2_storage`` yaml.hpp and qos.cpp, bag format 9) reads,
with the type it reads it as.
"""

from __future__ import annotations

from collections import Counter

import yaml
from mcap.records import Channel, DataEnd, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

HISTORY = {"system_default", "keep_last", "keep_all", "unknown"}
RELIABILITY = {"system_default", "reliable", "best_effort", "unknown", "best_available"}
DURABILITY = {"system_default", "transient_local", "volatile", "unknown", "best_available"}
LIVELINESS = {"system_default", "automatic", "manual_by_topic", "unknown", "best_available"}
UINT64 = range(0, 1 << 64)


def read_sections(path):
    """(data records, summary records) of a finished MCAP file, chunks opened."""
    data, summary = [], []
    target = data
    with open(path, "rb") as stream:
        for record in StreamReader(stream, skip_magic=False, emit_chunks=False).records:
            if isinstance(record, DataEnd):
                target = summary
                continue
            target.append(record)
    assert target is summary, f"{path}: no DataEnd record (an unfinished file)"
    return data, summary


def doctor_problems(path) -> list[str]:
    data, summary = read_sections(path)
    problems = []
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    counts: Counter = Counter()
    for record in data:
        if isinstance(record, Schema):
            if record.id in schemas and schemas[record.id] != record:
                problems.append(f"schema {record.id} differs from its earlier copy")
            schemas[record.id] = record
        elif isinstance(record, Channel):
            if record.schema_id != 0 and record.schema_id not in schemas:
                problems.append(f"Encountered Channel ({record.id}) with unknown Schema "
                                f"({record.schema_id})")
            if record.id in channels and channels[record.id] != record:
                problems.append(f"channel {record.id} differs from its earlier copy")
            channels[record.id] = record
        elif isinstance(record, Message):
            if record.channel_id not in channels:
                problems.append(f"message on unknown channel {record.channel_id}")
            counts[record.channel_id] += 1
    for record in summary:
        # the data section must hold every schema and channel of the summary, unchanged
        # (the sentences are mcap doctor's)
        if isinstance(record, (Schema, Channel)):
            is_schema = isinstance(record, Schema)
            seen = schemas if is_schema else channels
            if record.id not in seen:
                problems.append(f"{'Schema with id' if is_schema else 'Channel with ID'} "
                                f"{record.id} in summary section does not exist in data section")
            elif seen[record.id] != record:
                problems.append(f"{'schema' if is_schema else 'channel'} {record.id} of the "
                                f"summary differs from the data's")
        elif type(record).__name__ == "Statistics":
            if record.message_count != sum(counts.values()):
                problems.append(f"statistics count {record.message_count} messages, the data "
                                f"section holds {sum(counts.values())}")
            if dict(record.channel_message_counts) != {k: v for k, v in counts.items()}:
                problems.append("per-channel message counts differ from the data section")
    return problems


def metadata_records(path) -> list[Metadata]:
    data, _ = read_sections(path)
    return [r for r in data if isinstance(r, Metadata)]


def _duration_problems(node, where: str) -> list[str]:
    if not isinstance(node, dict) or set(node) != {"sec", "nsec"}:
        return [f"{where}: not a sec / nsec map: {node!r}"]
    return [f"{where}.{k}: not a uint64" for k in ("sec", "nsec")
            if not isinstance(node[k], int) or node[k] not in UINT64]


def qos_list_problems(profiles, where: str) -> list[str]:
    if not isinstance(profiles, list):
        return [f"{where}: not a sequence"]
    problems = []
    for i, q in enumerate(profiles):
        at = f"{where}[{i}]"
        if not isinstance(q, dict):
            problems.append(f"{at}: not a map")
            continue
        # rosbag2 reads the history as an integer first: success means format 8
        for key, names in (("history", HISTORY), ("reliability", RELIABILITY),
                           ("durability", DURABILITY), ("liveliness", LIVELINESS)):
            if q.get(key) not in names:
                problems.append(f"{at}.{key}: {q.get(key)!r} is not an rmw policy name")
        if not isinstance(q.get("depth"), int) or isinstance(q.get("depth"), bool):
            problems.append(f"{at}.depth: not an int")
        for key in ("deadline", "lifespan", "liveliness_lease_duration"):
            problems += _duration_problems(q.get(key), f"{at}.{key}")
        if not isinstance(q.get("avoid_ros_namespace_conventions"), bool):
            problems.append(f"{at}.avoid_ros_namespace_conventions: not a bool")
    return problems


def qos_problems(text: str) -> list[str]:
    """The offered_qos_profiles channel metadata (format 9: a YAML sequence)."""
    return qos_list_problems(yaml.safe_load(text), "offered_qos_profiles")


def rosbag2_metadata_problems(text: str) -> list[str]:
    """The ``serialized_metadata`` of a ``rosbag2`` metadata record (BagMetadata decode)."""
    node = yaml.safe_load(text)
    problems = []

    def need(mapping, key, kind, where):
        value = mapping.get(key) if isinstance(mapping, dict) else None
        ok = isinstance(value, kind) and not (kind is int and isinstance(value, bool))
        if kind is int and ok and value not in UINT64:
            ok = False
        if not ok:
            problems.append(f"{where}{key}: {value!r} is not a {kind.__name__}")
        return value

    if need(node, "version", int, "") != 9:
        problems.append("version is not 9")
    need(node, "storage_identifier", str, "")
    need(need(node, "duration", dict, "") or {}, "nanoseconds", int, "duration.")
    need(need(node, "starting_time", dict, "") or {}, "nanoseconds_since_epoch", int,
         "starting_time.")
    need(node, "message_count", int, "")
    for i, topic in enumerate(need(node, "topics_with_message_count", list, "") or []):
        where = f"topics_with_message_count[{i}]."
        meta = need(topic, "topic_metadata", dict, where) or {}
        for key in ("name", "type", "serialization_format", "type_description_hash"):
            need(meta, key, str, where + "topic_metadata.")
        problems += qos_list_problems(meta.get("offered_qos_profiles"),
                                      where + "topic_metadata.offered_qos_profiles")
        need(topic, "message_count", int, where)
    paths = need(node, "relative_file_paths", list, "") or []
    if not all(isinstance(p, str) for p in paths):
        problems.append("relative_file_paths: not strings")
    need(node, "compression_format", str, "")
    need(node, "compression_mode", str, "")
    for i, entry in enumerate(need(node, "files", list, "") or []):
        where = f"files[{i}]."
        need(entry, "path", str, where)
        need(need(entry, "starting_time", dict, where) or {}, "nanoseconds_since_epoch", int,
             where + "starting_time.")
        need(need(entry, "duration", dict, where) or {}, "nanoseconds", int, where + "duration.")
        need(entry, "message_count", int, where)
    custom = need(node, "custom_data", dict, "")
    if custom and not all(isinstance(k, str) and isinstance(v, str) for k, v in custom.items()):
        problems.append("custom_data: not a string -> string map")
    need(node, "ros_distro", str, "")
    return problems
