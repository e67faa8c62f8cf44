"""Slow: the engine 2.0 cycle targets through Coprocessor(lanes=36, out_words=8,
in_words=4) (issue 13; bench.engine_cycles prints the same rows), bit-exact."""

from __future__ import annotations

import pytest

from bench.engine_cycles import run

pytestmark = pytest.mark.slow


def test_lanes36_in4_out8_targets():
    rows = run([36], [(4, 8)], log=lambda m: None)
    by_job = {r["job"]: r for r in rows}
    assert all(r["bit_exact"] for r in rows)
    dense = by_job["dense n=64 N=13"]
    assert dense["compute_cycles"] == dense["model_compute"] and dense["dv_cols"] == 0x1FFF
    assert dense["compute_cycles"] <= 31_000
    assert dense["total_cycles"] <= dense["compute_cycles"] + 1_000
    sparse = by_job["Civera n=64 N=13"]
    assert sparse["dv_cols"] == 0x7F and sparse["compute_cycles"] == sparse["model_compute"]
    assert sparse["total_cycles"] <= 17_000
    assert by_job["Civera n=8 N=613"]["total_cycles"] <= 9_000
