"""Smoke test of the benchmark: ``cov_accel_bench --quick`` runs end to end and
writes a complete result file, a Markdown report and the plots.

--quick runs the co-simulation on the default engine build (LANES = 36, shared
with the coprocessor tests through the Verilator build cache), a few small jobs
and n = 64 once, and reads the committed synthesis figures instead of synthesising.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench-quick")
    proc = subprocess.run([sys.executable, "-m", "bench.main", "--quick", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=900, check=False)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out, proc.stdout


def test_result_file_has_every_section(quick_run):
    from bench.main import RESULT_SECTIONS

    out, _ = quick_run
    res = json.loads((out / "results.json").read_text())
    for section in RESULT_SECTIONS:
        assert res.get(section), f"section {section!r} missing or empty"
    assert res["meta"]["mode"] == "quick"
    assert "committed bench/synth.json" in res["hardware"]["source"]


def test_cycles_and_counters_are_consistent(quick_run):
    out, _ = quick_run
    res = json.loads((out / "results.json").read_text())
    for r in res["cycles"]:
        assert r["compute_cycles"] >= r["lower_bound_compute_cycles"] > 0
        assert r["total_cycles"] > r["compute_cycles"]
    muls = {(r["N"], r["n"]): r for r in res["multiplications"]}
    assert muls[(13, 64)]["paper"] == 2_057_088
    assert muls[(13, 64)]["ours"] == 1_048_704
    assert muls[(13, 64)]["engine_counter"] is not None


def test_walltime_has_every_method_with_spread(quick_run):
    out, _ = quick_run
    res = json.loads((out / "results.json").read_text())
    for row in res["walltime"]["rows"]:
        assert set(row["methods"]) == {"conventional_augment", "conventional_augment_1thread",
                                       "block_augment", "blas_block_augment",
                                       "blas_block_augment_1thread", "cosim_round_trip"}
        for m in row["methods"].values():
            assert m["min_s"] <= m["median_s"] <= m["max_s"]
            assert m["runs"] >= 3
        assert row["modeled_fpga"]["total_s"] > 0


def test_targets_printed_and_outputs_written(quick_run):
    out, stdout = quick_run
    res = json.loads((out / "results.json").read_text())
    assert len(res["targets"]) >= 6
    assert all(t["status"] in ("pass", "miss", "info", "not measured") for t in res["targets"])
    assert stdout.count("[target]") == len(res["targets"])
    for name in res["plots"]:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "Table 3" in (out / "results.md").read_text()


def test_device_table_from_the_profiles(quick_run):
    """One row per hardware profile; the n = 64 device time is this run's CYCLES at the
    profile's clock plus its link, and the ratios are to the paper and this run's CPU."""
    from fpga_sim import profiles

    out, _ = quick_run
    res = json.loads((out / "results.json").read_text())
    rows = {d["profile"]: d for d in res["devices"]}
    assert list(rows) == profiles.names()
    measured = [d for d in rows.values() if "device_s" in d]
    assert measured, "the quick run (LANES = 36) measures at least the 36-lane profile"
    cycles = {r["lanes"]: r for r in res["cycles"] if (r["N"], r["n"]) == (13, 64)}
    (w,) = [r for r in res["walltime"]["rows"] if (r["N"], r["n"]) == (13, 64)]
    for d in measured:
        p = profiles.get(d["profile"])
        assert d["fpga_s"] == pytest.approx(cycles[p.lanes]["total_cycles"] / p.clock_hz)
        assert d["link_s"] == pytest.approx(p.link_time_s(6_322, 78_912))
        assert d["device_s"] == pytest.approx(d["fpga_s"] + d["link_s"])
        assert d["vs_paper"] == pytest.approx(0.015615 / d["device_s"])
        blas = w["methods"]["blas_block_augment"]["median_s"]
        assert d["vs_cpu_block"]["blas_block_augment"] == pytest.approx(blas / d["device_s"])
    text = (out / "results.md").read_text()
    assert "### Per device" in text and "Against this machine's CPU" in text
    assert "devices.png" in res["plots"]


def test_targets_on_the_36_lane_profile(quick_run):
    """Issue 8's cycle targets ran on the LANES 36 profile's engine configuration (one
    more engine than the sweep's), bit-exact, its COMPUTE the cycle model's, timed at the
    profile's clock."""
    from bench.report import target_profile

    out, _ = quick_run
    res = json.loads((out / "results.json").read_text())
    tc, p = res["target_config"], target_profile()
    assert (tc["profile"], tc["lanes"], tc["in_words"], tc["out_words"], tc["max_n"],
            tc["max_state"], tc["clock_hz"]) == (p.name, p.lanes, p.in_words, p.out_words,
                                                 p.max_n, p.max_state, p.clock_hz)
    row = tc["row"]
    assert row["bit_exact"] and (row["N"], row["n"], row["lanes"]) == (13, 64, 36)
    assert (row["in_words"], row["out_words"]) == (p.in_words, p.out_words)
    if row["model_exact"]:
        assert row["compute_cycles"] == row["model_compute"]
    (cycles,) = [t for t in res["targets"] if t["target"].startswith("compute cycles")]
    assert cycles["value"] == row["compute_cycles"] and p.name in cycles["target"]
    (time,) = [t for t in res["targets"] if t["target"].startswith("compute time")]
    assert time["value"] == pytest.approx(row["compute_cycles"] / p.clock_hz)
    assert f"{p.clock_hz / 1e6:.5g} MHz" in time["target"]
