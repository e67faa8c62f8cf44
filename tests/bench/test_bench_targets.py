"""bench.main's issue 8 targets are checked on the LANES 36 hardware profile's engine
configuration and at that profile's clock, which the table states (not at a fixed
125 MHz on whatever engine the cycle sweep built); a result without that measurement
shows them as not measured."""

from __future__ import annotations

import pytest

from bench import report
from fpga_sim import profiles


def _result(compute: int, total: int, clock_hz: float, bit_exact: bool = True) -> dict:
    walltime = {"rows": [{"N": 13, "n": 64, "methods": {
        name: {"median_s": 1e-3} for name in (
            "conventional_augment", "conventional_augment_1thread", "block_augment",
            "blas_block_augment", "blas_block_augment_1thread", "cosim_round_trip")}}]}
    config = {"profile": "board-l36", "lanes": 36, "in_words": 4, "out_words": 8,
              "max_n": 64, "max_state": 613, "clock_hz": clock_hz, "clock_kind": "assumed",
              "clock_source": "a test clock", "rtl_sha256": "",
              "row": {"compute_cycles": compute, "total_cycles": total,
                      "bit_exact": bit_exact}}
    return {"cycles": [], "walltime": walltime, "target_config": config}


def _by_start(rows: list[dict]) -> dict:
    return {t["target"].split(" (")[0]: t for t in rows}


def test_targets_use_the_profile_clock_and_state_it():
    # 30,000 cycles: 0.24 ms at 125 MHz (a pass there), 0.3 ms at 100 MHz (a miss)
    rows = _by_start(report.targets(_result(30_000, 31_000, 100e6)))
    cycles = rows["compute cycles, n=64 N=13"]
    assert cycles["status"] == "pass" and cycles["value"] == 30_000
    assert ("board-l36: LANES 36, IN_WORDS 4, OUT_WORDS 8, MAX_N 64, MAX_STATE 613"
            in cycles["target"])
    time = rows["compute time at the profile's clock"]
    assert "100 MHz, assumed" in time["target"]
    assert time["value"] == pytest.approx(30_000 / 100e6) and time["status"] == "miss"
    speedup = rows["speed-up over the paper's 15.6 ms"]
    assert speedup["value"] == pytest.approx(0.015615 / (30_000 / 100e6))
    assert speedup["status"] == "miss"  # 52x < 58x
    fpga = next(t for t in report.targets(_result(30_000, 31_000, 100e6))
                if t["target"].startswith("modeled FPGA time"))
    assert fpga["value"] == pytest.approx(31_000 / 100e6) and "100 MHz" in fpga["target"]


def test_limits_are_the_issue_8_targets():
    rows = _by_start(report.targets(_result(33_501, 34_000, 250e6, bit_exact=False)))
    assert rows["compute cycles, n=64 N=13"]["limit"] == 33_500
    assert rows["compute cycles, n=64 N=13"]["status"] == "miss"
    assert "NOT bit-exact" in rows["compute cycles, n=64 N=13"]["note"]
    assert rows["compute time at the profile's clock"]["limit"] == 0.27e-3
    assert rows["speed-up over the paper's 15.6 ms"]["limit"] == 58


def test_result_without_the_profile_run_is_not_measured():
    res = _result(30_000, 31_000, 125e6)
    del res["target_config"]
    rows = report.targets(res)
    timed = [t for t in rows if "compute" in t["target"] or "FPGA time" in t["target"]]
    assert len(timed) == 4 and all(t["status"] == "not measured" for t in timed)
    assert "not measured" in report.md_targets_config(res.get("target_config"))


def test_target_profile_is_the_36_lane_one():
    p = report.target_profile()
    assert p is not None and p.lanes == 36
    assert p.name in profiles.names()
    text = report.md_targets_config({
        "profile": p.name, "lanes": p.lanes, "in_words": p.in_words, "out_words": p.out_words,
        "max_n": p.max_n, "max_state": p.max_state, "clock_hz": p.clock_hz,
        "clock_kind": p.clock_kind, "clock_source": p.clock_source, "row": {}})
    assert f"IN_WORDS {p.in_words}, OUT_WORDS {p.out_words}" in text
    assert f"{p.clock_hz / 1e6:.5g} MHz, {p.clock_kind}" in text
