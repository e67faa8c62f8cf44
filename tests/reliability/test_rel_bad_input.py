"""Bad input, property based: hypothesis builds ComputeCovariance requests with random
sizes, counts and field lengths, NaN / inf / huge / subnormal values, asymmetric or
non-square P, negative variances, and any state_dim (N need not be 13 + 6m: every
N >= 13 up to the limit is allowed, see fpga_sim/validation.py), and sends each

* through the validation layer and the node's request handler in this process, and
* through the running node (golden backend, small limits) over ROS.

Every request must be answered: ``success = false`` with a sentence naming the first
problem found (checked against an independent oracle), or a result bit for bit equal
to ``block_augment`` (refused only if it overflows float64). No exception leaves the
handler or the callback, and memory stays bounded: a request claiming N = 10^6 is
refused before any array is allocated.

CI: 200 cases each way; ``-m slow``: 2,000 each way (figures at the end of the run).
"""

from __future__ import annotations

import math
import re
import tracemalloc
from dataclasses import dataclass

import numpy as np
import pytest
from cov_accel_msgs.srv import ComputeCovariance
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from node_harness import bits_equal, connect
from rel_helpers import proc_stat, report

from cov_accel_node.backends import GoldenBackend
from cov_accel_node.conversions import response_matrix, to_float64_array
from cov_accel_node.handler import RequestHandler
from fpga_sim import Limits, ValidationError, block_augment, validate_job, validate_request
from fpga_sim.scenarios import civera_jacobians, spd_prior

DOMAIN_ID = 80
LIMITS = Limits(max_n=8, max_state=61)
CI_EXAMPLES = 200
SLOW_EXAMPLES = 2000

SPECIAL = (math.nan, math.inf, -math.inf, 1.7976931348623157e308, -1e308, 1e200, -1e160,
           5e-324, 1e-310, 2.2250738585072014e-308, -0.0, 1e-200)
FINITE_SPECIAL = tuple(v for v in SPECIAL if math.isfinite(v))
BAD_DIMS = (0, 1, 12, 10**6, 2**32 - 1)

CI = settings(max_examples=CI_EXAMPLES, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
              print_blob=True)
SLOW = settings(max_examples=SLOW_EXAMPLES, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
                print_blob=True)


@dataclass
class Case:
    state_dim: int
    num_features: int
    p: np.ndarray  # flat
    dydxv: np.ndarray
    dydhd: np.ndarray
    padd: np.ndarray
    what: str  # a short description, for failure messages


def _resize(flat: np.ndarray, how: str, rng: np.random.Generator, other: int) -> np.ndarray:
    if how == "ok":
        return flat
    if how == "empty":
        return flat[:0]
    if how == "short":
        return flat[: max(0, flat.size - int(rng.integers(1, 10)))]
    if how == "long":
        return np.concatenate([flat, rng.standard_normal(int(rng.integers(1, 10)))])
    if how == "other":  # the length of another size (e.g. (N+1)^2 for p)
        out = np.resize(flat, other)
        return out
    raise AssertionError(how)


