"""4 clients x 10 requests at once, all answered correctly (golden, and rtl once
``fpga_sim.Coprocessor`` imports); then SIGINT: the node exits 0, its MCAP timing
log opens with the mcap reader and with rosbags and holds one record per request,
and none of the node's child processes is left."""

from __future__ import annotations

import signal
import threading
from pathlib import Path

import numpy as np
import pytest
from cov_accel_msgs.srv import ComputeCovariance
from node_harness import alive, bits_equal, connect, descendants

from cov_accel_node.client import CovAccelClient
from cov_accel_node.conversions import fill_request, response_matrix
from fpga_sim import block_augment
from fpga_sim.scenarios import random_scenario

DOMAIN_ID = 62
CLIENTS = 4
REQUESTS = 10


BACKENDS = ["golden", "rtl"]


@pytest.fixture(scope="module", params=BACKENDS)
def served(request, start_node, ros_context):
    # rtl: a pool of two simulators, so jobs really run side by side
    extra = {"pool_size": 2} if request.param == "rtl" else {}
    node = start_node(request.param, namespace=f"conc_{request.param}", **extra)
    connect(node, ros_context, "probe").close()
    return node, {"requests": 0, "backend": request.param}


def test_concurrent_clients(served, ros_context):
    node, counter = served
    errors: list[str] = []
    request_ids: list[int] = []
    lock = threading.Lock()
    barrier = threading.Barrier(CLIENTS)

    def run(index: int):
        rng = np.random.default_rng(1000 + index)
        client = CovAccelClient(f"client_{index}", service=node.service, context=ros_context)
        try:
            assert client.wait_for_service(30)
            jobs = [random_scenario(rng, int(rng.choice([0, 5])), int(rng.choice([1, 4, 16])),
                                    per_feature_padd=bool(k % 2), dense=bool(k % 3 == 0))
                    for k in range(REQUESTS)]
            requests = [fill_request(ComputeCovariance.Request(), j.P, j.dydxv, j.dydhd,
                                     j.padd, frame_id=f"c{index}r{k}")
                        for k, j in enumerate(jobs)]
            barrier.wait(30)
            futures = [client.call_async(r) for r in requests]  # all 10 in flight
            for future in futures:
                client.executor.spin_until_future_complete(future, timeout_sec=120)
            for k, (job, future) in enumerate(zip(jobs, futures, strict=True)):
                if not future.done():
                    errors.append(f"client {index} request {k}: no answer")
                    continue
                response = future.result()
                if not response.success:
                    errors.append(f"client {index} request {k}: {response.message}")
                    continue
                if response.timing.header.frame_id != f"c{index}r{k}":
                    errors.append(f"client {index} request {k}: answer of another request")
                expected = block_augment(job.P, job.dydxv, job.dydhd, job.padd)
                if not bits_equal(response_matrix(response), expected):
                    errors.append(f"client {index} request {k}: wrong matrix")
                with lock:
                    request_ids.append(response.timing.request_id)
        except Exception as exc:  # reported below
            errors.append(f"client {index}: {exc!r}")
        finally:
            client.close()

    threads = [threading.Thread(target=run, args=(i,)) for i in range(CLIENTS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(300)
    assert not errors, errors
    assert len(request_ids) == CLIENTS * REQUESTS
    assert len(set(request_ids)) == CLIENTS * REQUESTS
    counter["requests"] += CLIENTS * REQUESTS
    assert node.proc.poll() is None


def test_sigint_closes_log_and_leaves_no_children(served):
    node, counter = served
    children = node.remember_descendants()
    if counter["backend"] == "rtl":
        assert len(children) >= 2, "pool_size:=2 should run two simulators"
    status = node.stop(signal.SIGINT, timeout_s=30)
    output = node.output()
    assert status == 0, output
    assert not [pid for pid in children if alive(pid)], "child processes survived"
    assert not descendants(node.pid)
    assert f"timing log closed: {node.timing_log} ({counter['requests']} records)" in output, \
        output
    _check_log(Path(node.timing_log), counter["requests"], counter["backend"],
               node.service.replace("compute_covariance", "timing"))


def _check_log(path: Path, expected: int, backend: str, topic: str):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == expected
        (schema,) = summary.schemas.values()
        assert (schema.name, schema.encoding) == ("cov_accel_msgs/msg/AccelTiming", "ros2msg")
        text = schema.data.decode()
        assert f"{'=' * 80}\nMSG: std_msgs/Header\n" in text
        assert f"{'=' * 80}\nMSG: builtin_interfaces/Time\n" in text
        (channel,) = summary.channels.values()
        assert (channel.topic, channel.message_encoding) == (topic, "cdr")
        decoded = [m for _, _, _, m in reader.iter_decoded_messages()]
    assert len(decoded) == expected
    assert sorted(m.request_id for m in decoded) == list(range(1, expected + 1))
    assert all(m.success and m.backend == backend for m in decoded)

    typestore = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([path], default_typestore=typestore) as reader:
        assert reader.message_count == expected
        (conn,) = reader.connections
        assert conn.msgtype == "cov_accel_msgs/msg/AccelTiming"
        messages = [reader.deserialize(raw, conn.msgtype) for conn, _, raw in reader.messages()]
    assert sorted(m.request_id for m in messages) == list(range(1, expected + 1))
    assert all(m.num_features in (1, 4, 16) for m in messages)
