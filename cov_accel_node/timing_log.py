"""The node's timing log: an MCAP file in the rosbag2 layout.

What `ros2 bag info`, `ros2 bag play`, Foxglove and `rosbags` expect, and what
this writer produces:

* written as rosbag2 Jazzy's MCAP storage writes a file
  (``cov_accel_node.bags.rosbag2_mcap``): profile ``ros2``; one schema
  ``cov_accel_msgs/msg/AccelTiming`` with encoding ``ros2msg`` and rosbag2's text (the
  installed .msg file, then every message it depends on after a delimiter line,
  ``cov_accel_node.interfaces.rosbag2_definition``);
* one channel ``/cov_accel/timing`` with message encoding ``cdr`` and, as rosbag2
  Jazzy's MCAP storage writes them, the metadata ``offered_qos_profiles`` (the QoS of
  the node's timing publisher, in rosbag2's YAML) and ``topic_type_hash``; one
  channel per extra topic the caller names (the replay adds its round-trip times);
* every schema and channel is written in the data section before the first chunk,
  so a log with no record (a node that answered nothing) is complete too;
* each record is the CDR serialisation rclpy itself produces
  (``rclpy.serialization.serialize_message``), log time = publish time = the
  node's stamp of the record;
* at a clean stop, the ``rosbag2`` metadata record (key ``serialized_metadata``:
  the bag metadata rosbag2 writes there, ``cov_accel_node.bags.rosbag2_yaml``).

Crash safety: each record goes into its own uncompressed chunk, which is written,
followed by its message index, and flushed to the operating system before
``write`` returns. A crash (even SIGKILL) loses at most the record being
written; the file then lacks its summary and footer, which ``recover`` (or
``mcap recover``) rebuilds. (``ros2 bag reindex`` cannot: it needs a bag directory
and only rewrites its metadata.yaml.) ``close`` writes the
summary (schemas, channels, statistics, chunk indexes) and the footer.

Run ``python -m cov_accel_node.timing_log FILE`` for a table of the records,
``... --recover FILE OUT`` to rebuild a file a crash left unfinished.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from collections.abc import Iterator, Mapping
from pathlib import Path

from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
from rclpy.qos import QoSProfile, ReliabilityPolicy

from cov_accel_node.bags.rosbag2_mcap import Rosbag2McapWriter

TIMING_TYPE = "cov_accel_msgs/msg/AccelTiming"
DEFAULT_TOPIC = "/cov_accel/timing"
# the QoS of the node's timing publisher (what a recording of the topic would see)
TIMING_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
# the QoS recorded for an extra topic unless the caller names one (rclpy's default)
DEFAULT_QOS = QoSProfile(depth=10)


def default_log_path(directory: str | os.PathLike | None = None) -> Path:
    """``<directory or cwd>/cov_accel_timing_<YYYYmmdd-HHMMSS>_<pid>.mcap``."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path(directory or os.getcwd()) / f"cov_accel_timing_{stamp}_{os.getpid()}.mcap"