@st.composite
def cases(draw, limits: Limits = LIMITS) -> Case:
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = draw(st.integers(1, limits.max_n))
    N = draw(st.integers(13, limits.max_state))  # any N >= 13, not only 13 + 6m
    # clean: only finite values, right sizes (must succeed unless it overflows);
    # one: a single kind of defect; many: any mix
    mode = draw(st.sampled_from(("clean", "clean", "one", "many")))
    kinds = {"cov", "length", "special", "dims"}
    if mode == "one":
        kinds = {draw(st.sampled_from(sorted(kinds)))}
    elif mode == "clean":
        kinds = {"finite"}
    what = [mode]
    scale = draw(st.sampled_from((1.0, 1.0, 1.0, 1e-300, 1e-160, 1e150, 1e300)))
    P = spd_prior(rng, N) * scale
    if draw(st.booleans()):
        dydxv = rng.standard_normal((n, 6, 13))
        dydhd = rng.standard_normal((n, 6, 3))
    else:
        dydxv, dydhd = civera_jacobians(rng, n)
    per_feature = draw(st.booleans())
    padd = np.stack([np.diag(rng.uniform(0.1, 2.0, 3)) for _ in range(n)]) if per_feature \
        else np.diag(rng.uniform(0.1, 2.0, 3))
    what.append(f"N {N} n {n} scale {scale:g} padd {'per-feature' if per_feature else 'shared'}")
    # covariance defects, on the shaped arrays
    defect = "none"
    if "cov" in kinds:
        defect = draw(st.sampled_from(("none", "asym_P", "asym_P_tiny", "neg_var",
                                       "asym_padd", "neg_padd")))
    if defect != "none":
        what.append(defect)
        i, j = int(rng.integers(0, N)), int(rng.integers(0, N))
        if defect == "asym_P" and i != j:
            P[i, j] += max(abs(P[i, j]), np.max(np.abs(P))) * 1e-3 + 1e-300
        elif defect == "asym_P_tiny" and i != j:
            P[i, j] *= 1 + 1e-13  # inside the 1e-9 tolerance: accepted
        elif defect == "neg_var":
            P[i, i] = -abs(P[i, i]) - 1e-3 * scale
        elif defect in ("asym_padd", "neg_padd"):
            target = padd if padd.ndim == 2 else padd[int(rng.integers(0, n))]
            if defect == "asym_padd":
                target[0, 1] += 0.5
            else:
                target[2, 2] = -0.25
    fields = {"p": P.reshape(-1).copy(), "dydxv": dydxv.reshape(-1).copy(),
              "dydhd": dydhd.reshape(-1).copy(), "padd": padd.reshape(-1).copy()}
    # lengths
    others = {"p": (N + 1) ** 2, "dydxv": 78 * (n + 1), "dydhd": 18 * (n + 1),
              "padd": 9 * (n + 2)}
    for name in fields:
        how = "ok"
        if "length" in kinds:
            how = draw(st.sampled_from(("ok",) * 3 + ("short", "long", "empty", "other")))
        if how != "ok":
            what.append(f"{name} {how}")
        fields[name] = _resize(fields[name], how, rng, others[name])
    # special values
    specials = SPECIAL if "special" in kinds else FINITE_SPECIAL
    for _ in range(draw(st.integers(0, 3))):
        name = draw(st.sampled_from(tuple(fields)))
        if fields[name].size:
            value = draw(st.sampled_from(specials))
            k = int(rng.integers(0, fields[name].size))
            fields[name][k] = value
            what.append(f"{name}[{k}]={value!r}")
    # declared sizes
    state_dim, num_features = N, n
    if "dims" in kinds and draw(st.integers(0, 2)) == 0:
        state_dim = draw(st.sampled_from(BAD_DIMS + (limits.max_state + 1,)))
        what.append(f"state_dim {state_dim}")
    if "dims" in kinds and draw(st.integers(0, 2)) == 0:
        num_features = draw(st.sampled_from(BAD_DIMS[:1] + BAD_DIMS[3:]
                                            + (limits.max_n + 1,)))
        what.append(f"num_features {num_features}")
    return Case(state_dim, num_features, fields["p"], fields["dydxv"], fields["dydhd"],
                fields["padd"], "; ".join(what))


# ------------------------------------------------------------------ the oracle

def expected(case: Case, limits: Limits = LIMITS):
    """(patterns, golden): the message patterns one of which a refusal must match (the
    problems of the first stage that has any: sizes, lengths, values, covariances,
    overflow), or (None, golden result) when the request must succeed."""
    N, n = case.state_dim, case.num_features
    dims = []
    if not 1 <= n <= limits.max_n:
        dims.append(r"^num_features is \d+; it must be between 1 and")
    if not 13 <= N <= limits.max_state:
        dims.append(r"^state_dim is \d+; it must be between 13")
    if dims:
        return dims, None
    lengths = []
    for name, size, want in (("p", case.p.size, (N * N,)), ("dydxv", case.dydxv.size, (78 * n,)),
                             ("dydhd", case.dydhd.size, (18 * n,)),
                             ("padd", case.padd.size, (9, 9 * n))):
        if size not in want:
            lengths.append(rf"^{name} has {size} values; expected ")
    if lengths:
        return lengths, None
    finite = [rf"^{name} holds a non-finite value" for name, a in
              (("p", case.p), ("dydxv", case.dydxv), ("dydhd", case.dydhd), ("padd", case.padd))
              if not np.isfinite(a).all()]
    if finite:
        return finite, None
    P = case.p.reshape(N, N)
    padds = case.padd.reshape(-1, 3, 3)
    cov = []
    with np.errstate(all="ignore"):
        for label, m in [("P", P)] + [(r"Padd(\[\d+\])?", x) for x in padds]:
            if np.max(np.abs(m - m.T)) > limits.symmetry_rtol * np.max(np.abs(m)):
                cov.append(rf"^{label} is not symmetric")
            if (np.diagonal(m) < 0).any():
                cov.append(rf"^{label} has a negative variance")
    if cov:
        return cov, None
    padd = case.padd.reshape(3, 3) if case.padd.size == 9 else case.padd.reshape(n, 3, 3)
    with np.errstate(all="ignore"):
        golden = block_augment(P, case.dydxv.reshape(n, 6, 13), case.dydhd.reshape(n, 6, 3),
                               padd)
    if not np.isfinite(golden).all():
        return [r"^the augmented covariance is not finite .* overflow"], None
    return None, golden


