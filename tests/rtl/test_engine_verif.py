"""pytest entry of the engine's verification-depth tests (cocotb_engine_verif.py).

CI part (``pytest -m "not slow" tests/rtl/test_engine_verif.py``), on the CI builds of
test_cov_engine.py (MAX_N 16, MAX_STATE 49):
* LANES 6: AXI4-Lite timing variety, resets in the middle of a job, IEEE specials;
* LANES 1: resets in the middle of a job, IEEE specials;
* X-propagation: one small build (LANES 1, MAX_N 4, MAX_STATE 25, OUT_WORDS 1) with
  ``--x-assign unique --x-initial unique``, run with ``+verilator+rand+reset+2`` and
  ``+verilator+seed+`` 1, 2 and 3: every job bit-exact in each run, the result digests
  identical across the seeds, the unreset output register different (so the random
  initial values really were in effect).
Slow: IEEE specials and resets at LANES 36; X-propagation with seeds 4..9, and at LANES 6
(OUT_WORDS 2) with seeds 1..6.
"""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
sys.path.insert(0, str(TESTS))

import test_cov_engine as eng  # noqa: E402  (the engine builds and their sources)

CI_SEEDS = (1, 2, 3)
SLOW_SEEDS = (4, 5, 6, 7, 8, 9)
X_FLAGS = ["--x-assign", "unique", "--x-initial", "unique"]


def _env(extra: dict | None = None) -> dict:
    env = {"PYTHONPATH": os.pathsep.join([str(eng.ROOT), str(TESTS),
                                          os.environ.get("PYTHONPATH", "")])}
    env.update(extra or {})
    return env


def run(runner, build_dir: Path, testcases: list[str], tag: str, env: dict | None = None,
        plusargs: list[str] | None = None):
    runner.test(test_module="cocotb_engine_verif", hdl_toplevel="cov_engine",
                hdl_toplevel_lang="verilog", testcase=testcases, build_dir=build_dir,
                test_dir=build_dir, extra_env=_env(env), plusargs=plusargs or [],
                results_xml=str(build_dir / f"results_{tag}.xml"),
                log_file=build_dir / f"sim_{tag}.log")


@functools.cache
def build_x(lanes: int, max_n: int, max_state: int, out_words: int):
    """A build with Verilator's unique X values (random per run, set by the seed)."""
    name = eng.config_name(lanes, max_n, max_state, out_words) + "_xunique"
    build_dir = eng.BUILD / name
    build_dir.mkdir(parents=True, exist_ok=True)
    vlt = build_dir / "public_ports.vlt"
    vlt.write_text('`verilator_config\npublic_flat_rw -module "cov_engine" -var "*"\n')
    runner = eng._runner()
    lean_command = runner._build_command

    def quick_compile():
        # a small build run a few times: C++ -O1 compiles in about half the time of -O2
        cmds = lean_command()
        cmds[1] = [a if not a.startswith("OPT_FAST=") else "OPT_FAST=-O1" for a in cmds[1]]
        return cmds

    runner._build_command = quick_compile
    runner.build(
        sources=[*eng.sources(), vlt], includes=[eng.RTL], hdl_toplevel="cov_engine",
        parameters={"LANES": lanes, "MAX_N": max_n, "MAX_STATE": max_state,
                    "OUT_WORDS": out_words},
        build_args=[*X_FLAGS, "-O3", "-Wno-fatal", "-Wno-lint", "-Wno-style"],
        build_dir=build_dir, always=False, log_file=build_dir / "build.log")
    return runner, build_dir


@pytest.mark.parametrize(("lanes", "cases"), [
    (6, ["axil_timing", "reset_mid_job", "ieee_specials"]),
    (1, ["reset_mid_job", "ieee_specials"]),
])
def test_engine_verif(lanes, cases):
    runner, build_dir = eng.build(lanes, 16, 49, eng.OUT_WORDS[lanes])
    run(runner, build_dir, cases, tag="verif")


@pytest.mark.slow
def test_ieee_specials_l36():
    runner, build_dir = eng.build(36, 16, 49, eng.OUT_WORDS[36])
    run(runner, build_dir, ["ieee_specials", "reset_mid_job"], tag="verif")


def xprop(lanes: int, out_words: int, seeds: tuple[int, ...]):
    runner, build_dir = build_x(lanes, 4, 25, out_words)
    digests, pre = {}, {}
    for seed in seeds:
        out = build_dir / f"digest_{seed}.txt"
        out.unlink(missing_ok=True)
        run(runner, build_dir, ["xprop_jobs"], tag=f"x{seed}", env={"COV_DIGEST_OUT": str(out)},
            plusargs=["+verilator+rand+reset+2", f"+verilator+seed+{seed}"])
        digests[seed], pre[seed] = out.read_text().split()
    print(f"LANES {lanes} seeds {seeds}: result digest {set(digests.values())}, "
          f"m_axis_tdata before reset {pre}")
    assert len(set(digests.values())) == 1, digests
    assert len(set(pre.values())) == len(seeds), ("the random initial values were not "
                                                  f"in effect: {pre}")


def test_xprop_seeds():
    xprop(1, 1, CI_SEEDS)


@pytest.mark.slow
def test_xprop_seeds_deep():
    xprop(1, 1, CI_SEEDS + SLOW_SEEDS)
    xprop(6, 2, CI_SEEDS + SLOW_SEEDS[:3])
