"""Every validation failure of fpga_sim.validation gives its own sentence."""

import array

import numpy as np
import pytest
from priors import civera_jacobians, spd_prior

from fpga_sim import Limits, ValidationError, validate_job, validate_request


def good_fields(n=2, m=1, per_feature_padd=False):
    rng = np.random.default_rng(5)
    N = 13 + 6 * m
    P = spd_prior(rng, N)
    dydxv, dydhd, padd = civera_jacobians(rng, n)
    if per_feature_padd:
        padd = np.stack([padd] * n)
    return dict(state_dim=N, p=P.reshape(-1), num_features=n, dydxv=dydxv.reshape(-1),
                dydhd=dydhd.reshape(-1), padd=padd.reshape(-1))


def with_changes(**changes):
    fields = good_fields()
    fields.update(changes)
    return fields


def asymmetric_p():
    fields = good_fields()
    p = fields["p"].copy().reshape(fields["state_dim"], -1)
    p[0, 1] += 1e-3
    return p.reshape(-1)


def poisoned(name, value):
    fields = good_fields()
    values = fields[name].copy()
    values[3] = value
    return values


BAD_REQUESTS = [
    (dict(num_features=0), "num_features is 0"),
    (dict(num_features=65), "num_features is 65; it must be between 1 and 64"),
    (dict(state_dim=12), "state_dim is 12"),
    (dict(state_dim=10**6), "state_dim is 1000000"),
    (dict(state_dim=-1), "state_dim is -1"),
    (dict(state_dim=2.5), "state_dim must be an integer"),
    (dict(p=np.zeros(10)), "p has 10 values; expected 361"),
    (dict(p=np.zeros(0)), "p has 0 values"),
    (dict(dydxv=np.zeros(77)), "dydxv has 77 values; expected 156"),
    (dict(dydhd=np.zeros(35)), "dydhd has 35 values; expected 36"),
    (dict(padd=np.zeros(0)), "padd has 0 values; expected 9 or 18"),
    (dict(padd=np.zeros(10)), "padd has 10 values"),
    (dict(p=asymmetric_p()), "P is not symmetric"),
    (dict(p=poisoned("p", np.nan)), "p holds a non-finite value (nan at flat index 3)"),
    (dict(dydxv=poisoned("dydxv", np.inf)), "dydxv holds a non-finite value"),
    (dict(dydhd=poisoned("dydhd", -np.inf)), "dydhd holds a non-finite value"),
    (dict(padd=poisoned("padd", np.nan)), "padd holds a non-finite value"),
    (dict(padd=np.array([1, 0, 0, 0, 1, 0, 0.5, 0, 1.0])), "Padd is not symmetric"),
    (dict(padd=-np.eye(3).reshape(-1)), "Padd has a negative variance"),
    (dict(dydxv=["a"] * 156), "dydxv must hold numbers"),
]


@pytest.mark.parametrize("changes, message", BAD_REQUESTS)
def test_bad_request_is_refused_with_its_sentence(changes, message):
    with pytest.raises(ValidationError) as err:
        validate_request(**with_changes(**changes))
    assert message in str(err.value)
    assert str(err.value).endswith(".")


def test_good_requests_pass_with_shared_and_per_feature_padd():
    job = validate_request(**good_fields())
    assert (job.state_dim, job.num_features, job.padd_shared, job.output_dim) == (19, 2, True, 31)
    job = validate_request(**good_fields(n=3, per_feature_padd=True))
    assert job.padd.shape == (3, 3, 3) and not job.padd_shared


def test_rclpy_style_array_fields_are_accepted():
    fields = {k: array.array("d", v) if isinstance(v, np.ndarray) else v
              for k, v in good_fields().items()}
    assert validate_request(**fields).P.shape == (19, 19)


