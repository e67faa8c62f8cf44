"""block_augment (bit-exact golden model) against conventional_augment (J P J')."""

import numpy as np
import pytest
from priors import civera_jacobians, spd_prior

from fpga_sim import block_augment, conventional_augment
from fpga_sim.golden import feature_rows


@pytest.mark.parametrize("m", [0, 1, 5, 20])
@pytest.mark.parametrize("n", [1, 2, 3, 8, 64])
def test_block_form_matches_sequential_jpj(m, n):
    rng = np.random.default_rng(1000 * m + n)
    N = 13 + 6 * m
    P = spd_prior(rng, N)
    dydxv, dydhd, padd = civera_jacobians(rng, n)
    got = block_augment(P, dydxv, dydhd, padd)
    want = conventional_augment(P, dydxv, dydhd, padd)
    assert got.shape == (N + 6 * n, N + 6 * n)
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))
    assert np.array_equal(got, got.T), "the result must be exactly symmetric"
    assert np.array_equal(got[:N, :N], P), "the prior block must be returned unchanged"


def test_per_feature_padd_and_dense_jacobians():
    rng = np.random.default_rng(7)
    n, N = 5, 31
    P = spd_prior(rng, N)
    dydxv = rng.standard_normal((n, 6, 13))  # no zero columns at all
    dydhd = rng.standard_normal((n, 6, 3))
    padd = np.stack([spd_prior(rng, 3) for _ in range(n)])
    got = block_augment(P, dydxv, dydhd, padd)
    want = conventional_augment(P, dydxv, dydhd, padd)
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))
    # Flat inputs are accepted too and give the same bits.
    flat = block_augment(P.reshape(-1), dydxv.reshape(-1), dydhd.reshape(-1), padd.reshape(-1))
    assert np.array_equal(flat, got)


def test_feature_rows_follow_the_stated_evaluation_order():
    """L_k[i, c] must be the left-to-right chain of separately rounded terms."""
    rng = np.random.default_rng(3)
    N, n = 19, 2
    P = spd_prior(rng, N)
    dydxv, _, _ = civera_jacobians(rng, n)
    L = feature_rows(P, dydxv)
    for k, i, c in [(0, 0, 0), (1, 5, 18), (0, 3, 7)]:
        acc = 0.0
        for j in range(13):
            acc = acc + float(dydxv[k, i, j]) * float(P[j, c])  # Python floats: IEEE, no FMA
        assert L[k, i, c] == acc


def test_diagonal_block_is_f_plus_d_rounded_once():
    rng = np.random.default_rng(11)
    N, n = 13, 1
    P = spd_prior(rng, N)
    dydxv, dydhd, padd = civera_jacobians(rng, n)
    out = block_augment(P, dydxv, dydhd, padd)
    L = feature_rows(P, dydxv)[0]
    row, col = 4, 2
    f = 0.0
    for c in range(13):
        f = f + float(L[row, c]) * float(dydxv[0, col, c])
    t = [0.0, 0.0, 0.0]
    for c in range(3):
        for j in range(3):
            t[c] = t[c] + float(dydhd[0, row, j]) * float(padd[j, c])
    d = 0.0
    for c in range(3):
        d = d + t[c] * float(dydhd[0, col, c])
    assert out[N + row, N + col] == f + d
    assert out[N + col, N + row] == f + d

