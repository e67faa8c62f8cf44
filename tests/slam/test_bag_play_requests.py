"""The committed bags carry what `ros2 bag play --publish-service-requests` (Jazzy) needs to
replay their requests into a live service, checked the way rosbag2's player reads them
(rosbag2_transport player.cpp / player_service_client.cpp, rosbag2_cpp service_utils.cpp,
Jazzy branch), independently of our bag reader:

* the topic is a service-event topic: its name ends with ``/_service_event`` and its type
  (metadata.yaml and the MCAP schema name, where rosbag2's MCAP storage takes it from)
  contains ``/srv/`` and ends with ``_Event``; the service the player's generic client
  calls is the name without the suffix, its type the type without ``_Event``;
* every request event deserialises as the installed ``_Event`` type, whose three members
  are ``info``, ``request`` (a sequence) and ``response`` (the player checks that shape);
  a response event deserialises too, or, in a bag recorded with an older ``AccelTiming``
  (the committed bags: before ``dv_cols``), does not: the player then logs "Failed to
  deserialize service event message" and skips it, as it skips every response event
  (player.cpp ``publish_message``), so the requests still all go out;
* with the default ``--service-requests-source service_introspection`` the player sends
  the request of each ``REQUEST_RECEIVED`` event that holds one (introspection
  ``contents``: a request sequence of length 1); response events are skipped. Here every
  call has exactly one such event, in log-time order, whose request is a valid job.
  (``client_gid`` only names the client in a warning of the Jazzy player; the
  ``sequence_number`` is not used by it. Both are present and pair each request with
  its response, which ``cov_accel_replay`` uses.)
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from conftest import BAGS

from cov_accel_node.conversions import as_numpy
from fpga_sim import validate_request

SERVICE = "/cov_accel/compute_covariance"
SUFFIX = "/_service_event"
REQUEST_RECEIVED, RESPONSE_SENT = 1, 2  # service_msgs/msg/ServiceEventInfo


def _events(bag):
    """(topic, schema name, log time, CDR) of every message, read with the mcap library."""
    from mcap.reader import make_reader

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    out = []
    for rel in meta["relative_file_paths"]:
        with open(bag / rel, "rb") as stream:
            for schema, channel, message in make_reader(stream).iter_messages(
                    log_time_order=True):
                out.append((channel.topic, schema.name, message.log_time, message.data))
    return meta, out


def _older_layout(bag) -> bool:
    """True when the bag's AccelTiming lacks fields the installed one has."""
    from mcap.reader import make_reader

    from cov_accel_node.bags.bag_io import check_schema

    (path,) = bag.glob("*.mcap")
    with open(path, "rb") as stream:
        schemas = list(make_reader(stream).get_summary().schemas.values())
    return any(check_schema(s.name, s.encoding, s.data) for s in schemas)


@pytest.mark.parametrize("bag", BAGS, ids=[b.name for b in BAGS])
def test_bag_replays_with_publish_service_requests(bag):
    from cov_accel_msgs.srv import ComputeCovariance
    from rclpy.serialization import deserialize_message
    from service_msgs.msg import ServiceEventInfo

    meta, messages = _events(bag)
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"]
              for t in meta["topics_with_message_count"]}
    event_topic = SERVICE + SUFFIX
    assert topics == {event_topic: "cov_accel_msgs/srv/ComputeCovariance_Event"}
    for name, type_name in topics.items():
        # rosbag2_cpp::is_service_event_topic, and the names the player derives
        assert name.endswith(SUFFIX) and len(name) > len(SUFFIX)
        assert "/srv/" in type_name and type_name.endswith("_Event")
        assert name[: -len(SUFFIX)] == SERVICE
        assert type_name[: -len("_Event")] == "cov_accel_msgs/srv/ComputeCovariance"
    assert {(t, s) for t, s, _, _ in messages} == {(event_topic, topics[event_topic])}
    # the shape PlayerServiceClient checks: info, request[<=1], response[<=1]
    fields = ComputeCovariance.Event.get_fields_and_field_types()
    assert list(fields) == ["info", "request", "response"]
    assert fields["request"].startswith("sequence<") and fields["request"].endswith(", 1>")

    requests, responses, keys, times = [], 0, [], []
    older = _older_layout(bag)
    for _, _, log_time, data in messages:
        # the ServiceEventInfo leads the message (the player's get_msg_event_type)
        kind = deserialize_message(data, ServiceEventInfo).event_type
        if kind == RESPONSE_SENT:
            responses += 1
            try:
                deserialize_message(data, ComputeCovariance.Event)
            except Exception:  # noqa: BLE001 - rclpy's RMWError
                assert older, "a response event of the installed layout does not decode"
            continue
        event = deserialize_message(data, ComputeCovariance.Event)
        assert event.info.event_type == kind
        assert kind == REQUEST_RECEIVED, f"unexpected event type {kind}"
        assert len(event.request) == 1, "a request event without contents (metadata only)"
        requests.append(event.request[0])
        keys.append((bytes(event.info.client_gid), event.info.sequence_number))
        times.append(log_time)
    assert len(requests) == meta["message_count"] // 2 == responses > 0
    assert times == sorted(times)
    assert len(set(keys)) == len(keys) and all(any(gid) for gid, _ in keys)
    for req in requests:  # what the live service will be asked: valid jobs
        job = validate_request(int(req.state_dim), as_numpy(req.p), int(req.num_features),
                               as_numpy(req.dydxv), as_numpy(req.dydhd), as_numpy(req.padd))
        assert job.num_features >= 1 and np.isfinite(job.P).all()