def test_limits_are_checked_before_any_array_is_touched():
    class Explodes:
        """A field whose values must never be read: only its length may be asked."""

        def __len__(self):
            return 10**12

        def __array__(self, *args, **kwargs):
            raise AssertionError("values were read before the limits were checked")

    with pytest.raises(ValidationError, match="state_dim is 1000000"):
        validate_request(10**6, Explodes(), 1, Explodes(), Explodes(), Explodes())
    with pytest.raises(ValidationError, match="p has 1000000000000 values"):
        validate_request(13, Explodes(), 1, Explodes(), Explodes(), Explodes())


def test_limits_are_configurable():
    fields = good_fields(n=3)
    with pytest.raises(ValidationError, match="between 1 and 2"):
        validate_request(**fields, limits=Limits(max_n=2))
    with pytest.raises(ValidationError, match="and 18"):
        validate_request(**fields, limits=Limits(max_state=18))


def test_state_dim_not_of_the_form_13_plus_6m_is_allowed():
    rng = np.random.default_rng(2)
    dydxv, dydhd, padd = civera_jacobians(rng, 1)
    job = validate_job(spd_prior(rng, 16), dydxv, dydhd, padd)  # a map with one XYZ feature
    assert job.state_dim == 16


@pytest.mark.parametrize("args, message", [
    ((np.zeros((3, 4)), np.zeros((1, 6, 13)), np.zeros((1, 6, 3)), np.eye(3)), "square"),
    ((np.eye(13), np.zeros((1, 6, 12)), np.zeros((1, 6, 3)), np.eye(3)), "(n, 6, 13)"),
    ((np.eye(13), np.zeros((2, 6, 13)), np.zeros((1, 6, 3)), np.eye(3)), "(2, 6, 3)"),
    ((np.eye(13), np.zeros((1, 6, 13)), np.zeros((1, 6, 3)), np.eye(2)), "padd has 4 values"),
])
def test_validate_job_checks_array_shapes(args, message):
    with pytest.raises(ValidationError) as err:
        validate_job(*args)
    assert message in str(err.value)


def big_prior(N=300):
    rng = np.random.default_rng(9)
    return spd_prior(rng, N)


@pytest.mark.parametrize("where", [(0, 1), (5, 290), (290, 5), (130, 257), (299, 298)])
def test_asymmetry_found_in_every_row_block_of_a_big_p(where):
    """P's symmetry check sweeps row blocks against mirrored column blocks: an asymmetry
    in any block, above or below the diagonal, is found with its size."""
    P = big_prior()
    dydxv, dydhd, padd = civera_jacobians(np.random.default_rng(1), 2)
    delta = 1e-3 * np.max(np.abs(P))
    P[where] += delta
    with pytest.raises(ValidationError, match="P is not symmetric") as info:
        validate_job(P, dydxv, dydhd, padd)
    assert f"max |P - P'| is {delta:.3g}," in str(info.value)
    P[where] -= delta
    validate_job(P, dydxv, dydhd, padd)  # and without it, P passes


def test_covariance_stats_match_the_whole_matrix_reductions():
    from fpga_sim.validation import _covariance_stats

    rng = np.random.default_rng(3)
    for N in (13, 64, 65, 200, 613):
        a = rng.standard_normal((N, N))
        high, low, asymmetry = _covariance_stats(a)
        assert high == a.max() and low == a.min()
        assert asymmetry == np.abs(a - a.T).max()


def test_non_finite_p_late_in_a_big_p_reported_first_with_its_index():
    """A NaN in the last row block of P: reported as non-finite p (before a non-finite
    dydxv), at its flat index."""
    P = big_prior()
    dydxv, dydhd, padd = civera_jacobians(np.random.default_rng(1), 2)
    P[299, 7] = np.nan
    dydxv[0, 0, 0] = np.inf
    with pytest.raises(ValidationError, match=rf"p holds a non-finite value \(nan at flat "
                                              rf"index {299 * 300 + 7}\)"):
        validate_job(P, dydxv, dydhd, padd)
