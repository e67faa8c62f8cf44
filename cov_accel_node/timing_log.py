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

Write failures (a full disk: ENOSPC, a file-size limit: EFBIG, any OSError): the
MCAP writer writes into memory (``_StagedFile``) and each record goes to the file
whole or not at all: a write that fails part-way is cut off again (``ftruncate``),
so the file always ends after a complete record and never holds a partial chunk.
The record that could not be written, and every later one, is held in memory
(up to ``hold_bytes``, 1 MiB by default, about 1,400 records) and written, in order,
with the next record once the disk has space again; ``write`` raises
``TimingLogError`` for each record that is not yet in the file (the node logs it
and answers anyway) and ``notify`` says when writing works again. Beyond
``hold_bytes`` new records are dropped (counted in ``dropped``; the writer never saw
them, so the file and its summary stay consistent). ``close`` tries the held
records once more; what still cannot be written is lost and the error says how
many. A crash loses the records held in memory, never those in the file.

Reading (``iter_records``, ``recover``) walks the records itself and checks each
chunk's CRC; where the file holds bytes that are not a record (a partial chunk left
by another writer, or by an ``ftruncate`` that failed too), it searches forward for
the next chunk whose CRC checks and goes on from there, so a damaged stretch does
not hide the records after it.

Run ``python -m cov_accel_node.timing_log FILE`` for a table of the records,
``... --recover FILE OUT`` to rebuild a file a crash left unfinished.
"""

from __future__ import annotations

import argparse
import errno
import math
import mmap
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from io import BytesIO
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import breakup_chunk
from mcap.writer import MCAP0_MAGIC, CompressionType, Writer
from rclpy.qos import QoSProfile, ReliabilityPolicy

from cov_accel_node.bags.rosbag2_mcap import Rosbag2McapWriter

TIMING_TYPE = "cov_accel_msgs/msg/AccelTiming"
DEFAULT_TOPIC = "/cov_accel/timing"
# the QoS of the node's timing publisher (what a recording of the topic would see)
TIMING_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
# the QoS recorded for an extra topic unless the caller names one (rclpy's default)
DEFAULT_QOS = QoSProfile(depth=10)
# what the log holds in memory while the disk is full (about 1,400 records)
HOLD_BYTES = 1 << 20


def default_log_path(directory: str | os.PathLike | None = None) -> Path:
    """``<directory or cwd>/cov_accel_timing_<YYYYmmdd-HHMMSS>_<pid>.mcap``."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path(directory or os.getcwd()) / f"cov_accel_timing_{stamp}_{os.getpid()}.mcap"


class TimingLogError(OSError):
    """A record is not (yet) in the file: held in memory or dropped (see the module
    docstring); the message says which, and why."""


class _StagedFile:
    """What the MCAP writer writes to: bytes wait in memory and go to the file only in
    ``commit``, all of them or none (a write that fails part-way is cut off again), so
    the file on disk always ends at a record boundary. ``tell`` is the offset the bytes
    will have in the file, which is what the writer's chunk indexes need."""

    def __init__(self, fd: int):
        self._fd = fd
        self.committed = 0  # bytes in the file (a record boundary)
        self._pending = bytearray()
        self._tail_dirty = False  # a cut-off that failed: bytes past `committed` on disk

    def write(self, data) -> int:
        self._pending += data
        return len(data)

    def tell(self) -> int:
        return self.committed + len(self._pending)

    def flush(self) -> None:  # the writer's flush: commit is explicit
        pass

    @property
    def pending(self) -> int:
        return len(self._pending)

    def commit(self) -> None:
        """Write every pending byte after ``committed``; on an OSError the file is cut
        back to ``committed``, the bytes stay pending and the error is raised."""
        if self._tail_dirty:
            os.ftruncate(self._fd, self.committed)
            self._tail_dirty = False
        done = 0
        try:
            with memoryview(self._pending) as view:
                while done < len(view):
                    written = os.pwrite(self._fd, view[done:], self.committed + done)
                    if written <= 0:  # (not seen for regular files; never spin)
                        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
                    done += written
        except OSError:
            if done:
                try:
                    os.ftruncate(self._fd, self.committed)
                except OSError:  # tried again before the next write
                    self._tail_dirty = True
            raise
        self.committed += done
        del self._pending[:]


