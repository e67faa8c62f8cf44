"""Bad requests are answered ``success = false`` with a specific sentence, and
the next good request still succeeds (the node keeps serving)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from cov_accel_msgs.srv import ComputeCovariance
from node_harness import bits_equal, connect

from cov_accel_node.conversions import fill_request, to_float64_array
from fpga_sim import block_augment
from fpga_sim.scenarios import random_scenario

DOMAIN_ID = 61


def _good(n: int = 1, m: int = 0, seed: int = 0, per_feature: bool = False):
    job = random_scenario(np.random.default_rng(seed), m, n, per_feature_padd=per_feature)
    request = fill_request(ComputeCovariance.Request(), job.P, job.dydxv, job.dydhd, job.padd)
    return request, job


def _set(request, field: str, index: int, value: float):
    values = getattr(request, field)
    values[index] = value
    return request


def _asymmetric_p():
    request, job = _good()
    return _set(request, "p", 1, float(job.P[0, 1]) + 0.5)


def _negative_variance():
    request, job = _good()
    P = job.P.copy()
    P[2, 2] = -1.0
    request.p = to_float64_array(P)
    return request


def _asymmetric_padd():
    request, _ = _good()
    return _set(request, "padd", 1, 0.25)


def _asymmetric_padd_k():
    request, _ = _good(n=2, per_feature=True)
    return _set(request, "padd", 9 + 5, 0.25)  # Padd[1][1, 2]


def _resize(field: str, delta: int):
    def make():
        request, _ = _good()
        values = getattr(request, field)
        setattr(request, field, values[:len(values) + delta] if delta < 0
                else values + to_float64_array(np.ones(delta)))
        return request
    return make


def _fields(**changes):
    def make():
        request, _ = _good()
        for key, value in changes.items():
            if isinstance(value, list | tuple | np.ndarray):
                value = to_float64_array(value)
            setattr(request, key, value)
        return request
    return make


def _nonfinite(field: str, index: int, value: float):
    def make():
        request, _ = _good()
        return _set(request, field, index, value)
    return make


def _overflow():
    """Finite, valid inputs whose product overflows float64."""
    request, job = _good()
    P = np.eye(13) * 1e300
    dv = job.dydxv.copy()
    dv[0, 0, 0] = 1e10
    request.p = to_float64_array(P)
    request.dydxv = to_float64_array(dv)
    return request


def _mismatched_count():
    request, _ = _good()
    request.num_features = 2
    return request


BAD = [
    ("state_dim below the camera", _fields(state_dim=12), "state_dim is 12; it must be between 13"),
    ("state_dim zero, all empty", _fields(state_dim=0, p=[], dydxv=[], dydhd=[], padd=[]),
     "state_dim is 0"),
    ("state_dim over the limit", _fields(state_dim=614, p=np.eye(614)),
     "state_dim is 614; it must be between 13 (the camera state) and 613"),
    ("state_dim absurd", _fields(state_dim=4_000_000_000), "state_dim is 4000000000"),
    ("no features", _fields(num_features=0), "num_features is 0; it must be between 1 and 64"),
    ("n over the limit", _fields(num_features=65), "num_features is 65"),
    ("n absurd", _fields(num_features=2**32 - 1), "num_features is 4294967295"),
    ("n does not match the arrays", _mismatched_count, "dydxv has 78 values; expected 156"),
    ("empty arrays", _fields(p=[], dydxv=[], dydhd=[], padd=[]),
     "p has 0 values; expected 169"),
    ("p one short", _resize("p", -1), "p has 168 values; expected 169"),
    ("p one long", _resize("p", 1), "p has 170 values; expected 169"),
    ("dydxv one short", _resize("dydxv", -1), "dydxv has 77 values; expected 78"),
    ("dydhd one short", _resize("dydhd", -1), "dydhd has 17 values; expected 18"),
    ("padd of 4", _fields(padd=np.eye(2)), "padd has 4 values; expected 9"),
    ("padd of 18 for one feature", _resize("padd", 9), "padd has 18 values; expected 9"),
    ("empty padd", _fields(padd=[]), "padd has 0 values; expected 9"),
    ("NaN in p", _nonfinite("p", 14, math.nan), "p holds a non-finite value"),
    ("inf in dydxv", _nonfinite("dydxv", 3, math.inf), "dydxv holds a non-finite value"),
    ("-inf in dydhd", _nonfinite("dydhd", 0, -math.inf), "dydhd holds a non-finite value"),
    ("NaN in padd", _nonfinite("padd", 4, math.nan), "padd holds a non-finite value"),
    ("asymmetric P", _asymmetric_p, "P is not symmetric"),
    ("negative variance", _negative_variance, "P has a negative variance on its diagonal"),
    ("asymmetric Padd", _asymmetric_padd, "Padd is not symmetric"),
    ("asymmetric per-feature Padd", _asymmetric_padd_k, "Padd[1] is not symmetric"),
    ("result overflows", _overflow, "the augmented covariance is not finite"),
]


@pytest.fixture(scope="module")
def served(start_node, ros_context):
    node = start_node("golden")
    client = connect(node, ros_context, "bad_request_client")
    yield node, client
    client.close()


FLAT_INDEX = {"NaN in p": 14, "inf in dydxv": 3, "-inf in dydhd": 0, "NaN in padd": 4}


def test_enough_cases():
    assert len(BAD) >= 15
    assert len({expected for _, _, expected in BAD}) == len(BAD)  # each message specific


@pytest.mark.parametrize("name,make,expected", BAD, ids=[name for name, _, _ in BAD])
def test_bad_request_then_good(served, name, make, expected):
    _, client = served
    response, _ = client.call(make(), timeout_s=30)
    assert response.success is False
    assert expected in response.message, response.message
    if name in FLAT_INDEX:
        assert f"at flat index {FLAT_INDEX[name]})" in response.message, response.message
    assert response.message.endswith(".")
    assert response.state_dim == 0 and len(response.p) == 0
    assert response.timing.success is False
    assert math.isnan(response.timing.max_abs_error)
    # the next good request still succeeds
    request, job = _good(n=2, m=1, seed=len(response.message))
    good, _ = client.call(request, timeout_s=30)
    assert good.success, good.message
    expected_matrix = block_augment(job.P, job.dydxv, job.dydhd, job.padd)
    assert bits_equal(np.frombuffer(good.p, dtype=np.float64).reshape(expected_matrix.shape),
                      expected_matrix)


def test_node_still_alive_and_logged(served):
    node, _ = served
    assert node.proc.poll() is None
    assert "refused" in node.output()
