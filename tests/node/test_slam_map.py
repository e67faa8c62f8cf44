"""The SLAM demo's map made visible (issue 16, item 7), without a ROS graph:

* the geometry (``slam.map_geometry``): the inverse-depth -> point Jacobian against central
  differences, the 3-sigma ellipsoid's semi-axes against numpy's eigenvalues of the mapped
  3x3 covariance (computed here from the state with a Jacobian of our own), its
  orientation from the eigenvectors (the quaternion rotates x, y, z onto them);
* the markers of every frame of a short run (count, ids, types, the ellipsoid scale);
* ``cov_accel_slam_demo --direct --record DIR``: the bag reads with ``rosbags`` and with
  ``mcap`` (+ mcap_ros2's decoder, which parses the schema text as Foxglove does), its
  schemas are rosbag2's (the transcription of ``test_rosbag2_layout``), it is
  doctor-clean, and the PNG is written.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from test_rosbag2_layout import _check_mcap

from cov_accel_node.client import DirectCaller
from cov_accel_node.slam import demo, markers
from cov_accel_node.slam import map_geometry as geo
from cov_accel_node.slam.ekf import SlamConfig
from cov_accel_node.slam.map_output import (
    EVENT_TOPIC,
    EVENT_TYPE,
    TIMING_TOPIC,
    TIMING_TYPE,
)
from cov_accel_node.slam.run import run_slam
from fpga_sim.shapes import CAMERA_STATE

SMALL = ["--frames", "6", "--features", "3", "--max-state", "49", "--update-features", "4",
         "--rate", "0", "--quiet", "--backend", "golden"]


def own_point(y):
    """p = r + m(theta, phi) / rho, written out here (not the module's)."""
    x0, y0, z0, theta, phi, rho = y
    m = np.array([np.cos(phi) * np.sin(theta), -np.sin(phi), np.cos(phi) * np.cos(theta)])
    return np.array([x0, y0, z0]) + m / rho


def own_jacobian(y, h=1e-6):
    y = np.asarray(y, dtype=np.float64)
    cols = []
    for i in range(6):
        e = np.zeros(6)
        e[i] = h * max(1.0, abs(y[i]))
        cols.append((own_point(y + e) - own_point(y - e)) / (2 * e[i]))
    return np.stack(cols, axis=1)


def random_feature(rng):
    y = np.array([*rng.normal(0, 1, 3), rng.uniform(-1, 1), rng.uniform(-0.6, 0.6),
                  rng.uniform(0.05, 2.0)])
    A = rng.normal(0, 0.1, (6, 6))
    return y, A @ A.T + np.eye(6) * 1e-4


def test_point_and_jacobian():
    rng = np.random.default_rng(0)
    for _ in range(20):
        y, _ = random_feature(rng)
        assert np.allclose(geo.point_of(y)[0], own_point(y), rtol=0, atol=1e-12)
        J = geo.point_jacobian(y)
        assert np.allclose(J, own_jacobian(y), rtol=1e-6, atol=1e-6)


def test_ellipsoid_axes_and_orientation():
    rng = np.random.default_rng(1)
    for _ in range(20):
        y, P6 = random_feature(rng)
        J = own_jacobian(y)
        C = J @ P6 @ J.T
        e = geo.ellipsoid(own_point(y), geo.point_covariance(y, P6))
        values, vectors = np.linalg.eigh(C)
        assert np.allclose(e.semi_axes, 3.0 * np.sqrt(values), rtol=1e-5)
        R = geo.matrix_from_quaternion(e.orientation)
        assert np.isclose(np.linalg.det(R), 1.0)
        assert np.allclose(R, e.axes, atol=1e-12)
        for k in range(3):  # the quaternion takes axis k onto eigenvector k (up to sign)
            assert abs(abs(R[:, k] @ vectors[:, k]) - 1.0) < 1e-6
        # the ellipsoid's shape matrix is C: R diag((semi/3)^2) R'
        assert np.allclose(R @ np.diag((e.semi_axes / 3) ** 2) @ R.T, C,
                           rtol=1e-5, atol=1e-10 * np.max(np.abs(C)))


def test_quaternion_round_trip_and_arrow():
    rng = np.random.default_rng(2)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        q = q if q[0] >= 0 else -q
        assert np.allclose(geo.quaternion_from_matrix(geo.matrix_from_quaternion(q)), q,
                           atol=1e-12)
        # the arrow (along its +x) points along the camera's +z, in the world
        arrow = geo.matrix_from_quaternion(geo.camera_arrow_orientation(q))
        assert np.allclose(arrow[:, 0], geo.matrix_from_quaternion(q)[:, 2], atol=1e-12)


def test_markers_per_frame():
    from visualization_msgs.msg import Marker

    config = SlamConfig(frames=8, features_per_frame=3, max_state=49, update_features=4, seed=3)
    frames = []

    def on_frame(frame, slam, answer):
        views = geo.feature_views(slam.x, slam.P, [f.point_id for f in slam.features],
                                  [f.born for f in slam.features], frame)
        trajectory = np.array([slam.x[0:3]] * (frame + 1))
        array = markers.map_markers(views, trajectory, slam.x[0:3], slam.x[3:7],
                                    1_000_000_000 * frame)
        frames.append((frame, slam.x.copy(), slam.P.copy(), list(slam.features), array))

    caller = DirectCaller("golden")
    try:
        stats = run_slam(config, caller, on_frame=on_frame)
    finally:
        caller.close()
    assert stats["ok"] and len(frames) == config.frames
    for frame, x, P, features, array in frames:
        ms = array.markers
        assert ms[0].action == Marker.DELETEALL
        drawn = [(k, f) for k, f in enumerate(features)
                 if x[CAMERA_STATE + 6 * k + 5] >= geo.MIN_RHO]
        assert len(ms) == 1 + len(drawn) + 2
        feats = ms[1:-2]
        assert [m.id for m in feats] == [f.point_id for _, f in drawn]
        assert len({m.id for m in feats}) == len(feats)
        assert all(m.ns == "features" and m.type == Marker.SPHERE and m.action == Marker.ADD
                   for m in feats)
        for m, (k, _) in zip(feats, drawn, strict=True):
            s = CAMERA_STATE + 6 * k
            J = own_jacobian(x[s:s + 6])
            C = J @ P[s:s + 6, s:s + 6] @ J.T
            semi = 3.0 * np.sqrt(np.clip(np.linalg.eigvalsh(C), 0, None))
            assert np.allclose([m.scale.x, m.scale.y, m.scale.z], 2 * semi, rtol=1e-4)
            assert np.allclose([m.pose.position.x, m.pose.position.y, m.pose.position.z],
                               own_point(x[s:s + 6]), atol=1e-9)
            assert m.header.frame_id == "world" and m.header.stamp.sec == frame
        line, arrow = ms[-2], ms[-1]
        assert (line.ns, line.id, line.type) == ("trajectory", 0, Marker.LINE_STRIP)
        assert len(line.points) == frame + 1
        assert (arrow.ns, arrow.id, arrow.type) == ("camera", 0, Marker.ARROW)
    assert max(len(a.markers) for *_, a in frames) > 3  # features were drawn


def test_record_direct(tmp_path, capsys):
    bag = tmp_path / "slam_bag"
    png = tmp_path / "map.png"
    assert demo.main(SMALL + ["--direct", "--record", str(bag), "--png", str(png),
                              "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["ok"] and stats["png"] == str(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    requests, frames = stats["requests"], stats["frames"]
    topics = {markers.MAP_TOPIC: markers.MAP_TYPE, markers.POSE_TOPIC: markers.POSE_TYPE,
              EVENT_TOPIC: EVENT_TYPE, TIMING_TOPIC: TIMING_TYPE}
    counts = {markers.MAP_TOPIC: frames, markers.POSE_TOPIC: frames,
              EVENT_TOPIC: 2 * requests, TIMING_TOPIC: requests}

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["relative_file_paths"] == ["slam_bag_0.mcap"] and info["ros_distro"] == "jazzy"
    assert {t["topic_metadata"]["name"]: t["message_count"]
            for t in info["topics_with_message_count"]} == counts
    _check_mcap(bag / "slam_bag_0.mcap", topics)  # rosbag2's schemas, QoS, doctor-clean

    # rosbags: the message types parsed from the stored schema text (the event topic's
    # SRV: form it cannot parse: from the installed files, as tests/slam/test_bags.py)
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    from rosbags.typesys.msg import normalize_msgtype

    from cov_accel_node.interfaces import ros2msg_definition

    store = get_typestore(Stores.EMPTY)
    seen = dict.fromkeys(topics, 0)
    with Reader(bag) as reader:
        for conn in reader.connections:
            text = (ros2msg_definition(conn.msgtype) if conn.topic == EVENT_TOPIC
                    else conn.msgdef.data)
            store.register(get_types_from_msg(text, conn.msgtype))
        for conn, _, raw in reader.messages():
            msg = store.deserialize_cdr(raw, normalize_msgtype(conn.msgtype))
            seen[conn.topic] += 1
            if conn.topic == markers.MAP_TOPIC:
                assert msg.markers[0].action == 3 and msg.markers[-1].type == 0  # ARROW
            elif conn.topic == EVENT_TOPIC:
                assert bytes(msg.info.client_gid) == b"cov_accel_direct"
                assert msg.info.event_type in (1, 2)
    assert seen == counts

    # mcap with mcap_ros2's decoder (it parses the ros2msg schema text)
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    seen = dict.fromkeys(topics, 0)
    with open(bag / "slam_bag_0.mcap", "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()], validate_crcs=True)
        for _, channel, _ in reader.iter_messages():
            seen[channel.topic] += 1
        stream.seek(0)
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=[markers.MAP_TOPIC, markers.POSE_TOPIC, TIMING_TOPIC]):
            if channel.topic == markers.POSE_TOPIC:
                assert msg.header.frame_id == "world"
                assert abs(sum(getattr(msg.pose.orientation, a) ** 2 for a in "xyzw") - 1) < 1e-9
            elif channel.topic == TIMING_TOPIC:
                assert msg.backend == "golden" and msg.total_cycles > 0
    assert seen == counts


def test_foxglove_layout_uses_the_recorded_topics():
    """docs/foxglove_slam_layout.json: panels and split tree consistent, and every topic it
    shows is one ``--record`` writes."""
    from pathlib import Path

    layout = json.loads((Path(__file__).parents[2] / "docs" / "foxglove_slam_layout.json")
                        .read_text())
    recorded = {markers.MAP_TOPIC, markers.POSE_TOPIC, EVENT_TOPIC, TIMING_TOPIC}
    panels = layout["configById"]

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(
            node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)
    used = set()
    for panel_id, config in panels.items():
        kind = panel_id.split("!")[0]
        if kind == "3D":
            used |= set(config["topics"])
            assert config["followTf"] == markers.FRAME_ID
        elif kind == "Plot":
            used |= {p["value"].split(".")[0] for p in config["paths"]}
        elif kind == "RawMessages":
            used.add(config["topicPath"])
    assert used and used <= recorded
    assert {markers.MAP_TOPIC, TIMING_TOPIC} <= used


def test_record_refuses_an_existing_folder(tmp_path):
    with pytest.raises(SystemExit, match="exists"):
        demo.main(SMALL + ["--direct", "--record", str(tmp_path), "--png", "none"])