class TimingLog:
    """Append-only MCAP log of ``AccelTiming`` records (and of messages on the
    ``extra_topics``, topic -> type name); thread-safe. ``records``: records in the
    file; ``held``: records waiting in memory for disk space; ``dropped``: records
    lost because ``hold_bytes`` were already waiting. ``notify(text)`` (default: stderr)
    hears when writing fails and when it works again."""

    def __init__(self, path: str | os.PathLike, topic: str = DEFAULT_TOPIC,
                 extra_topics: Mapping[str, str] | None = None,
                 qos: Mapping[str, QoSProfile] | None = None,
                 hold_bytes: int = HOLD_BYTES, notify: Callable[[str], None] | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # 'x': never overwrite an earlier log
        self._file = open(self.path, "xb", buffering=0)  # noqa: SIM115 - closed in close()
        self._stream = _StagedFile(self._file.fileno())
        self._lock = threading.Lock()
        self._closed = False
        self.records = 0
        self.held = 0
        self.dropped = 0
        self._sequence = 0
        self._failing: OSError | None = None  # the error of the first failed write
        self.hold_bytes = hold_bytes
        self._notify = notify or (lambda text: print(f"[timing_log] {text}", file=sys.stderr,
                                                     flush=True))
        self._qos = {topic: TIMING_QOS, **(qos or {})}
        try:
            self._start({topic: TIMING_TYPE, **(extra_topics or {})})
            self._stream.commit()
        except BaseException:  # e.g. a full disk: do not leave the file open
            self._file.close()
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
        """Append one ``AccelTiming`` (a message object) and write it to the OS;
        ``TimingLogError`` if it is not in the file (held or dropped)."""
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
            if self._stream.pending >= self.hold_bytes:
                # retry first: the disk may have space again
                self._commit_held()
                if self._stream.pending >= self.hold_bytes:
                    self.dropped += 1
                    raise TimingLogError(
                        f"the timing log {self.path} cannot be written ({self._failing}) "
                        f"and {self.held} records ({self._stream.pending / 1024:.0f} kB) "
                        f"already wait in memory: this record is dropped ({self.dropped} "
                        f"dropped so far)")
            self._writer.write(channel, stamp_ns, data, sequence=self._sequence)
            self._writer.flush()  # finishes the chunk and its index (into memory)
            self._sequence += 1
            self.held += 1
            if not self._commit_held():
                raise TimingLogError(
                    f"the timing log {self.path} cannot be written ({self._failing}); the "
                    f"record waits in memory with {self.held - 1} others "
                    f"({self._stream.pending / 1024:.1f} kB) and is written when there is "
                    f"space again")

    def _commit_held(self) -> bool:
        """Write what waits in memory; True when the file is up to date."""
        try:
            self._stream.commit()
        except OSError as exc:
            if self._failing is None:
                self._failing = exc
                self._notify(f"the timing log {self.path} cannot be written ({exc}) after "
                             f"{self.records} records; holding new records in memory (up to "
                             f"{self.hold_bytes / 1024:.0f} kB) and retrying with each one")
            return False
        if self._failing is not None:
            self._notify(f"the timing log {self.path} is written again: {self.held} records "
                         f"held in memory are in the file ({self.records + self.held} "
                         f"records; {self.dropped} dropped while it could not be written)")
            self._failing = None
        self.records += self.held
        self.held = 0
        return True

    def close(self) -> None:
        """Write what is held, the summary and the footer, and close the file; safe to
        repeat. An OSError if that fails: the records in the file are then readable and
        ``--recover`` finishes it."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            try:
                if not self._commit_held():
                    lost, self.held = self.held, 0
                    raise TimingLogError(
                        f"{self._failing}; {lost} records held in memory are lost, "
                        f"{self.dropped} were dropped before") from self._failing
                self._writer.finish()
                self._stream.commit()
            finally:
                self._file.close()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# ----------------------------------------------------------------- reading

# records of a data section the walker knows (anything else means damage)
_DATA_OPCODES = {Opcode.HEADER, Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE, Opcode.CHUNK,
                 Opcode.MESSAGE_INDEX, Opcode.ATTACHMENT, Opcode.METADATA, Opcode.DATA_END}


def _chunk_records(body: bytes) -> list:
    """The schemas, channels and messages of a chunk record's body; raises unless the
    chunk parses and its CRC (when it has one) checks."""
    chunk = Chunk.read(ReadDataStream(BytesIO(body)))
    return breakup_chunk(chunk, validate_crc=True)


def _next_chunk(data, start: int) -> int | None:
    """The offset of the next chunk at or after ``start`` whose CRC checks, or None."""
    size = len(data)
    at = data.find(bytes([Opcode.CHUNK]), start)
    while at != -1:
        if at + 9 <= size:
            length = int.from_bytes(data[at + 1:at + 9], "little")
            if at + 9 + length <= size:
                body = data[at + 9:at + 9 + length]
                try:
                    chunk = Chunk.read(ReadDataStream(BytesIO(body)))
                    if chunk.uncompressed_crc != 0:  # only a CRC tells a chunk from noise
                        breakup_chunk(chunk, validate_crc=True)
                        return at
                except Exception:  # noqa: BLE001 - not a chunk: keep looking
                    pass
        at = data.find(bytes([Opcode.CHUNK]), at + 1)
    return None


def iter_records(path: str | os.PathLike, gaps: list | None = None,
                 ) -> Iterator[tuple[Schema, Channel, Message]]:
    """Stream the messages of a log, finished, cut short by a crash (records after the
    cut are simply absent) or damaged in the middle (the next chunk whose CRC checks is
    found and read on). ``gaps`` (a list) receives ``(start, end)`` of each stretch of
    bytes that is not a record."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    with open(path, "rb") as stream:
        if os.fstat(stream.fileno()).st_size <= len(MCAP0_MAGIC):
            return
        data = mmap.mmap(stream.fileno(), 0, access=mmap.ACCESS_READ)
    try:
        if data[:len(MCAP0_MAGIC)] != MCAP0_MAGIC:
            return  # not an MCAP file
        at, size = len(MCAP0_MAGIC), len(data)
        unchecked = None  # start of the last record taken on its length alone
        while at + 9 <= size:
            opcode = data[at]
            end = at + 9 + int.from_bytes(data[at + 1:at + 9], "little")
            found = None
            if opcode in _DATA_OPCODES and end <= size:
                body = data[at + 9:end]
                try:
                    if opcode == Opcode.CHUNK:
                        found = _chunk_records(body)
                    elif opcode == Opcode.SCHEMA:
                        found = [Schema.read(ReadDataStream(BytesIO(body)))]
                    elif opcode == Opcode.CHANNEL:
                        found = [Channel.read(ReadDataStream(BytesIO(body)))]
                    elif opcode == Opcode.MESSAGE:
                        found = [Message.read(ReadDataStream(BytesIO(body)), len(body))]
                    else:
                        found = []
                except Exception:  # noqa: BLE001 - damaged: search on below
                    found = None
            if found is None:
                # a record skipped on its length alone may have been the damaged one
                start = (unchecked if unchecked is not None else at) + 1
                resume = _next_chunk(data, start)
                if gaps is not None:  # (from the skipped record if the chunk is in it)
                    first = at if resume is None or resume >= at else start - 1
                    gaps.append((first, size if resume is None else resume))
                if resume is None:
                    return
                at, unchecked = resume, None
                continue
            for record in found:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message) and record.channel_id in channels:
                    channel = channels[record.channel_id]
                    yield schemas.get(channel.schema_id), channel, record
            if opcode == Opcode.DATA_END:
                return  # the summary repeats what the data section held
            unchecked = at if opcode in (Opcode.MESSAGE_INDEX, Opcode.ATTACHMENT,
                                         Opcode.METADATA, Opcode.HEADER) else None
            at = end
    finally:
        data.close()


