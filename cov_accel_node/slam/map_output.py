"""What the SLAM demo shows of its map, frame by frame: publishes the map markers and the
camera pose (``slam.markers``), records them with the service events and the timing into
a rosbag2 bag (``--record DIR``, ``bags.bag_io.ServiceBagWriter``: the MCAP layout of
rosbag2 Jazzy), and keeps what the end-of-run PNG (``slam.plot``) draws.

Service events: with a node, the real ones, taken raw from
``/cov_accel/compute_covariance/_service_event`` (the node's introspection must be
``contents``; a launched node has it); with ``--direct`` there is no service, and the
events are made here from each request and response (REQUEST_RECEIVED, RESPONSE_SENT,
client gid ``cov_accel_direct``), so the bag holds the same topics either way.
The timing is each response's ``AccelTiming``, on ``/cov_accel/timing`` as the node
publishes it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cov_accel_node.slam import markers
from cov_accel_node.slam.map_geometry import MapFeatureView, feature_views
from fpga_sim.shapes import CAMERA_STATE

EVENT_TOPIC = "/cov_accel/compute_covariance/_service_event"
EVENT_TYPE = "cov_accel_msgs/srv/ComputeCovariance_Event"
TIMING_TOPIC = "/cov_accel/timing"
TIMING_TYPE = "cov_accel_msgs/msg/AccelTiming"
DIRECT_GID = b"cov_accel_direct"  # 16 bytes: the client gid of --direct's events
REQUEST_RECEIVED, RESPONSE_SENT = 1, 2  # service_msgs/msg/ServiceEventInfo


def _qos():
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST)


@dataclass
class FrameRecord:
    """One frame, for the PNG."""

    frame: int
    state_dim: int
    new_features: int
    latency_s: float = float("nan")
    total_cycles: int = 0
    compute_cycles: int = 0


@dataclass
class MapHistory:
    """What the PNG draws: per frame records, the estimated and true camera paths and the
    last frame's features."""

    frames: list[FrameRecord] = field(default_factory=list)
    estimated: list[np.ndarray] = field(default_factory=list)
    truth: list[np.ndarray] = field(default_factory=list)
    views: list[MapFeatureView] = field(default_factory=list)
    backend: str = ""


