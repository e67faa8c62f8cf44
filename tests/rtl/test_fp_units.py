"""pytest entry for the floating-point units rtl/fp_mul.v and rtl/fp_add.v.

CI part (``pytest -m "not slow" tests/rtl/test_fp_units.py``):
* ``verilator --lint-only -Wall`` on fp_mul and fp_add (with their helpers) and their
  register-wrapped tops fp_mul_io / fp_add_io, binary64 and binary32;
* the latency parameter checks: an fp_latency.vh below a unit's pipeline depth stops
  elaboration with its $error, a larger one elaborates (fp_delay pads);
* per unit and format: build with Verilator into build/sim/fp_<op>_<fmt>/ and run the
  cocotb module cocotb_fp_units.py (directed corner cases + FP_UNITS_COUNT mixed random
  vectors, default 20000, streamed one per clock, bit-exact vs numpy and SoftFloat;
  plus the reset test);
* a short run of the tb_fp_stream soak path (file-driven wrapper), so the soak
  plumbing is exercised in CI too.

Slow part (``-m slow``): the 1,000,000-vector soak per unit and format (fp_soak.py).
"""

from __future__ import annotations

import importlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
# fp_soak / cocotb_fp_units must be importable here and in the simulator (the cocotb
# runner passes this sys.path on as PYTHONPATH).
sys.path.insert(0, str(TESTS))
fs = importlib.import_module("fp_soak")

CASES = [(op, fmt) for fmt in ("b64", "b32") for op in fs.OPS]
IDS = [f"{op}-{fmt}" for op, fmt in CASES]
CI_COUNT = int(os.environ.get("FP_UNITS_COUNT", "20000"))


@pytest.mark.parametrize("op,fmt", CASES, ids=IDS)
def test_lint(op, fmt):
    f = fs.FORMATS[fmt]
    cmd = ["verilator", "--lint-only", "-Wall", f"-I{fs.RTL}", "--top-module", f"fp_{op}",
           f"-GEXP_W={f.exp_w}", f"-GFRAC_W={f.frac_w}"]
    cmd += [str(fs.RTL / s) for s in fs.RTL_SOURCES]
    res = subprocess.run(cmd, check=False, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "%Warning" not in res.stderr and "%Error" not in res.stderr, res.stderr


@pytest.mark.parametrize("op", fs.OPS)
def test_latency_parameter_checks(op, tmp_path):
    """fp_latency.vh below the pipeline depth stops elaboration ($error); above it the
    unit pads with fp_delay registers and elaborates lint-clean."""
    name = "FP_MUL_LATENCY" if op == "mul" else "FP_ADD_LATENCY"
    text = (fs.RTL / "fp_latency.vh").read_text()
    lat = int(re.search(rf"{name}\s*=\s*(\d+)", text).group(1))
    for value, ok in ((lat - 1, False), (lat + 3, True)):
        inc = tmp_path / f"lat{value}"
        inc.mkdir()
        (inc / "fp_latency.vh").write_text(re.sub(rf"({name}\s*=\s*)\d+", rf"\g<1>{value}",
                                                  text))
        cmd = ["verilator", "--lint-only", "-Wall", f"-I{inc}", "--top-module", f"fp_{op}"]
        cmd += [str(fs.RTL / s) for s in fs.RTL_SOURCES]
        res = subprocess.run(cmd, check=False, capture_output=True, text=True)
        if ok:
            assert res.returncode == 0 and "%Warning" not in res.stderr, res.stderr
        else:
            assert res.returncode != 0 and f"{name} must be at least {lat}" in res.stderr, \
                res.stderr


@pytest.mark.parametrize("fmt", ["b64", "b32"])
@pytest.mark.parametrize("op", fs.OPS)
def test_lint_io_wrapper(op, fmt):
    f = fs.FORMATS[fmt]
    cmd = ["verilator", "--lint-only", "-Wall", f"-I{fs.RTL}", "--top-module", f"fp_{op}_io",
           f"-GEXP_W={f.exp_w}", f"-GFRAC_W={f.frac_w}", str(fs.RTL / f"fp_{op}_io.v")]
    cmd += [str(fs.RTL / s) for s in fs.RTL_SOURCES]
    res = subprocess.run(cmd, check=False, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "%Warning" not in res.stderr, res.stderr


@pytest.mark.parametrize("op,fmt", CASES, ids=IDS)
def test_unit(op, fmt):
    runner, top, build_dir = fs.build_unit(op, fmt, stream=False)
    runner.test(test_module="cocotb_fp_units", hdl_toplevel=top,
                testcase=["stream_checked", "reset_clears_pipeline"],
                build_dir=build_dir, test_dir=build_dir,
                extra_env={"FP_OP": op, "FP_FMT": fmt, "FP_COUNT": str(CI_COUNT),
                           "FP_SEED": os.environ.get("FP_SEED", "1")},
                log_file=build_dir / "sim.log")


@pytest.mark.parametrize("op,fmt", [("mul", "b32"), ("add", "b64")],
                         ids=["mul-b32", "add-b64"])
def test_stream_smoke(op, fmt):
    f = fs.FORMATS[fmt]
    a, b = fs.random_vectors(f, op, 20000, seed=99)
    da, db = fs.directed_vectors(f, op)
    a = fs.np.concatenate([da, a])
    b = fs.np.concatenate([db, b])
    y = fs.run_stream(op, fmt, a, b, gaps=True)
    rep = fs.compare(f, op, a, b, y)
    assert rep.ok, rep.line() + "\n" + "\n".join(rep.examples)


@pytest.mark.slow
def test_soak_1m():
    assert fs.main(["--count", "1000000"]) == 0