OUTCOMES: dict[str, dict[str, int]] = {}


def check(case: Case, success: bool, message: str, matrix, where: str) -> None:
    patterns, golden = expected(case)
    tally = OUTCOMES.setdefault(where, {"cases": 0, "answered": 0, "refused": 0})
    tally["cases"] += 1
    context = f"[{where}] case: {case.what}; answer: success={success} message={message!r}"
    if patterns is None:
        assert success, context
        assert bits_equal(matrix, golden), context + " (result differs from block_augment)"
        tally["answered"] += 1
    else:
        assert not success, context + f"; expected a refusal matching {patterns}"
        assert any(re.search(p, message) for p in patterns), \
            context + f"; expected one of {patterns}"
        assert 10 < len(message) < 400 and "\n" not in message, context
        tally["refused"] += 1


def make_request(case: Case) -> ComputeCovariance.Request:
    request = ComputeCovariance.Request()
    request.header.frame_id = "fuzz"
    request.state_dim = case.state_dim
    request.num_features = case.num_features
    request.p = to_float64_array(case.p)
    request.dydxv = to_float64_array(case.dydxv)
    request.dydhd = to_float64_array(case.dydhd)
    request.padd = to_float64_array(case.padd)
    return request


# ------------------------------------------------------------------ in process

_HANDLER = RequestHandler(GoldenBackend(36, 125e6), LIMITS)


def _through_handler(case: Case) -> None:
    request = make_request(case)
    response = ComputeCovariance.Response()
    timing = _HANDLER.handle(request, response, 1)  # raises nothing, by contract
    assert timing.success == response.success
    matrix = response_matrix(response) if response.success else None
    if not response.success:
        assert response.state_dim == 0 and len(response.p) == 0
    check(case, response.success, response.message, matrix, "handler")


@CI
@given(cases())
def test_handler_answers_every_request(case):
    _through_handler(case)


@pytest.mark.slow
@SLOW
@given(cases())
def test_handler_answers_every_request_slow(case):
    _through_handler(case)


@st.composite
def shaped(draw):
    """Arbitrary array shapes for validate_job (non-square P, wrong block shapes)."""
    dims = st.integers(0, 20)
    p_shape = tuple(draw(st.lists(dims, min_size=0, max_size=3)))
    if draw(st.booleans()):
        N = draw(st.integers(13, 30))
        p_shape = (N, N)
    n = draw(st.integers(0, 10))
    dv_shape = draw(st.sampled_from([(n, 6, 13), (n, 13, 6), (n, 78), (n, 6, 13, 1), ()]))
    dd_shape = draw(st.sampled_from([(n, 6, 3), (n, 3, 6), (n + 1, 6, 3), (n,)]))
    padd_shape = draw(st.sampled_from([(3, 3), (n, 3, 3), (9,), (8,), (n, 9), (4, 4)]))
    value = draw(st.sampled_from((1.0, 0.0, math.nan, 1e-310)))
    rng = np.random.default_rng(draw(st.integers(0, 1000)))

    def arr(shape):
        return rng.standard_normal(shape) if value == 1.0 else np.full(shape, value)

    P = arr(p_shape)
    if len(p_shape) == 2 and p_shape[0] == p_shape[1]:
        P = (P + P.T) / 2 + (np.eye(p_shape[0]) * 10 if value == 1.0 else 0)
    return P, arr(dv_shape), arr(dd_shape), np.abs(arr(padd_shape))


