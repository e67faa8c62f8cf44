"""Reading and writing rosbag2 bags (MCAP storage) of the ComputeCovariance service.

Writing: ``ServiceBagWriter`` writes what ``ros2 bag record`` (rosbag2 Jazzy, MCAP
storage) writes: a folder ``<bag>`` with ``metadata.yaml`` (rosbag2 format version 9,
its key order, ``ros_distro: jazzy``) and one file ``<bag>_0.mcap`` (profile ``ros2``,
schemas in rosbag2's text, channel metadata ``offered_qos_profiles`` and
``topic_type_hash``, ``cdr`` messages, zstd-compressed chunks as rosbag2's ``zstd``
storage presets write them, the ``rosbag2`` metadata record):
``cov_accel_node.bags.rosbag2_mcap``. Messages are the CDR bytes received from DDS (a
raw subscription), unchanged.

The schema of the service-event topic (``cov_accel_msgs/srv/ComputeCovariance_Event``)
is, as rosbag2 Jazzy stores it, the *service*: a delimiter line of 80 ``=`` and
``SRV: cov_accel_msgs/srv/ComputeCovariance``, the ``.srv`` text, then each message it
depends on after a blank line, the delimiter and ``MSG: <type>``. Bags written before
(``<bag>.mcap``, the ``_Event`` message text as schema) are read too.

Reading: ``read_service_records`` validates before it trusts anything: the file must
start with the MCAP magic, every channel must use ``cdr`` and a schema this module
knows (by name, encoding and field layout), message sizes are bounded, and messages are
decoded by rclpy's C deserializer into the generated classes (never pickle or eval).

Older layouts: a schema whose ``AccelTiming`` lacks fields that were appended since (the
timing fields ``clock_source``, ``link_time_s``, ``device_time_s``, then ``dv_cols``,
``dv_cols_skipped``) is still read. Such a message is decoded after appending the CDR of
the missing fields (``upgrade_cdr``: empty strings, NaN for floats, zero for integers):
the record then says "not recorded" rather than a value (``dv_cols`` 0 is no DV_COLS
value). Any other difference of layout is refused.
"""

from __future__ import annotations

import math
import os
import re
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from cov_accel_node.bags import rosbag2_yaml
from cov_accel_node.bags.rosbag2_mcap import Rosbag2McapWriter
from cov_accel_node.interfaces import (
    SEPARATOR,
    base_type,
    field_lines,
    normalize_type,
    ros2msg_definition,
    rosbag2_definition,  # noqa: F401 - the writers' schema text, for the bag's users
    short_name,
    type_hash,  # noqa: F401 - the stored topic_type_hash, for the bag's users
)

SERVICE_TYPE = "cov_accel_msgs/srv/ComputeCovariance"
EVENT_TYPE = SERVICE_TYPE + "_Event"
REQUEST_TYPE = SERVICE_TYPE + "_Request"
RESPONSE_TYPE = SERVICE_TYPE + "_Response"
TIMING_TYPE = "cov_accel_msgs/msg/AccelTiming"
EVENT_TOPIC = "/cov_accel/compute_covariance/_service_event"
MCAP_MAGIC = b"\x89MCAP0\r\n"
# the largest message a valid request or response can be: P of (613 + 6 * 64)^2 doubles
MAX_MESSAGE_BYTES = 8 * (613 + 6 * 64) ** 2 + 1_000_000

# ServiceEventInfo.event_type
REQUEST_SENT, REQUEST_RECEIVED, RESPONSE_SENT, RESPONSE_RECEIVED = 0, 1, 2, 3


class BagError(ValueError):
    """A file that is not a bag this tool can read; the message says why."""


# -- schema checking -----------------------------------------------------------------------

