"""The service through the golden and conventional backends: answers equal to
block_augment bit for bit (golden), golden and conventional within 1e-12
relative, an 8 MB answer, the timing topic, service introspection and the
declared parameters."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest
from cov_accel_msgs.msg import AccelTiming
from node_harness import bits_equal, connect, rel_error
from rcl_interfaces.srv import DescribeParameters, GetParameters
from service_msgs.msg import ServiceEventInfo

from cov_accel_node.service_node import PARAMETERS
from fpga_sim import block_augment, conventional_augment, profiles
from fpga_sim.engine_format import ALL_COLS, in_words, out_words, padd_mode_of
from fpga_sim.scenarios import random_scenario

PROFILE = profiles.default()  # the node on its defaults

DOMAIN_ID = 60
CASES = [(m, n) for m in (0, 5) for n in (1, 4, 16)]


@pytest.fixture(scope="module")
def golden(start_node, ros_context):
    node = start_node("golden", namespace="golden", validate=True)
    client = connect(node, ros_context, "golden_client")
    yield node, client
    client.close()


@pytest.fixture(scope="module")
def conventional(start_node, ros_context):
    node = start_node("conventional", namespace="conventional", introspection="off")
    client = connect(node, ros_context, "conventional_client")
    yield node, client
    client.close()


@pytest.mark.parametrize("m,n", CASES)
def test_golden_bit_exact(golden, m, n):
    _, client = golden
    rng = np.random.default_rng(100 * m + n)
    for dense, per_feature in ((False, False), (True, True)):
        job = random_scenario(rng, m, n, per_feature_padd=per_feature, dense=dense)
        response, matrix, _ = client.compute(job.P, job.dydxv, job.dydhd, job.padd)
        assert response.success, response.message
        assert response.message == ""
        assert response.state_dim == job.state_dim + 6 * n
        assert bits_equal(matrix, block_augment(job.P, job.dydxv, job.dydhd, job.padd))
        t = response.timing
        assert (t.backend, t.num_features, t.state_dim_in, t.lanes) == \
            ("golden", n, job.state_dim, PROFILE.lanes)
        assert t.success and t.multiplications > 0 and t.total_cycles >= t.compute_cycles > 0
        assert t.clock_hz == PROFILE.clock_hz
        assert t.clock_source == f"profile {PROFILE.name}: {PROFILE.clock_source}"
        assert t.fpga_time_s == pytest.approx(t.total_cycles / PROFILE.clock_hz)
        words = (in_words(job.state_dim, n, padd_mode_of(job.padd))
                 + out_words(job.state_dim, n))
        assert t.link_time_s == pytest.approx(PROFILE.link.time_s(8 * words))
        assert t.device_time_s == pytest.approx(t.fpga_time_s + t.link_time_s)
        assert (t.dv_cols, t.dv_cols_skipped) == (ALL_COLS, 0)  # software: all 13 columns
        assert 0 < t.backend_wall_s <= t.service_wall_s
        # validate:=true compares with conventional_augment
        assert 0 <= t.max_abs_error < 1e-12 * np.max(np.abs(matrix))


@pytest.mark.parametrize("m,n", CASES)
def test_golden_and_conventional_agree(golden, conventional, m, n):
    rng = np.random.default_rng(7 + 10 * m + n)
    job = random_scenario(rng, m, n, dense=True)
    answers = {}
    for name, (_, client) in (("golden", golden), ("conventional", conventional)):
        response, matrix, _ = client.compute(job.P, job.dydxv, job.dydhd, job.padd)
        assert response.success, response.message
        assert response.timing.backend == name
        answers[name] = matrix
    assert rel_error(answers["golden"], answers["conventional"]) <= 1e-12
    assert bits_equal(answers["conventional"],
                      conventional_augment(job.P, job.dydxv, job.dydhd, job.padd))
    # validation off on the conventional node: NaN error
    assert np.isnan(response.timing.max_abs_error)


def test_large_request(start_node, ros_context):
    """n = 64 new features on a 100-feature map (N = 613): a 3 MB request and an 8 MB
    answer, twice (and through service introspection). Its own node: validation
    (a J P J' of up to 997 x 997 per feature) would dominate the time."""
    node = start_node("golden", namespace="large")
    client = connect(node, ros_context, "large_client")
    try:
        rng = np.random.default_rng(64)
        job = random_scenario(rng, 100, 64)
        assert job.state_dim == 613
        expected = block_augment(job.P, job.dydxv, job.dydhd, job.padd)
        for _ in range(2):
            response, matrix, elapsed = client.compute(job.P, job.dydxv, job.dydhd, job.padd,
                                                       timeout_s=120)
            assert response.success, response.message
            assert matrix.shape == (997, 997)
            assert bits_equal(matrix, expected)
            assert elapsed < 30
    finally:
        client.close()


def test_timing_topic_and_introspection(golden, ros_context):
    node, client = golden
    timings, events = [], []
    got = threading.Event()
    sub_node = client.node
    sub_t = sub_node.create_subscription(AccelTiming, "/golden/cov_accel/timing",
                                         timings.append, 10)
    from cov_accel_msgs.srv import ComputeCovariance

    sub_e = sub_node.create_subscription(
        ComputeCovariance.Event, "/golden/cov_accel/compute_covariance/_service_event",
        lambda msg: (events.append(msg), got.set()), 10)
    try:
        deadline = time.monotonic() + 10
        while (sub_t.get_publisher_count() == 0 or sub_e.get_publisher_count() == 0) \
                and time.monotonic() < deadline:
            client.executor.spin_once(timeout_sec=0.1)
        rng = np.random.default_rng(3)
        job = random_scenario(rng, 0, 1)
        # The subscriptions see the node's writers before the writers see them: a volatile
        # message sent in between is not delivered (DDS). So up to three requests, until one
        # arrives whole: its timing message and both of its service events.
        for _attempt in range(3):
            first_event = len(events)
            response, _, _ = client.compute(job.P, job.dydxv, job.dydhd, job.padd,
                                            frame_id="cam0")
            assert response.success
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:
                mine = [t for t in timings if t.request_id == response.timing.request_id]
                kinds = {e.info.event_type for e in events[first_event:]}
                if mine and {ServiceEventInfo.REQUEST_RECEIVED,
                             ServiceEventInfo.RESPONSE_SENT} <= kinds:
                    break
                client.executor.spin_once(timeout_sec=0.1)
            else:
                continue
            break
        assert mine, f"no AccelTiming for request {response.timing.request_id}: {timings}"
        assert mine[0].header.frame_id == "cam0"
        assert mine[0].service_wall_s == response.timing.service_wall_s
        for name in ("clock_source", "link_time_s", "device_time_s", "dv_cols",
                     "dv_cols_skipped"):  # the topic carries them
            assert getattr(mine[0], name) == getattr(response.timing, name), name
        assert (mine[0].dv_cols, mine[0].dv_cols_skipped) == (ALL_COLS, 0)
        assert mine[0].link_time_s > 0 and mine[0].clock_source.startswith("profile ")
        assert ServiceEventInfo.REQUEST_RECEIVED in kinds
        assert ServiceEventInfo.RESPONSE_SENT in kinds
        received = [e for e in events if e.info.event_type == ServiceEventInfo.REQUEST_RECEIVED]
        assert len(received[-1].request) == 1  # contents, not only metadata
        assert received[-1].request[0].num_features == 1
    finally:
        sub_node.destroy_subscription(sub_t)
        sub_node.destroy_subscription(sub_e)


def _call(client, srv_type, name, request):
    cli = client.node.create_client(srv_type, name)
    try:
        assert cli.wait_for_service(timeout_sec=30), f"{name} not available"
        future = cli.call_async(request)
        client.executor.spin_until_future_complete(future, timeout_sec=30)
        assert future.done(), f"no answer from {name}"
        return future.result()
    finally:
        client.node.destroy_client(cli)


def test_parameters_described(golden):
    node, client = golden
    names = list(PARAMETERS)
    described = _call(client, DescribeParameters, "/golden/cov_accel/describe_parameters",
                      DescribeParameters.Request(names=names)).descriptors
    assert [d.name for d in described] == names
    for d in described:
        assert len(d.description) > 20, d.name
        assert d.read_only
    values = _call(client, GetParameters, "/golden/cov_accel/get_parameters",
                   GetParameters.Request(names=names)).values
    by_name = dict(zip(names, values, strict=True))
    assert by_name["backend"].string_value == "golden"
    assert by_name["profile"].string_value == PROFILE.name
    assert by_name["lanes"].integer_value == 0  # the profile's
    assert by_name["clock_hz"].double_value == 0.0  # the profile's
    assert by_name["introspection"].string_value == "contents"
    assert by_name["timing_log"].string_value == str(node.timing_log)
    assert by_name["publish_timing"].bool_value is True
    assert by_name["max_n"].integer_value == 64
    assert by_name["max_state"].integer_value == 613


def test_default_parameters(start_node, ros_context):
    """With no parameters but the backend, defaults are those of PARAMETERS and the
    timing log goes to a timestamped file in the working directory."""
    node = start_node("golden", namespace="defaults", timing_log=None)
    client = connect(node, ros_context, "defaults_client")
    try:
        values = _call(client, GetParameters, "/defaults/cov_accel/get_parameters",
                       GetParameters.Request(names=["timing_log", "validate",
                                                    "request_timeout_s"])).values
        path = values[0].string_value
        assert Path(path).parent.resolve() == node.workdir.resolve(), (path, node.workdir)
        assert Path(path).name.startswith("cov_accel_timing_") and path.endswith(".mcap"), path
        assert values[1].bool_value is False
        assert values[2].double_value == PARAMETERS["request_timeout_s"][0]
    finally:
        client.close()
    assert node.stop() == 0
    from cov_accel_node.timing_log import read_timings

    assert read_timings(path) == []


def test_bad_parameter_refused(start_node):
    node = start_node("golden", namespace="badparam", lanes=-1)
    assert node.proc.wait(30) == 1
    assert "lanes is -1" in node.output()
    node = start_node("golden", namespace="badprofile", profile="no_such_board")
    assert node.proc.wait(30) == 1
    assert "unknown hardware profile 'no_such_board'; the profiles are " + \
        ", ".join(profiles.names()) in node.output()
    node = start_node("no_such_backend", namespace="badbackend")
    assert node.proc.wait(30) == 1
    assert "expected one of rtl, golden, conventional" in node.output()


def test_documented_service_call(golden):
    """The `ros2 service call` example of the README is a valid request."""
    import re
    from pathlib import Path

    import yaml
    from cov_accel_msgs.srv import ComputeCovariance

    from cov_accel_node.conversions import to_float64_array

    doc = (Path(__file__).parents[2] / "README.md").read_text()
    match = re.search(r'ros2 service call /cov_accel/compute_covariance '
                      r'cov_accel_msgs/srv/ComputeCovariance "(\{.*?\})"', doc, re.S)
    assert match, "no service call example in README.md"
    fields = yaml.safe_load(match.group(1))
    request = ComputeCovariance.Request()
    for key, value in fields.items():
        if isinstance(value, list):
            assert all(isinstance(v, float) for v in value), f"{key}: write floats"
            value = to_float64_array(value)
        setattr(request, key, value)
    _, client = golden
    response, _ = client.call(request)
    assert response.success, response.message
    assert response.state_dim == 19 and len(response.p) == 361


def test_profile_and_clock_override(start_node, ros_context):
    """profile:= picks another profile (its lanes, clock, link); clock_hz:= overrides the
    clock, and the record's clock_source and the start-up log say which won."""
    other = next((profiles.get(n) for n in profiles.names() if n != PROFILE.name), PROFILE)
    node = start_node("golden", namespace="profiled", profile=other.name, clock_hz=200e6)
    client = connect(node, ros_context, "profiled_client")
    try:
        job = random_scenario(np.random.default_rng(11), 1, 3)
        response, _, _ = client.compute(job.P, job.dydxv, job.dydhd, job.padd)
        assert response.success, response.message
        t = response.timing
        assert (t.lanes, t.clock_hz) == (other.lanes, 200e6)
        assert t.clock_source.startswith(f"clock_hz 200 MHz given, overriding profile "
                                         f"{other.name} ")
        words = in_words(job.state_dim, 3, padd_mode_of(job.padd)) + out_words(job.state_dim, 3)
        assert t.link_time_s == pytest.approx(other.link.time_s(8 * words))
    finally:
        client.close()
    out = node.output()
    assert f"profile {other.name}: {other.device}" in out
    assert "200 MHz from the clock_hz parameter, which overrides the profile's" in out
