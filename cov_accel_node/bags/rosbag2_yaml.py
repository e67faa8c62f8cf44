"""rosbag2's YAML, as rosbag2 Jazzy writes it into an MCAP file.

Two texts, both emitted the way yaml-cpp's ``YAML::Dump`` emits them (block style,
two-space indentation, keys in rosbag2's encoding order):

* ``offered_qos_profiles`` of a channel: the sequence of QoS profiles of the
  publishers, each ``history, depth, reliability, durability, deadline, lifespan,
  liveliness, liveliness_lease_duration, avoid_ros_namespace_conventions``, policies
  by name (bag format version 9), durations as ``sec`` / ``nsec``;
* ``serialized_metadata`` of the ``rosbag2`` metadata record: the bag metadata
  (format version 9): ``version, storage_identifier, duration, starting_time,
  message_count, topics_with_message_count, compression_format, compression_mode,
  relative_file_paths, files, custom_data, ros_distro``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Mapping, Sequence

BAG_VERSION = 9
ROS_DISTRO = "jazzy"
METADATA_RECORD = "rosbag2"
METADATA_KEY = "serialized_metadata"
# rosbag2 starts a bag's (and a file's) starting time at the largest time point and
# keeps it there while no message is written
NO_MESSAGE_TIME = (1 << 63) - 1

_PLAIN = re.compile(r"^[A-Za-z0-9_/][A-Za-z0-9_./\-]*$")
_RESERVED = frozenset({"true", "false", "yes", "no", "on", "off", "null", "~", "y", "n"})


def _scalar(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    text = str(value)
    if (_PLAIN.match(text) and text.lower() not in _RESERVED
            and not re.fullmatch(r"[-+]?[0-9][0-9_.eE+\-]*", text)):
        return text
    return json.dumps(text)  # a double-quoted YAML scalar


def _is_empty_collection(value) -> bool:
    return isinstance(value, (Mapping, list, tuple)) and len(value) == 0


def _empty(value) -> str:
    return "{}" if isinstance(value, Mapping) else "[]"


def _lines(value, indent: int) -> list[str]:
    """Block-style lines of a map or a sequence at ``indent`` spaces."""
    pad = " " * indent
    out: list[str] = []
    if isinstance(value, Mapping):
        for key, item in value.items():
            if _is_empty_collection(item):
                out.append(f"{pad}{key}: {_empty(item)}")
            elif isinstance(item, (Mapping, list, tuple)):
                out.append(f"{pad}{key}:")
                out.extend(_lines(item, indent + 2))
            else:
                out.append(f"{pad}{key}: {_scalar(item)}")
        return out
    for item in value:
        if _is_empty_collection(item):
            out.append(f"{pad}- {_empty(item)}")
        elif isinstance(item, (Mapping, list, tuple)):
            inner = _lines(item, indent + 2)
            out.append(f"{pad}- {inner[0][indent + 2:]}")
            out.extend(inner[1:])
        else:
            out.append(f"{pad}- {_scalar(item)}")
    return out


def dump(value) -> str:
    """``value`` (dicts, lists, str, int, bool) as yaml-cpp's ``YAML::Dump`` writes it
    (no final newline)."""
    if _is_empty_collection(value):
        return _empty(value)
    return "\n".join(_lines(value, 0))


def _policy(value) -> str:
    """An rclpy policy enum as rmw's ``rmw_qos_*_policy_to_str`` names it."""
    return value.name.lower()


def _duration(value) -> dict:
    ns = int(value.nanoseconds)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_dict(profile) -> dict:
    """An rclpy ``QoSProfile`` as rosbag2 (version 9) encodes it."""
    return {
        "history": _policy(profile.history),
        "depth": int(profile.depth),
        "reliability": _policy(profile.reliability),
        "durability": _policy(profile.durability),
        "deadline": _duration(profile.deadline),
        "lifespan": _duration(profile.lifespan),
        "liveliness": _policy(profile.liveliness),
        "liveliness_lease_duration": _duration(profile.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions),
    }


def offered_qos_profiles(profiles: Iterable) -> str:
    """The ``offered_qos_profiles`` channel metadata of rclpy ``QoSProfile`` objects."""
    return dump([qos_dict(p) for p in profiles])


def bag_metadata(*, file_name: str, topics: Sequence[Mapping], start_ns: int | None,
                 end_ns: int | None, custom_data: Mapping[str, str] | None = None) -> dict:
    """rosbag2's BagMetadata of a one-file MCAP bag, in its encoding order.

    ``topics``: one mapping per topic with ``name``, ``type``, ``qos`` (rclpy
    profiles), ``type_hash`` and ``message_count``; ``start_ns`` / ``end_ns`` the first
    and last log time (None when nothing was written)."""
    count = sum(int(t["message_count"]) for t in topics)
    if start_ns is None or end_ns is None:
        start, duration = NO_MESSAGE_TIME, 0
    else:
        start, duration = int(start_ns), int(end_ns) - int(start_ns)
    return {
        "version": BAG_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {
                "name": t["name"],
                "type": t["type"],
                "serialization_format": "cdr",
                "offered_qos_profiles": [qos_dict(p) for p in t["qos"]],
                "type_description_hash": t["type_hash"]},
             "message_count": int(t["message_count"])}
            for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{"path": file_name,
                   "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration},
                   "message_count": count}],
        "custom_data": dict(custom_data or {}),
        "ros_distro": ROS_DISTRO,
    }