def _definition_blocks(text: str, root: str) -> dict[str, list[tuple[str, str]]]:
    """Field lists per type (keyed pkg/T) of a ros2msg definition; rosbag2 Jazzy's
    ``SRV:`` block counts as its request and response."""
    blocks: dict[str, list[tuple[str, str]]] = {}
    pieces = re.split(rf"^{SEPARATOR}\s*\n(MSG|SRV|IDL): *(\S+) *\n", text, flags=re.MULTILINE)
    head, rest = pieces[0], pieces[1:]
    if head.strip():
        blocks[short_name(root)] = field_lines(head)
    for i in range(0, len(rest), 3):
        kind, name, body = rest[i], rest[i + 1], rest[i + 2]
        if kind == "IDL":
            raise BagError(f"schema of {root} is in IDL form; only ros2msg is supported")
        try:
            short = short_name(name)
        except ValueError:
            raise BagError(f"schema of {root} names an invalid type {name!r}") from None
        if kind == "SRV":
            halves = re.split(r"^---\s*$", body, maxsplit=1, flags=re.MULTILINE)
            blocks[short + "_Request"] = field_lines(halves[0])
            blocks[short + "_Response"] = field_lines(halves[1] if len(halves) > 1 else "")
        else:
            blocks[short] = field_lines(body)
    return blocks


def _signature(fields: list[tuple[str, str]], package: str) -> list[tuple[str, str]]:
    """Fields with every type spelled the same way (complex types as pkg/T)."""
    out = []
    for field_type, name in fields:
        dep = base_type(field_type, package)
        array = re.search(r"(\[.*\])$", field_type)
        shown = short_name(dep) if dep is not None else re.sub(r"(\[.*\])$", "", field_type)
        out.append((shown + (array.group(1) if array else ""), name))
    return out


def check_schema(schema_name: str, encoding: str, data: bytes) -> list[tuple[str, str]]:
    """Raise ``BagError`` unless the schema is one of ours, with the installed layout or an
    older one whose ``AccelTiming`` lacks only fields appended since; returns those missing
    (type, name) fields (empty for the installed layout)."""
    known = {EVENT_TYPE, REQUEST_TYPE, RESPONSE_TYPE, TIMING_TYPE}
    try:
        name = normalize_type(schema_name)
    except ValueError:
        name = schema_name
    if name not in known:
        raise BagError(f"unknown schema {schema_name!r}; this tool reads "
                       f"{', '.join(sorted(known))} only")
    if encoding != "ros2msg":
        raise BagError(f"schema {schema_name!r} has encoding {encoding!r}; expected ros2msg")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise BagError(f"schema {schema_name!r} is not UTF-8 text") from None
    found = _definition_blocks(text, name)
    expected = _definition_blocks(ros2msg_definition(name), name)
    if short_name(name) not in found and name == EVENT_TYPE:  # rosbag2 Jazzy: only the SRV: block
        found[short_name(name)] = expected[short_name(name)]
    required = {short_name(name)}
    if name in (EVENT_TYPE, REQUEST_TYPE):
        required.add(short_name(REQUEST_TYPE))
    if name in (EVENT_TYPE, RESPONSE_TYPE):
        required.add(short_name(RESPONSE_TYPE))
    missing: list[tuple[str, str]] = []
    for type_name, fields in expected.items():
        if type_name not in found:
            if type_name in required:
                raise BagError(f"schema {schema_name!r} does not define {type_name}")
            continue  # a dependency left out (Time, Header, ...): decoded by rclpy anyway
        pkg = type_name.split("/")[0]
        have, want = _signature(found[type_name], pkg), _signature(fields, pkg)
        if have == want:
            continue
        if type_name == short_name(TIMING_TYPE) and len(have) < len(want) \
                and want[:len(have)] == have:
            missing = fields[len(have):]  # an older AccelTiming: fields appended since
            continue
        raise BagError(f"schema {schema_name!r}: the fields of {type_name} differ from the "
                       f"installed cov_accel_msgs; the bag was made with another version")
    return missing


