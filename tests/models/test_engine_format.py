"""fpga_sim.engine_format, the one description of the engine's interface: its counts and
layouts agree with each other and with the models (the RTL itself is checked against
them in tests/rtl and tests/bridge)."""

from __future__ import annotations

import numpy as np
import pytest

from fpga_sim import block_augment, our_multiplications
from fpga_sim import engine_format as fmt
from fpga_sim.scenarios import random_scenario

SIZES = [(13, 1), (19, 2), (13, 5), (43, 3), (61, 7)]


@pytest.mark.parametrize("lanes", fmt.SUPPORTED_LANES)
@pytest.mark.parametrize("N, n", SIZES)
def test_cycle_model_issues_the_counted_multiplications(lanes, N, n):
    for k in (13, 7):  # all dv columns, or Civera's zero columns skipped (DV_COLS)
        model = fmt.compute_model(n, N, lanes, lm=4, la=4, k=k)
        assert model["muls"] == fmt.multiplications_issued(N, n, k)
        assert model["compute"] >= -(-model["muls"] // lanes)  # never below the bound


@pytest.mark.parametrize("N, n", SIZES)
def test_issued_is_ours_without_the_diagonal_blocks_upper_triangles(N, n):
    assert our_multiplications(n, N) - fmt.multiplications_issued(N, n) == 240 * n


@pytest.mark.parametrize("per_feature", [False, True])
@pytest.mark.parametrize("m, n", [(0, 1), (1, 3), (4, 6)])
def test_stream_layouts_round_trip(m, n, per_feature):
    job = random_scenario(np.random.default_rng(m * 10 + n), m, n, per_feature_padd=per_feature)
    N, mode = job.state_dim, fmt.padd_mode_of(job.padd)
    assert mode == (fmt.PADD_PER_FEATURE if per_feature else fmt.PADD_SHARED)
    words_in = fmt.input_words(job.P, job.dydxv, job.dydhd, job.padd)
    assert len(words_in) == fmt.in_words(N, n, mode)
    marks = fmt.input_marks(N, n, mode)
    pv0 = marks["pv_col_end"][0] - 12
    assert np.array_equal(words_in[pv0:pv0 + 13 * N], job.P[:13].T.ravel())
    assert words_in[marks["record_end"][0]] == (job.padd[0, 2, 2] if per_feature
                                                else job.dydhd[0, 5, 2])
    assert marks["last"] == len(words_in) - 1
    golden = block_augment(job.P, job.dydxv, job.dydhd, job.padd)
    words_out = fmt.output_words(golden, N, n)
    assert len(words_out) == fmt.out_words(N, n)
    assert fmt.out_beats(N, n, 4) == -(-len(words_out) // 4)
    rebuilt = fmt.assemble(job.P, n, words_out)
    assert np.array_equal(rebuilt.view(np.uint64), golden.view(np.uint64))
    with pytest.raises(ValueError, match="result words"):
        fmt.assemble(job.P, n, words_out[:-1])
    # into a result_matrix (made while the simulator computes): the same bits
    out = fmt.result_matrix(job.P, n)
    assert fmt.assemble(job.P, n, words_out, out) is out
    assert np.array_equal(out.view(np.uint64), golden.view(np.uint64))
    with pytest.raises(ValueError, match="out is a"):
        fmt.assemble(job.P, n, words_out, np.empty((N, N)))


def test_ideal_cycles_overlap_output_with_compute():
    compute, total = fmt.ideal_cycles(6336, 36, 13, 3, fmt.PADD_SHARED)
    assert compute == 176
    assert total == fmt.in_words(13, 3, 0) + max(compute, fmt.out_beats(13, 3))


def test_register_map_is_word_aligned_and_distinct():
    names = ["CTRL", "STATUS", "ERR_CODE", "N_FEAT", "N_STATE", "PADD_MODE", "DV_COLS",
             "CYCLES_LO", "CYCLES_HI", "COMPUTE_LO", "COMPUTE_HI", "MULS_LO", "MULS_HI",
             "IN_COUNT", "OUT_COUNT", "EXPECT_IN", "EXPECT_OUT", "MAGIC", "VERSION", "LANES",
             "MAX_N", "MAX_STATE", "FLOAT_FORMAT", "OUT_WORDS", "FP_LATENCY", "GEOMETRY",
             "IN_WORDS"]
    offsets = [getattr(fmt, name) for name in names]
    assert len(set(offsets)) == len(offsets) and all(o % 4 == 0 for o in offsets)
    assert set(fmt.ERROR_NAMES) == set(range(1, 9))


def test_columns_skipped_counts_what_dv_cols_of_leaves_out():
    rng = np.random.default_rng(6)
    civera = random_scenario(rng, 0, 3)  # Civera's Jacobians: the v, w columns 7..12 zero
    dense = random_scenario(rng, 0, 3, dense=True)
    assert fmt.dv_cols_of(civera.dydxv) == fmt.CIVERA_COLS
    assert fmt.columns_skipped(fmt.dv_cols_of(civera.dydxv)) == 6
    assert fmt.columns_skipped(fmt.dv_cols_of(dense.dydxv)) == 0
    assert fmt.columns_skipped(fmt.CIVERA_COLS | fmt.DV_PACKED) == 6  # PACKED is no column
    assert fmt.columns_skipped(1) == 12
