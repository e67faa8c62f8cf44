"""pytest entry of the 4-state X check of rtl/cov_engine.v (cocotb_engine_xprop_icarus.py),
issue 17 item 3: one small configuration under Icarus Verilog through cocotb, no X or Z
on any output port after reset, jobs bit-exact.

Finding (recorded, not a failure): `m_axis_tdata`, `m_axis_tkeep` and `m_axis_tlast`
are X in the cycle after a reset of the output register slice (the hard reset, a job
start) until the slice's first stalled beat, while `m_axis_tvalid` is low, where
AXI4-Stream makes them don't-cares (here cycles 1 and 273 after reset). Cause: in
cov_engine_skid neither data register is reset (the datapath convention of
rtl/README.md), and in the cycle after a reset (`s_ready_q` low, `m_ready_i` high,
`tmp_out`) the output register takes the temporary register, which holds X until the
first stalled beat. Resetting both (`m_data_q` and `t_data_q`, two lines) removes it;
`t_data_q` alone does not (with `tready` low during reset the output register stays X
until its first load). The test fails on any other X, and on X in the payload while
`tvalid` is high.

Slow only (CI runs ``-m "not slow"`` and has no Icarus):
    bash scripts/setup_iverilog.sh && python -m pytest -m slow tests/rtl/test_engine_xprop_icarus.py

If iverilog is missing the test fails (it does not skip): whoever selects it asked for
the 4-state run, and a skip would read as a pass.

Configuration: LANES 1, MAX_N 1, MAX_STATE 13 (the smallest the engine's elaboration
checks allow), OUT_WORDS 4, IN_WORDS 1. The ports checked are read from the port list
of rtl/cov_engine.v, not named here.

Icarus 11 (Debian's) does not accept an elaboration-time ``$error`` in a generate block
(a SystemVerilog elaboration task; Verilator and Yosys take it). The build therefore
compiles a copy of rtl/ in which exactly those statements are commented out and nothing
else differs (checked below); for the parameters used no such block is elaborated, which
``verilator --lint-only`` of the same parameters confirms first, so the hardware
simulated is the hardware of rtl/.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
sys.path.insert(0, str(TESTS))

import test_cov_engine as eng  # noqa: E402  (engine sources, paths)

PARAMS = {"LANES": 1, "MAX_N": 1, "MAX_STATE": 13, "OUT_WORDS": 4, "IN_WORDS": 1}
# a statement `$error("...");` alone on its line: the elaboration checks of rtl/
ELAB_ERROR = re.compile(r'^(\s*)(\$error\(".*"\);)\s*$')
PORT = re.compile(r"^\s*(input|output)\s+(?:wire|reg)?\s*(?:signed\s*)?(?:\[[^\]]*\])?\s*(\w+)")


def engine_ports() -> tuple[list[str], list[str]]:
    """(inputs, outputs) of module cov_engine, from its ANSI port list."""
    text = (eng.RTL / "cov_engine.v").read_text()
    start = text.index("module cov_engine")
    body = text[start:]
    # the port list: after the parameter list `#( ... )`, up to the line `);`
    ports = body[body.index(")\n", body.index("#(")) + 1:]
    ports = ports[:re.search(r"^\);", ports, re.M).start()]
    inputs, outputs = [], []
    for line in ports.splitlines():
        m = PORT.match(line.split("//")[0])
        if m:
            (inputs if m.group(1) == "input" else outputs).append(m.group(2))
    declared = len(re.findall(r"^\s*(?:input|output|inout)\b", ports, re.M))
    assert declared == len(inputs) + len(outputs), "a port declaration was not parsed"
    assert "clk" in inputs and "rst" in inputs and len(outputs) >= 15, (inputs, outputs)
    return inputs, outputs


def icarus_sources(dest: Path) -> list[Path]:
    """Copies of the engine sources (and the include file) with the elaboration-time
    `$error` statements commented out; asserts that no other line differs."""
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    out = []
    for src in [*eng.sources(), *eng.RTL.glob("*.vh")]:
        lines = src.read_text().splitlines(keepends=True)
        new = [ELAB_ERROR.sub(r"\1// (not for Icarus 11) \2", ln.rstrip("\n")) + "\n"
               if ELAB_ERROR.match(ln.rstrip("\n")) else ln for ln in lines]
        changed = [a for a, b in zip(lines, new, strict=True) if a != b]
        assert all("$error(" in a for a in changed)
        (dest / src.name).write_text("".join(new))
        if src.suffix == ".v":
            out.append(dest / src.name)
    return out


def lint_params():
    """The parameters are legal: Verilator elaborates rtl/ (with its $error checks)."""
    cmd = ["verilator", "--lint-only", "-Wall", f"-I{eng.RTL}", "--top-module", "cov_engine",
           *[f"-G{k}={v}" for k, v in PARAMS.items()], *map(str, eng.sources())]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0 and "%Error" not in res.stderr, res.stdout + res.stderr


@pytest.mark.slow
def test_engine_no_x_after_reset_icarus():
    assert shutil.which("iverilog") and shutil.which("vvp"), (
        "Icarus Verilog is not installed: run `bash scripts/setup_iverilog.sh`")
    from cocotb_tools.runner import get_results, get_runner

    inputs, outputs = engine_ports()
    lint_params()
    name = eng.config_name(PARAMS["LANES"], PARAMS["MAX_N"], PARAMS["MAX_STATE"],
                           PARAMS["OUT_WORDS"], PARAMS["IN_WORDS"])
    build_dir = eng.BUILD / f"{name}_icarus"
    build_dir.mkdir(parents=True, exist_ok=True)
    sources = icarus_sources(build_dir / "src")
    runner = get_runner("icarus")
    runner.build(sources=sources, includes=[build_dir / "src"], hdl_toplevel="cov_engine",
                 parameters=PARAMS, build_args=["-Wall"], timescale=("1ns", "1ps"),
                 build_dir=build_dir, always=True, log_file=build_dir / "build.log")
    summary_file = build_dir / "xprop.json"
    summary_file.unlink(missing_ok=True)
    env = {"PYTHONPATH": os.pathsep.join([str(eng.ROOT), str(TESTS),
                                          os.environ.get("PYTHONPATH", "")]),
           "COV_OUTPUTS": ",".join(outputs), "COV_INPUTS": ",".join(inputs),
           "COV_XPROP_OUT": str(summary_file)}
    results = build_dir / "results.xml"
    try:
        runner.test(test_module="cocotb_engine_xprop_icarus", hdl_toplevel="cov_engine",
                    hdl_toplevel_lang="verilog", build_dir=build_dir, test_dir=build_dir,
                    extra_env=env, results_xml=str(results), log_file=build_dir / "sim.log")
    finally:
        summary = json.loads(summary_file.read_text()) if summary_file.exists() else None
        print(f"Icarus {PARAMS}: summary {summary}; the simulation's log: {build_dir}/sim.log")
    assert get_results(results) == (1, 0)   # the one cocotb test ran and passed
    assert summary is not None
    print(f"{len(outputs)} outputs checked each cycle for {summary['cycles_checked']} cycles "
          f"after reset: {outputs}")
    assert summary["caps"] == {"lanes": 1, "max_n": 1, "max_state": 13, "out_words": 4,
                               "in_words": 1}, summary["caps"]
    assert sorted(summary["outputs"]) == sorted(outputs)
    assert not summary["x_after_reset"], summary["x_after_reset"]
    payload_x = summary["payload_x_while_tvalid_low"]
    print("payload X while m_axis_tvalid low (allowed, see the module docstring): "
          + ", ".join(f"{k} in {v['count']} cycles {v['cycles']}" for k, v in payload_x.items()))
    assert set(payload_x) <= {"m_axis_tdata", "m_axis_tkeep", "m_axis_tlast"}, payload_x
    # the 4-state simulation really starts from X (unreset registers): else the check
    # above could not have failed
    assert summary["pre_reset_x"], "no output was X before reset"