# CDR of the default a field appended to AccelTiming takes in a record of an older layout
_CDR_PRIMITIVES = {"bool": ("<?", False), "byte": ("<B", 0), "char": ("<B", 0),
                   "int8": ("<b", 0), "uint8": ("<B", 0), "int16": ("<h", 0),
                   "uint16": ("<H", 0), "int32": ("<i", 0), "uint32": ("<I", 0),
                   "int64": ("<q", 0), "uint64": ("<Q", 0), "float32": ("<f", math.nan),
                   "float64": ("<d", math.nan)}


def upgrade_cdr(data: bytes, missing: list[tuple[str, str]]) -> bytes:
    """A little-endian CDR message whose last member is an older ``AccelTiming``, with the
    ``missing`` fields appended (empty string, NaN, zero), aligned as CDR aligns them."""
    if not missing:
        return data
    if len(data) < 4 or data[:2] != b"\x00\x01":
        raise BagError("a record of an older layout is not little-endian CDR")
    body = bytearray(data[4:len(data) - (data[3] & 3)])  # without the trailing padding

    def align(size: int) -> None:
        body.extend(b"\0" * (-len(body) % size))

    for field_type, field_name in missing:
        if field_type == "string":
            align(4)
            body.extend(struct.pack("<I", 1) + b"\0")
        elif field_type in _CDR_PRIMITIVES:
            code, value = _CDR_PRIMITIVES[field_type]
            size = struct.calcsize(code)
            align(min(size, 8))
            body.extend(struct.pack(code, value))
        else:
            raise BagError(f"cannot read the older layout: the field {field_name} added to "
                           f"AccelTiming since has type {field_type}")
    return data[:2] + b"\x00\x00" + bytes(body)


# -- writing -------------------------------------------------------------------------------

class ServiceBagWriter:
    """A rosbag2 bag (version 9, one MCAP file, zstd chunks) of service events."""

    def __init__(self, path: str | os.PathLike, compress: bool = True):
        from mcap.writer import CompressionType

        self.path = Path(path)
        self.path.mkdir(parents=True)  # a bag is never written over another
        self.file = self.path / f"{self.path.name}_0.mcap"
        self._stream = open(self.file, "xb")  # noqa: SIM115 - closed in close()
        self._writer = Rosbag2McapWriter(
            self._stream, self.file.name, library="cov_accel bags",
            compression=CompressionType.ZSTD if compress else CompressionType.NONE)
        self._custom_data: dict[str, str] = {}
        self._closed = False
        self.counts: dict[str, int] = {}

    def add_topic(self, topic: str, type_name: str, qos_profiles=()) -> None:
        """A topic and the QoS profiles (rclpy ``QoSProfile``) its publishers offer."""
        self._writer.add_topic(topic, type_name, qos_profiles)
        self.counts[topic] = 0

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        self._writer.write(self._writer.channels[topic], int(timestamp_ns), bytes(data))
        self.counts[topic] += 1

    def set_custom_data(self, key: str, value: str) -> None:
        self._custom_data[str(key)] = str(value)

    def close(self) -> None:
        """Finish the MCAP file and write metadata.yaml; safe to repeat."""
        if self._closed:
            return
        self._closed = True
        try:
            metadata = self._writer.finish(dict(sorted(self._custom_data.items())))
        finally:
            self._stream.close()
        (self.path / "metadata.yaml").write_text(
            rosbag2_yaml.dump({"rosbag2_bagfile_information": metadata}))

    def mcap_files(self) -> list[Path]:
        return sorted(self.path.glob("*.mcap"))


# -- reading -------------------------------------------------------------------------------

@dataclass
class ServiceRecord:
    """One recorded call: the request and, when recorded, the response."""

    index: int
    key: tuple  # (client gid, sequence number), or ("request", n) for plain requests
    log_time_ns: int
    request: object  # ComputeCovariance.Request
    response: object | None  # ComputeCovariance.Response or None