class MapOutput:
    """``on_answer`` and ``on_frame`` hooks of ``slam.run.run_slam``; ``close()`` at the end.

    ``node``: an rclpy node to publish from (None: no publishing, e.g. ``--direct``);
    ``record_dir``: the bag folder to write (None: no bag); ``direct``: make the service
    events here (no node to take them from)."""

    def __init__(self, node=None, record_dir: str | Path | None = None, direct: bool = False,
                 custom_data: dict | None = None):
        self.node = node
        self.direct = direct
        self.history = MapHistory()
        self.writer = None
        self.events_seen = 0
        self._requests = 0
        self._map_pub = self._pose_pub = None
        if node is not None:
            from geometry_msgs.msg import PoseStamped
            from visualization_msgs.msg import MarkerArray

            self._map_pub = node.create_publisher(MarkerArray, markers.MAP_TOPIC, _qos())
            self._pose_pub = node.create_publisher(PoseStamped, markers.POSE_TOPIC, _qos())
        if record_dir is not None:
            self._open_bag(Path(record_dir), custom_data or {})

    # -- the bag -------------------------------------------------------------------
    def _open_bag(self, path: Path, custom_data: dict) -> None:
        from cov_accel_node.bags.bag_io import ServiceBagWriter
        from cov_accel_node.timing_log import TIMING_QOS

        event_qos = [_qos()]
        if self.node is not None:  # the QoS the node's event publisher offers
            self._wait_for_event_publisher()
            offered = self.node.get_publishers_info_by_topic(EVENT_TOPIC)
            event_qos = [info.qos_profile for info in offered]
        self.writer = ServiceBagWriter(path)
        self.writer.add_topic(markers.MAP_TOPIC, markers.MAP_TYPE, [_qos()])
        self.writer.add_topic(markers.POSE_TOPIC, markers.POSE_TYPE, [_qos()])
        self.writer.add_topic(EVENT_TOPIC, EVENT_TYPE, event_qos)
        self.writer.add_topic(TIMING_TOPIC, TIMING_TYPE, [TIMING_QOS])
        for key, value in custom_data.items():
            self.writer.set_custom_data(key, value)
        self.writer.set_custom_data("cov_accel.service_events",
                                    "made by the demo (--direct)" if self.direct
                                    else "recorded from the node")
        if self.node is not None:
            from cov_accel_msgs.srv import ComputeCovariance
            from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                             reliability=ReliabilityPolicy.RELIABLE)
            self.node.create_subscription(ComputeCovariance.Event, EVENT_TOPIC,
                                          self._on_event, qos, raw=True)

    def _wait_for_event_publisher(self, timeout_s: float = 10.0) -> None:
        deadline = time.monotonic() + timeout_s
        while not self.node.get_publishers_info_by_topic(EVENT_TOPIC):
            if time.monotonic() > deadline:
                raise RuntimeError(f"nobody publishes {EVENT_TOPIC}: the node's introspection "
                                   f"must be 'contents' to record its service events")
            time.sleep(0.1)

    def _on_event(self, data: bytes) -> None:
        self.writer.write(EVENT_TOPIC, time.time_ns(), data)
        self.events_seen += 1

    def _write(self, topic: str, msg, stamp_ns: int) -> None:
        from rclpy.serialization import serialize_message

        self.writer.write(topic, stamp_ns, serialize_message(msg))

    def _made_events(self, request, response, stamp_ns: int) -> None:
        from cov_accel_msgs.srv import ComputeCovariance

        self._requests += 1
        for kind, field_name, payload in ((REQUEST_RECEIVED, "request", request),
                                          (RESPONSE_SENT, "response", response)):
            event = ComputeCovariance.Event()
            event.info.event_type = kind
            event.info.stamp = markers._stamp(stamp_ns)
            event.info.client_gid = list(DIRECT_GID)
            event.info.sequence_number = self._requests
            setattr(event, field_name, [payload])
            self._write(EVENT_TOPIC, event, stamp_ns)
            self.events_seen += 1

    # -- the hooks -------------------------------------------------------------------
    def on_answer(self, frame: int, request, response) -> None:
        now = time.time_ns()
        if self.writer is not None:
            if self.direct:
                self._made_events(request, response, now)
            self._write(TIMING_TOPIC, response.timing, now)
        self.history.backend = str(response.timing.backend)

    def on_frame(self, frame: int, slam, answer) -> None:
        now = time.time_ns()
        x, P = slam.x, slam.P
        position, q = x[0:3].copy(), x[3:7].copy()
        self.history.estimated.append(position)
        self.history.truth.append(slam.world.pose(frame * slam.cfg.dt)[0:3])
        new = sum(1 for f in slam.features if f.born == frame) if answer is not None else 0
        record = FrameRecord(frame, slam.state_dim, new)
        if answer is not None:
            record.latency_s = answer.latency_s
            record.total_cycles = answer.total_cycles
            record.compute_cycles = answer.compute_cycles
        self.history.frames.append(record)
        views = feature_views(x, P, [f.point_id for f in slam.features],
                              [f.born for f in slam.features], frame)
        self.history.views = views
        assert x.shape[0] == CAMERA_STATE + 6 * len(slam.features)
        if self._map_pub is None and self.writer is None:
            return
        array = markers.map_markers(views, np.array(self.history.estimated), position, q, now)
        pose = markers.camera_pose(position, q, now)
        if self._map_pub is not None:
            self._map_pub.publish(array)
            self._pose_pub.publish(pose)
        if self.writer is not None:
            self._write(markers.MAP_TOPIC, array, now)
            self._write(markers.POSE_TOPIC, pose, now)

    def close(self, spin=None, expected_events: int | None = None,
              timeout_s: float = 10.0) -> None:
        """Finish the bag; ``spin(timeout)`` takes late service events until
        ``expected_events`` have arrived (or the timeout)."""
        if self.writer is None:
            return
        if spin is not None and expected_events is not None:
            deadline = time.monotonic() + timeout_s
            while self.events_seen < expected_events and time.monotonic() < deadline:
                spin(0.1)
        self.writer.close()