class TimingLog:
    """Append-only MCAP log of ``AccelTiming`` records (and of messages on the
    ``extra_topics``, topic -> type name); thread-safe."""

    def __init__(self, path: str | os.PathLike, topic: str = DEFAULT_TOPIC,
                 extra_topics: Mapping[str, str] | None = None,
                 qos: Mapping[str, QoSProfile] | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # 'x': never overwrite an earlier log
        self._stream = open(self.path, "xb")  # noqa: SIM115 - closed in close()
        self._lock = threading.Lock()
        self._closed = False
        self.records = 0
        self._qos = {topic: TIMING_QOS, **(qos or {})}
        try:
            self._start({topic: TIMING_TYPE, **(extra_topics or {})})
        except BaseException:  # e.g. a full disk: do not leave the file open
            try:
                self._stream.close()
            except OSError:
                pass
            raise

    def _start(self, topics: Mapping[str, str]) -> None:
        from mcap_ros2 import __version__ as ros2_support_version

        self._writer = Rosbag2McapWriter(
            self._stream, self.path.name, chunk_size=1 << 20,
            library=f"cov_accel timing_log, mcap-ros2-support {ros2_support_version}")
        self._channels: dict[str, int] = {}
        for topic, type_name in topics.items():
            self._channels[topic] = self._writer.add_topic(
                topic, type_name, [self._qos.get(topic, DEFAULT_QOS)])
        self._timing_channel = self._channels[next(iter(topics))]
        self._writer.flush()

    def write(self, timing, stamp_ns: int | None = None) -> None:
        """Append one ``AccelTiming`` (a message object) and flush it to the OS."""
        if stamp_ns is None:
            stamp_ns = timing.header.stamp.sec * 1_000_000_000 + timing.header.stamp.nanosec
        self._append(self._timing_channel, timing, stamp_ns)

    def write_extra(self, topic: str, message, stamp_ns: int) -> None:
        """Append a message on one of the extra topics."""
        self._append(self._channels[topic], message, stamp_ns)

    def _append(self, channel: int, message, stamp_ns: int) -> None:
        from rclpy.serialization import serialize_message

        data = serialize_message(message)
        with self._lock:
            if self._closed:
                return
            self._writer.write(channel, stamp_ns, data, sequence=self.records)
            self._writer.flush()  # finishes the chunk, writes its index, flushes
            self.records += 1

    def close(self) -> None:
        """Write the summary and footer and close the file; safe to repeat."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            try:
                self._writer.finish()
            finally:
                self._stream.close()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def iter_records(path: str | os.PathLike) -> Iterator[tuple[Schema, Channel, Message]]:
    """Stream the messages of a log, finished or cut short by a crash
    (records after the cut are simply absent)."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    with open(path, "rb") as stream:
        reader = StreamReader(stream, skip_magic=False, emit_chunks=False)
        try:
            for record in reader.records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    channel = channels[record.channel_id]
                    yield schemas.get(channel.schema_id), channel, record
        except Exception:  # truncated tail of a crashed log: stop there
            return


def recover(path: str | os.PathLike, out: str | os.PathLike) -> int:
    """Rewrite the readable records of ``path`` into a finished log ``out``;
    returns how many records were saved."""
    writer = None
    count = 0
    with open(out, "xb") as stream:
        channel_ids: dict[int, int] = {}
        for schema, channel, message in iter_records(path):
            if writer is None:
                writer = Writer(stream, compression=CompressionType.NONE)
                writer.start(profile="ros2", library="cov_accel timing_log recover")
            if channel.id not in channel_ids:
                schema_id = writer.register_schema(schema.name, schema.encoding, schema.data)
                channel_ids[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schema_id, channel.metadata)
            writer.add_message(channel_ids[channel.id], log_time=message.log_time,
                               data=message.data, publish_time=message.publish_time,
                               sequence=message.sequence)
            count += 1
        if writer is None:
            writer = Writer(stream, compression=CompressionType.NONE)
            writer.start(profile="ros2", library="cov_accel timing_log recover")
        writer.finish()
    return count


def read_timings(path: str | os.PathLike) -> list:
    """The ``AccelTiming`` messages of a log, decoded with rclpy. A log written with an
    older ``AccelTiming`` (fields appended since) reads too, those fields empty, NaN or 0
    (``dv_cols`` 0: not recorded; ``cov_accel_node.bags.bag_io.upgrade_cdr``)."""
    from cov_accel_msgs.msg import AccelTiming

    from cov_accel_node.bags.bag_io import check_schema, deserialize

    layouts: dict[int, list] = {}
    out = []
    for schema, _, message in iter_records(path):
        if schema is None or schema.name != TIMING_TYPE:
            continue
        if schema.id not in layouts:
            layouts[schema.id] = check_schema(schema.name, schema.encoding, schema.data)
        out.append(deserialize(message.data, AccelTiming, f"record {len(out) + 1} of {path}",
                               layouts[schema.id]))
    return out


def _print_table(path: str) -> None:
    rows = read_timings(path)
    print(f"{path}: {len(rows)} AccelTiming records on {DEFAULT_TOPIC}")
    header = (f"{'id':>5} {'backend':<12} {'ok':<3} {'N':>4} {'n':>3} {'cycles':>10} "
              f"{'dv_cols':>7} {'skip':>4} {'fpga ms':>9} {'link ms':>9} {'device ms':>9} "
              f"{'backend ms':>10} {'service ms':>10} {'max err':>9}")
    print(header)
    for t in rows:
        # dv_cols 0: a failed request, or a record older than the field ("-")
        cols, skip = (f"0x{t.dv_cols:04x}", str(t.dv_cols_skipped)) if t.dv_cols else ("-", "-")
        print(f"{t.request_id:>5} {t.backend:<12} {'y' if t.success else 'n':<3} "
              f"{t.state_dim_in:>4} {t.num_features:>3} {t.total_cycles:>10} "
              f"{cols:>7} {skip:>4} "
              f"{t.fpga_time_s * 1e3:>9.3f} {t.link_time_s * 1e3:>9.3f} "
              f"{t.device_time_s * 1e3:>9.3f} {t.backend_wall_s * 1e3:>10.3f} "
              f"{t.service_wall_s * 1e3:>10.3f} {t.max_abs_error:>9.2e}")
    sources = sorted({t.clock_source for t in rows if t.clock_source})
    for source in sources:
        print(f"clock: {source}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Read or recover a cov_accel timing log.")
    parser.add_argument("path")
    parser.add_argument("--recover", metavar="OUT",
                        help="rebuild a log a crash left unfinished into OUT")
    args = parser.parse_args(argv)
    if args.recover:
        print(f"recovered {recover(args.path, args.recover)} records into {args.recover}")
        return 0
    try:
        _print_table(args.path)
    except BrokenPipeError:  # piped into head
        sys.stderr.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
