"""pytest entry for the covariance engine rtl/cov_engine.v.

CI part (``pytest -m "not slow" tests/rtl/test_cov_engine.py``):
* ``verilator --lint-only -Wall`` of cov_engine with its submodules, LANES 1, 6, 36;
* per LANES in {1, 6, 36}: one Verilator build (small config MAX_N=16, MAX_STATE=49)
  into build/sim/engine_<config>/ and one simulator run of the cocotb module
  cocotb_cov_engine.py: registers, bit-exact jobs (m in {0, 1, 5}, n in {1, 2, 3, 7, 16},
  shared and per-feature Padd), back-pressure and gaps, output stall patterns, every
  error path; and LANES = 1 and 6 with OUT_WORDS = 8 (512-bit output stream) and with
  IN_WORDS = 4 (256-bit input stream, compute overlapping the input; LANES = 36 slow).

Slow part (``-m slow``): the big config (MAX_N=64, MAX_STATE=613) per LANES with an
n = 64, N = 13 job and an n = 16, N = 133 job, bit-exact and counters checked; LANES = 36
with OUT_WORDS = 8, dense and Civera-sparse.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent.parent
RTL = ROOT / "rtl"
BUILD = ROOT / "build" / "sim"
sys.path.insert(0, str(TESTS))

ENGINE_SOURCES = ("cov_engine.v", "cov_engine_in.v", "cov_engine_regs.v", "cov_engine_sched.v",
                  "cov_engine_lanes.v", "cov_engine_obuf.v", "cov_engine_opack.v",
                  "cov_engine_skid.v", "cov_engine_ram.v")
CI_LANES = (1, 6, 36)
OUT_WORDS = {1: 1, 6: 2, 36: 4}
OPT_FAST = os.environ.get("COV_OPT_FAST", "-O2")


def fp_sources() -> list[Path]:
    """fp_mul / fp_add with their helpers (COV_FP_DIR overrides, for a private stand-in)."""
    fp_dir = Path(os.environ.get("COV_FP_DIR", RTL))
    return sorted(p for p in fp_dir.glob("fp_*.v"))


def sources() -> list[Path]:
    return [RTL / s for s in ENGINE_SOURCES] + fp_sources()


def config_name(lanes: int, max_n: int, max_state: int, out_words: int,
                in_words: int = 1) -> str:
    return f"engine_L{lanes}_N{max_n}_S{max_state}_O{out_words}_I{in_words}"


def _runner():
    from cocotb_tools.runner import Verilator

    class LeanVerilator(Verilator):
        """No --public-flat-rw (docs/toolchain.md); only the top's ports are made visible."""

        def _build_command(self):
            cmds = super()._build_command()
            cmds[0] = [a for a in cmds[0] if a != "--public-flat-rw"]
            # the PyPI wheel's verilated.mk leaves the PCH include option empty
            cmds[1] = [*cmds[1], "CFG_CXXFLAGS_PCH_I=-include", f"OPT_FAST={OPT_FAST}",
                       "OPT_SLOW=-O1", "OPT_GLOBAL=-O1"]
            return cmds

    return LeanVerilator()


@functools.cache
def build(lanes: int, max_n: int, max_state: int, out_words: int, in_words: int = 1):
    """Build one configuration once per session; returns (runner, build_dir)."""
    name = config_name(lanes, max_n, max_state, out_words, in_words)
    build_dir = BUILD / name
    build_dir.mkdir(parents=True, exist_ok=True)
    vlt = build_dir / "public_ports.vlt"
    vlt.write_text('`verilator_config\npublic_flat_rw -module "cov_engine" -var "*"\n')
    runner = _runner()
    runner.build(
        sources=[*sources(), vlt], includes=[RTL], hdl_toplevel="cov_engine",
        parameters={"LANES": lanes, "MAX_N": max_n, "MAX_STATE": max_state,
                    "OUT_WORDS": out_words, "IN_WORDS": in_words},
        build_args=["--x-assign", "fast", "--x-initial", "fast", "-O3",
                    "-Wno-fatal", "-Wno-lint", "-Wno-style"],
        build_dir=build_dir, always=False, log_file=build_dir / "build.log")
    return runner, build_dir


def run(lanes: int, max_n: int, max_state: int, testcases: list[str], env: dict | None = None,
        out_words: int | None = None, tag: str = "ci", in_words: int = 1):
    out_words = out_words or OUT_WORDS[lanes]
    runner, build_dir = build(lanes, max_n, max_state, out_words, in_words)
    extra = {"PYTHONPATH": os.pathsep.join([str(ROOT), str(TESTS),
                                            os.environ.get("PYTHONPATH", "")])}
    extra.update(env or {})
    runner.test(test_module="cocotb_cov_engine", hdl_toplevel="cov_engine",
                hdl_toplevel_lang="verilog",
                testcase=testcases, build_dir=build_dir, test_dir=build_dir,
                extra_env=extra, results_xml=str(build_dir / f"results_{tag}.xml"),
                log_file=build_dir / f"sim_{tag}.log")


@pytest.mark.parametrize("lanes", CI_LANES)
@pytest.mark.parametrize("in_words", (1, 2, 4))
def test_lint(lanes, in_words):
    cmd = ["verilator", "--lint-only", "-Wall", f"-I{RTL}", "--top-module", "cov_engine",
           f"-GLANES={lanes}", f"-GIN_WORDS={in_words}", *map(str, sources())]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "%Warning" not in res.stderr and "%Error" not in res.stderr, res.stderr


@pytest.mark.parametrize("lanes", CI_LANES)
def test_engine(lanes):
    run(lanes, 16, 49, ["registers", "jobs_bit_exact", "backpressure_and_gaps",
                        "output_stalls", "error_paths"])


@pytest.mark.parametrize("lanes", (1, 6))
def test_engine_out8(lanes):
    """OUT_WORDS = 8 (a 512-bit output stream); at LANES = 1 a beat spans 8 tiles."""
    run(lanes, 16, 49, ["registers", "jobs_bit_exact", "backpressure_and_gaps",
                        "output_stalls"], out_words=8, tag="o8")


@pytest.mark.parametrize("lanes", (1, 6, pytest.param(36, marks=pytest.mark.slow)))
def test_engine_in4(lanes):
    """IN_WORDS = 4 (a 256-bit input stream, 4 words written a cycle): jobs bit-exact with
    the counters of the overlap model, input gaps and output back-pressure, errors."""
    run(lanes, 16, 49, ["registers", "jobs_bit_exact", "backpressure_and_gaps", "error_paths"],
        tag="i4", in_words=4)


@pytest.mark.slow
@pytest.mark.parametrize("lanes", CI_LANES)
def test_engine_big(lanes):
    """n = 64 (N = 13) and n = 16 (N = 133) on the big configuration."""
    run(lanes, 64, 613, ["jobs_bit_exact"], env={"COV_JOBS": "0:64:s,20:16:f,1:64:f"},
        out_words=4, tag="big")


@pytest.mark.slow
def test_engine_big_out8():
    """LANES = 36, OUT_WORDS = 8 on the big configuration, dense and Civera-sparse."""
    run(36, 64, 613, ["jobs_bit_exact", "output_stalls"],
        env={"COV_JOBS": "0:64:s,0:64:sz,20:16:f"}, out_words=8, tag="big8")