@CI
@given(shaped())
def test_validate_job_refuses_or_shapes(args):
    P, dv, dd, padd = args
    try:
        job = validate_job(P, dv, dd, padd, limits=LIMITS)
    except ValidationError as exc:
        assert str(exc).endswith(".") and len(str(exc)) < 400
        return
    N, n = job.state_dim, job.num_features
    assert job.P.shape == (N, N) and 13 <= N <= LIMITS.max_state
    assert job.dydxv.shape == (n, 6, 13) and job.dydhd.shape == (n, 6, 3)
    assert job.padd.shape in ((3, 3), (n, 3, 3))


class _Huge:
    """A field that claims 10^12 values and must never be read."""

    def __len__(self):
        return 10**12

    def __array__(self, *args, **kwargs):
        raise AssertionError("the validator converted a field before checking its length")


@pytest.mark.parametrize("fields, text", [
    ((10**6, [0.0] * 10, 1, [0.0] * 78, [0.0] * 18, [0.0] * 9), "state_dim is 1000000"),
    ((2**32 - 1, [], 1, [], [], []), "state_dim is 4294967295"),
    ((13, [0.0] * 169, 10**6, [0.0] * 78, [0.0] * 18, [0.0] * 9), "num_features is 1000000"),
    ((61, _Huge(), 8, _Huge(), _Huge(), _Huge()), "p has 1000000000000 values"),
    ((13, [0.0] * 169, 1, _Huge(), [0.0] * 18, [0.0] * 9), "dydxv has 1000000000000"),
])
def test_huge_claims_refused_before_allocation(fields, text):
    tracemalloc.start()
    try:
        with pytest.raises(ValidationError, match=re.escape(text)):
            validate_request(*fields, limits=LIMITS)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 256 * 1024, f"validation allocated {peak} bytes for a refused request"


# ------------------------------------------------------------------ through the node

@pytest.fixture(scope="module")
def node(start_node, ros_context):
    node = start_node("golden", max_n=LIMITS.max_n,
                      max_state=LIMITS.max_state)
    client = connect(node, ros_context, "fuzz_client")
    yield node, client
    client.close()


def _through_node(node, client, case: Case) -> None:
    response, _ = client.call(make_request(case), timeout_s=60)
    assert response.timing.success == response.success
    matrix = response_matrix(response) if response.success else None
    check(case, response.success, response.message, matrix, "node")


def test_node_claim_of_a_million_states(node):
    """N = 10^6 declared, a few values sent: refused at once, the node's memory flat."""
    proc, client = node
    before = proc_stat(proc.pid)["rss_kb"]
    case = Case(10**6, 1, np.zeros(10), np.zeros(78), np.zeros(18), np.eye(3).ravel(),
                "N = 10^6")
    _through_node(proc, client, case)
    assert proc_stat(proc.pid)["rss_kb"] - before < 20_000


@CI
@given(case=cases())
def test_node_answers_every_request(node, case):
    _through_node(*node, case)


@pytest.mark.slow
@SLOW
@given(case=cases())
def test_node_answers_every_request_slow(node, case):
    _through_node(*node, case)


def test_node_survived_and_logged_no_traceback(node):
    proc, client = node
    assert proc.proc.poll() is None, proc.output()
    # a good request still works
    rng = np.random.default_rng(1)
    P = spd_prior(rng, 31)
    dv, dd = civera_jacobians(rng, 3)
    response, matrix, _ = client.compute(P, dv, dd, np.eye(3))
    assert response.success and bits_equal(matrix, block_augment(P, dv, dd, np.eye(3)))
    out = proc.output()
    assert "Traceback" not in out and "internal error" not in out, out[-3000:]
    rss = proc_stat(proc.pid)["rss_kb"]
    report(f"bad input: node RSS after the run {rss / 1024:.0f} MB, no traceback in its log")
    assert rss < 400 * 1024


@pytest.fixture(scope="module", autouse=True)
def _figures():
    yield
    for where, tally in sorted(OUTCOMES.items()):
        report(f"bad input via {where}: {tally['cases']} cases, {tally['answered']} correct "
               f"results, {tally['refused']} refusals with the expected sentence")
