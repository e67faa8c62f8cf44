"""The hardware profiles: the committed table loads, is what ``python -m bench.profiles``
makes from bench/synth.json, its default has a placed-and-routed clock; the RTL hash, the
link-time arithmetic, unknown names, and the Coprocessor's use of a profile (no simulator
started here)."""

from __future__ import annotations

import dataclasses
import io
import json
import shutil
import subprocess
from pathlib import Path

import pytest

from bench import profiles as gen
from fpga_sim import Coprocessor, Limits
from fpga_sim import profiles as fp

ROOT = Path(__file__).resolve().parents[2]


def test_committed_table_loads_and_default_is_placed_and_routed():
    table = fp.load(fp.PROFILES_JSON)
    assert table.names and table.default_name in table.names
    default = fp.default()
    assert default.placed_and_routed and default.clock_kind == fp.PLACE_AND_ROUTE
    assert "nextpnr-ecp5" in default.clock_source and "MHz achieved" in default.clock_source
    for p in table.profiles.values():
        assert p.lanes >= 1 and p.out_words >= 1 and p.in_words >= 1
        assert p.max_n >= 1 and p.max_state >= 13 and p.clock_hz > 0
        assert p.link.bandwidth_bytes_per_s <= p.link.nominal_bytes_per_s
        assert p.link.source and p.device and "\n" not in p.clock_source
        if not p.placed_and_routed:
            assert p.clock_source.startswith("assumed"), p.clock_source
        for key in ("lut", "ff", "dsp", "bram"):
            assert p.resources[key]["available"] > 0


def _git_has(commit: str) -> bool:
    return subprocess.run(["git", "-C", str(ROOT), "cat-file", "-e", f"{commit}^{{commit}}"],
                          capture_output=True, check=False).returncode == 0


def test_committed_table_is_generated_from_synth_json():
    """Every clock and resource figure comes from a bench/synth.json record: the committed
    table is exactly what the generator writes (rerun `python -m bench.profiles`)."""
    synth = json.loads(gen.SYNTH_JSON.read_text())
    commits = {str(r.get("rtl", {}).get("git_commit", ""))
               for r in synth["targets"].values() if not r.get("rtl", {}).get("rtl_dirty", True)}
    if not all(_git_has(c) for c in commits if c):
        pytest.skip("a record's commit is not in this clone (shallow?): hashes unknown here")
    table, _ = gen.build_table(synth)
    assert gen.render(table) == fp.PROFILES_JSON.read_text(), \
        "fpga_sim/profiles.json is out of date: run python -m bench.profiles"
    for row in table["profiles"]:
        if row["clock_kind"] == fp.PLACE_AND_ROUTE:
            rec = synth["targets"][row["records"]["clock_and_resources"]]
            assert row["clock_hz"] == min(v["achieved_mhz"] for v in rec["fmax"].values()) * 1e6
            assert row["resources"]["lut"]["used"] == rec["utilization"]["TRELLIS_COMB"]["used"]
            assert rec["params"]["LANES"] == row["lanes"]


def test_generator_picks_the_pnr_record_with_most_lanes():
    """A synthetic synth.json: a LANES = 6 P&R record becomes the default over LANES = 1,
    the xc7 profile's clock is the default's, marked assumed; records of other RTL keep
    their (different) hash."""
    def pnr(lanes, mhz):
        return {"top": "cov_engine", "flow": "ecp5", "params": {"LANES": lanes, "MAX_N": 64,
                "MAX_STATE": 613}, "summary": {}, "seed": 1, "device": "LFE5UM5G-85F",
                "fmax": {"clk": {"achieved_mhz": mhz, "constraint_mhz": 125}},
                "rtl": {"git_commit": "abc", "rtl_dirty": False, "rtl_tree_sha256": "f" * 64},
                "utilization": {c: {"used": 10, "available": 100} for c in
                                ("TRELLIS_COMB", "TRELLIS_FF", "MULT18X18D", "DP16KD",
                                 "TRELLIS_RAMW")}}
    synth = {"tools": {}, "targets": {
        "a": pnr(1, 90.0), "b": pnr(6, 126.5),
        "c": {"top": "cov_engine", "flow": "xc7", "params": {"LANES": 36, "MAX_N": 64,
              "MAX_STATE": 613}, "rtl": {"rtl_dirty": True},
              "summary": {"luts": 1000, "ffs": 2000, "dsp": 400, "bram36_equiv": 50.0}}}}
    table, skipped = gen.build_table(synth)
    assert skipped == []
    assert table["default"] == "ecp5-85f-l6"
    rows = {r["name"]: r for r in table["profiles"]}
    assert rows["ecp5-85f-l6"]["clock_hz"] == 126.5e6
    assert rows["ecp5-85f-l1"]["clock_hz"] == 90.0e6
    z = rows["xczu7ev-l36"]
    assert z["clock_kind"] == fp.ASSUMED and z["clock_hz"] == 126.5e6
    assert z["resources"]["lut"] == {"used": 1000, "available": 230_400,
                                     "unit": "LUT (LUT1-6)"}
    assert z["rtl_sha256"] == "" and "unknown" in z["clock_source"]
    assert rows["ecp5-85f-l6"]["rtl_sha256"] == "f" * 64
    parsed = fp.parse(table)
    assert parsed.profiles["ecp5-85f-l6"].placed_and_routed