def recover(path: str | os.PathLike, out: str | os.PathLike, gaps: list | None = None) -> int:
    """Rewrite the readable records of ``path`` into a finished log ``out`` (past any
    damaged stretch, see ``iter_records``); returns how many records were saved."""
    writer = None
    count = 0
    with open(out, "xb") as stream:
        channel_ids: dict[int, int] = {}
        for schema, channel, message in iter_records(path, gaps):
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
        # NaN: validation was off, nothing was compared (AccelTiming.msg)
        err = "-" if math.isnan(t.max_abs_error) else f"{t.max_abs_error:.2e}"
        print(f"{t.request_id:>5} {t.backend:<12} {'y' if t.success else 'n':<3} "
              f"{t.state_dim_in:>4} {t.num_features:>3} {t.total_cycles:>10} "
              f"{cols:>7} {skip:>4} "
              f"{t.fpga_time_s * 1e3:>9.3f} {t.link_time_s * 1e3:>9.3f} "
              f"{t.device_time_s * 1e3:>9.3f} {t.backend_wall_s * 1e3:>10.3f} "
              f"{t.service_wall_s * 1e3:>10.3f} {err:>9}")
    sources = sorted({t.clock_source for t in rows if t.clock_source})
    for source in sources:
        print(f"clock: {source}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Read or recover a cov_accel timing log.")
    parser.add_argument("path")
    parser.add_argument("--recover", metavar="OUT",
                        help="rebuild a log a crash or a full disk left unfinished into OUT "
                             "(records after a damaged stretch are kept)")
    args = parser.parse_args(argv)
    if args.recover:
        gaps: list = []
        count = recover(args.path, args.recover, gaps)
        print(f"recovered {count} records into {args.recover}")
        for start, end in gaps:
            print(f"skipped {end - start} bytes at offset {start} that are not a record "
                  f"(a cut tail or a partial write)")
        return 0
    try:
        _print_table(args.path)
    except BrokenPipeError:  # piped into head
        sys.stderr.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