def bag_files(path: str | os.PathLike) -> list[Path]:
    """The MCAP files of a bag folder (from its metadata.yaml) or of a single .mcap path."""
    path = Path(path)
    if path.is_dir():
        meta = path / "metadata.yaml"
        if meta.is_file():
            import yaml

            try:
                info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
                names = [str(p) for p in info.get("relative_file_paths", [])]
                storage = str(info.get("storage_identifier", ""))
            except Exception as exc:  # any malformed metadata
                raise BagError(f"{meta} is not a rosbag2 metadata file: {exc}") from None
            if storage != "mcap":
                raise BagError(f"{path} uses storage {storage!r}; only mcap is supported")
            files = []
            for name in names:
                candidate = (path / name).resolve()
                if path.resolve() not in candidate.parents:
                    raise BagError(f"{meta} names a file outside the bag: {name!r}")
                if not candidate.is_file():
                    raise BagError(f"{meta} names {name!r}, which does not exist")
                files.append(candidate)
            if not files:
                raise BagError(f"{meta} lists no files")
            return files
        files = sorted(path.glob("*.mcap"))
        if not files:
            raise BagError(f"{path} holds neither metadata.yaml nor .mcap files")
        return files
    if not path.is_file():
        raise BagError(f"{path} does not exist")
    return [path]


def _check_magic(path: Path) -> None:
    with open(path, "rb") as stream:
        head = stream.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        kind = "a SQLite3 bag (db3)" if head.startswith(b"SQLite f") else "an MCAP file"
        raise BagError(f"{path} is not an MCAP file (it does not start with the MCAP magic)"
                       + (f"; it looks like {kind}" if head.startswith(b"SQLite f") else ""))


def iter_messages(path: str | os.PathLike, layouts: dict[str, list] | None = None
                  ) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, schema name, log time, CDR bytes) of every message, schemas checked first.
    ``layouts``, when given, receives per topic the AccelTiming fields its (older) schema
    lacks (``check_schema``)."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    for file in bag_files(path):
        _check_magic(file)
        with open(file, "rb") as stream:
            try:
                reader = make_reader(stream)
                summary = reader.get_summary()
                channels = summary.channels if summary is not None else None
                schemas = summary.schemas if summary is not None else None
                if channels is not None:  # check the schemas before reading any message
                    for channel in channels.values():
                        missing = _check_channel(channel, schemas.get(channel.schema_id))
                        if layouts is not None:
                            layouts[channel.topic] = missing
                checked = set(channels or ())
                for schema, channel, message in reader.iter_messages(log_time_order=True):
                    if channel.id not in checked:
                        missing = _check_channel(channel, schema)
                        if layouts is not None:
                            layouts[channel.topic] = missing
                        checked.add(channel.id)
                    if len(message.data) > MAX_MESSAGE_BYTES:
                        raise BagError(f"{file}: a message on {channel.topic} has "
                                       f"{len(message.data)} bytes, more than any valid "
                                       f"request or response")
                    yield channel.topic, normalize_type(schema.name), message.log_time, \
                        message.data
            except (McapError, EOFError, ValueError, KeyError, AssertionError) as exc:
                if isinstance(exc, BagError):
                    raise
                raise BagError(f"{file} is not a readable MCAP file: {exc}") from None


def _check_channel(channel, schema) -> list[tuple[str, str]]:
    if schema is None:
        raise BagError(f"channel {channel.topic} has no schema")
    if channel.message_encoding != "cdr":
        raise BagError(f"channel {channel.topic} uses message encoding "
                       f"{channel.message_encoding!r}; expected cdr")
    return check_schema(schema.name, schema.encoding, schema.data)


