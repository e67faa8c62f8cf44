"""An MCAP file as rosbag2 Jazzy's MCAP storage writes it, for the timing log and the bags.

* profile ``ros2``; per type one schema, named by the type, encoding ``ros2msg``, text
  ``cov_accel_node.interfaces.rosbag2_definition`` (a service-event topic's schema is
  the service); per topic one channel, encoding ``cdr``, metadata
  ``offered_qos_profiles`` (rosbag2's YAML, ``rosbag2_yaml``) and ``topic_type_hash``;
* every schema and channel is written in the data section outside the chunks as soon as
  the topic is added: the python writer would put it only into the chunk of the topic's
  first message, and a topic without messages would then exist only in the summary (what
  `mcap doctor` rejects). The same records go to the writer, for its summary (its next
  chunk repeats them, identical, which MCAP allows);
* at ``finish``, the ``rosbag2`` metadata record (``serialized_metadata``: the bag
  metadata rosbag2 writes at close), then the summary.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import BinaryIO

from mcap.data_stream import RecordBuilder
from mcap.records import Channel, Schema
from mcap.writer import CompressionType, IndexType, Writer

from cov_accel_node.bags import rosbag2_yaml
from cov_accel_node.interfaces import normalize_type, rosbag2_definition, type_hash


class Rosbag2McapWriter:
    """Write one MCAP file of a rosbag2 bag (or a single-file log) to ``stream``."""

    def __init__(self, stream: BinaryIO, file_name: str, *, library: str,
                 compression: CompressionType = CompressionType.NONE,
                 chunk_size: int = 768 * 1024):
        self._stream = stream
        self.file_name = file_name
        self._writer = Writer(stream, chunk_size=chunk_size, compression=compression,
                              index_types=IndexType.ALL, enable_crcs=True)
        self._writer.start(profile="ros2", library=library)
        self._schema_ids: dict[str, int] = {}
        self.channels: dict[str, int] = {}
        self.topics: dict[int, dict] = {}
        self.first_ns: int | None = None
        self.last_ns: int | None = None

    def add_topic(self, topic: str, type_name: str, qos_profiles: Iterable = ()) -> int:
        """Schema (once per type) and channel of a topic; returns the channel id."""
        type_name = normalize_type(type_name)
        if topic in self.channels:
            return self.channels[topic]
        self._writer.flush()  # the chunk in progress, so the records below follow it
        direct = RecordBuilder()
        if type_name not in self._schema_ids:
            data = rosbag2_definition(type_name).encode()
            schema_id = self._writer.register_schema(type_name, "ros2msg", data)
            Schema(id=schema_id, name=type_name, encoding="ros2msg", data=data).write(direct)
            self._schema_ids[type_name] = schema_id
        qos = list(qos_profiles)
        digest = type_hash(type_name)
        metadata = {"offered_qos_profiles": rosbag2_yaml.offered_qos_profiles(qos),
                    "topic_type_hash": digest}
        channel_id = self._writer.register_channel(topic, "cdr", self._schema_ids[type_name],
                                                   metadata)
        Channel(id=channel_id, topic=topic, message_encoding="cdr",
                schema_id=self._schema_ids[type_name], metadata=metadata).write(direct)
        self._stream.write(direct.end())
        self.channels[topic] = channel_id
        self.topics[channel_id] = {"name": topic, "type": type_name, "qos": qos,
                                   "type_hash": digest, "message_count": 0}
        return channel_id

    def write(self, channel_id: int, log_time_ns: int, data: bytes,
              publish_time_ns: int | None = None, sequence: int = 0) -> None:
        log_time_ns = int(log_time_ns)
        self._writer.add_message(channel_id, log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns if publish_time_ns is None
                                 else int(publish_time_ns), sequence=sequence)
        self.topics[channel_id]["message_count"] += 1
        self.first_ns = log_time_ns if self.first_ns is None else min(self.first_ns,
                                                                      log_time_ns)
        self.last_ns = log_time_ns if self.last_ns is None else max(self.last_ns, log_time_ns)

    def flush(self) -> None:
        """Finish the chunk in progress (with its message index) and flush the stream."""
        self._writer.flush()

    def bag_metadata(self, custom_data: Mapping[str, str] | None = None) -> dict:
        return rosbag2_yaml.bag_metadata(file_name=self.file_name,
                                         topics=list(self.topics.values()),
                                         start_ns=self.first_ns, end_ns=self.last_ns,
                                         custom_data=custom_data)

    def finish(self, custom_data: Mapping[str, str] | None = None) -> dict:
        """The ``rosbag2`` metadata record, the summary and the footer; returns the bag
        metadata (what metadata.yaml holds)."""
        metadata = self.bag_metadata(custom_data)
        self._writer.add_metadata(rosbag2_yaml.METADATA_RECORD, {
            rosbag2_yaml.METADATA_KEY: rosbag2_yaml.dump(metadata)})
        self._writer.finish()
        return metadata