def test_unknown_profile_lists_the_names():
    with pytest.raises(ValueError) as info:
        fp.get("no-such-board")
    for name in fp.names():
        assert name in str(info.value)
    with pytest.raises(ValueError, match="no-such-board"):
        Coprocessor(profile="no-such-board")


def test_link_time_arithmetic():
    link = fp.LinkModel("test link", bandwidth_bytes_per_s=400e6, nominal_bytes_per_s=500e6,
                        latency_s=2e-6, source="test")
    assert link.time_s(8_000_000) == pytest.approx(8e6 / 400e6 + 2 * 2e-6)
    assert link.time_s(0, transfers=3) == pytest.approx(6e-6)
    p = dataclasses.replace(fp.default(), link=link)
    # n = 64, N = 13: 6,322 words in, 78,912 out
    assert p.link_time_s(6_322, 78_912) == pytest.approx(8 * 85_234 / 400e6 + 4e-6)


def test_rtl_hash_definition(tmp_path):
    """sha256 over rtl/*.v and *.vh in name order, each as name, NUL, 8-byte length, data;
    the same folder hashes the same, any change of a file changes it."""
    rtl = ROOT / "rtl"
    import hashlib
    h = hashlib.sha256()
    for path in sorted([*rtl.glob("*.v"), *rtl.glob("*.vh")], key=lambda p: p.name):
        data = path.read_bytes()
        h.update(path.name.encode() + b"\0" + len(data).to_bytes(8, "little") + data)
    assert fp.rtl_hash(rtl) == h.hexdigest() == fp.rtl_hash()  # the simulated RTL is rtl/
    copy = tmp_path / "rtl"
    shutil.copytree(rtl, copy)
    (copy / "README.md").write_text("docs do not count")
    assert fp.rtl_hash(copy) == h.hexdigest()
    with open(copy / "cov_engine.v", "a") as f:
        f.write("// changed\n")
    assert fp.rtl_hash(copy) != h.hexdigest()


def test_rtl_mismatch_names_both_hashes():
    here = fp.rtl_hash()
    same = dataclasses.replace(fp.default(), rtl_sha256=here)
    assert fp.rtl_mismatch(same) is None
    other = dataclasses.replace(fp.default(), rtl_sha256="0123456789ab" + "0" * 52)
    text = fp.rtl_mismatch(other)
    assert here[:12] in text and "0123456789ab" in text and other.name in text
    unknown = dataclasses.replace(fp.default(), rtl_sha256="")
    assert "unknown" in fp.rtl_mismatch(unknown) and here[:12] in fp.rtl_mismatch(unknown)


def test_coprocessor_takes_the_profile():
    default = fp.default()
    cop = Coprocessor()
    assert cop.profile == default
    assert (cop.lanes, cop.clock_hz) == (default.lanes, default.clock_hz)
    assert cop.config.engine.out_words == default.out_words
    assert cop.limits == Limits(max_n=default.max_n, max_state=default.max_state)
    assert cop.clock_source == f"profile {default.name}: {default.clock_source}"
    for name in fp.names():
        p = fp.get(name)
        cop = Coprocessor(profile=name)
        assert (cop.lanes, cop.config.engine.out_words, cop.clock_hz) == \
            (p.lanes, p.out_words, p.clock_hz)
    # explicit values win, and the clock source says so
    cop = Coprocessor(lanes=6, clock_hz=100e6, out_words=8)
    assert (cop.lanes, cop.clock_hz, cop.config.engine.out_words) == (6, 100e6, 8)
    assert cop.clock_source.startswith(f"clock_hz 100 MHz given, overriding profile "
                                       f"{default.name}")


def test_coprocessor_profile_warnings():
    """The start-up warnings: other RTL (both hashes named), another configuration."""
    here = fp.rtl_hash()
    matching = dataclasses.replace(fp.default(), rtl_sha256=here)
    assert Coprocessor(profile=matching).profile_warnings() == []
    other = dataclasses.replace(matching, rtl_sha256="ab" * 32)
    (text,) = Coprocessor(profile=other).profile_warnings()
    assert here[:12] in text and "abababababab" in text
    warnings = Coprocessor(profile=matching, lanes=matching.lanes + 1).profile_warnings()
    assert len(warnings) == 1 and f"LANES {matching.lanes + 1} (profile {matching.lanes})" \
        in warnings[0]


def test_printed_table_marks_only_profiles_of_other_rtl():
    """The printed table's `*` and its footnote appear only for a profile whose RTL hash is
    not this checkout's."""
    table = json.loads(fp.PROFILES_JSON.read_text())
    current = fp.rtl_hash(ROOT / "rtl")
    for row in table["profiles"]:
        row["rtl_sha256"] = current
    out = io.StringIO()
    gen.print_table(table, out)
    assert "*" not in out.getvalue() and "every profile is of the RTL" in out.getvalue()

    table["profiles"][0]["rtl_sha256"] = "0" * 64
    out = io.StringIO()
    gen.print_table(table, out)
    marked = [line for line in out.getvalue().splitlines() if "0000000000" in line]
    assert len(marked) == 1 and "0000000000*" in marked[0]
    assert "(* = not the RTL in this checkout" in out.getvalue()