def installed_layout(data: bytes, cls, missing: list[tuple[str, str]] = ()) -> bytes:
    """``data`` (a ``cls`` message of a channel whose schema lacks the ``missing``
    AccelTiming fields) in the installed layout: unchanged when it decodes as it is (no
    AccelTiming inside, e.g. a request event), else with the fields appended. For copying
    an older bag's messages into a bag written with the installed schema."""
    from rclpy.serialization import deserialize_message

    if not missing:
        return data
    try:
        deserialize_message(data, cls)
    except Exception:  # noqa: BLE001 - the older layout: one AccelTiming short
        return upgrade_cdr(data, list(missing))
    return data


def deserialize(data: bytes, cls, what: str, missing: list[tuple[str, str]] = ()):
    """``data`` decoded as ``cls`` by rclpy; ``missing``: the AccelTiming fields of an older
    layout (a message that holds no AccelTiming, e.g. a request event, decodes as it is)."""
    from rclpy.serialization import deserialize_message

    try:
        return deserialize_message(data, cls)
    except Exception as exc:
        if missing:
            try:
                return deserialize_message(upgrade_cdr(data, list(missing)), cls)
            except Exception:  # noqa: BLE001 - the first error says more
                pass
        raise BagError(f"{what} could not be decoded as {cls.__name__}: {exc}") from None


def read_service_records(path: str | os.PathLike) -> tuple[list[ServiceRecord], dict]:
    """The calls recorded in a bag, in the order of their requests, and some counts.

    Service events are paired by (client gid, sequence number); server-side events
    (REQUEST_RECEIVED, RESPONSE_SENT) are preferred when client-side ones were recorded too.
    Plain request messages become records without a response. Timing records are ignored.
    """
    from cov_accel_msgs.srv import ComputeCovariance

    calls: dict[tuple, dict] = {}
    order: list[tuple] = []
    counts = {"messages": 0, "events": 0, "plain_requests": 0, "ignored": 0}
    layouts: dict[str, list] = {}
    for topic, type_name, log_time, data in iter_messages(path, layouts):
        counts["messages"] += 1
        where = f"message {counts['messages']} on {topic}"
        if type_name == EVENT_TYPE:
            event = deserialize(data, ComputeCovariance.Event, where, layouts.get(topic, ()))
            counts["events"] += 1
            key = (bytes(bytearray(event.info.client_gid)), int(event.info.sequence_number))
            call = calls.get(key)
            if call is None:
                call = calls[key] = {"time": log_time, "request": None, "response": None,
                                     "request_rank": 9, "response_rank": 9}
                order.append(key)
            kind = int(event.info.event_type)
            if kind in (REQUEST_SENT, REQUEST_RECEIVED) and len(event.request):
                rank = 0 if kind == REQUEST_RECEIVED else 1
                if rank < call["request_rank"]:
                    call["request"], call["request_rank"] = event.request[0], rank
                    call["time"] = min(call["time"], log_time)
            elif kind in (RESPONSE_SENT, RESPONSE_RECEIVED) and len(event.response):
                rank = 0 if kind == RESPONSE_SENT else 1
                if rank < call["response_rank"]:
                    call["response"], call["response_rank"] = event.response[0], rank
            elif kind not in (0, 1, 2, 3):
                raise BagError(f"{where} has an unknown event_type {kind}")
        elif type_name == REQUEST_TYPE:
            request = deserialize(data, ComputeCovariance.Request, where)
            counts["plain_requests"] += 1
            key = ("request", counts["plain_requests"])
            calls[key] = {"time": log_time, "request": request, "response": None}
            order.append(key)
        else:
            counts["ignored"] += 1
    records = []
    missing_requests = 0
    for key in order:
        call = calls[key]
        if call["request"] is None:
            missing_requests += 1  # e.g. introspection 'metadata', or a cut recording
            continue
        records.append(ServiceRecord(len(records), key, call["time"], call["request"],
                                     call["response"]))
    records.sort(key=lambda r: r.log_time_ns)
    for i, record in enumerate(records):
        record.index = i
    counts["calls_without_request"] = missing_requests
    counts["calls"] = len(records)
    counts["calls_with_response"] = sum(r.response is not None for r in records)
    return records, counts
