"""Benchmark of the covariance engine: prints the cycle figures (not a timed test).

    python -m bench.engine_cocotb [--lanes 1 6 36] [--jobs 0:64:s,20:16:s] [--out-words 4]

Runs from a checkout only: it drives the cocotb testbench of tests/rtl.

For each LANES it builds (once, cached in build/sim/engine_L<l>_N64_S613_O<w>/) the big
configuration MAX_N=64, MAX_STATE=613, OUT_WORDS=w (4 unless --out-words), runs the jobs
through cocotb
(results checked bit for bit against fpga_sim.golden.block_augment) and prints
compute cycles, total cycles, the multiplication counter, the lower bounds and, for
n = 64, N = 13 at LANES = 36, pass/miss against the 33,500-cycle target.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1] / "tests" / "rtl"
sys.path.insert(0, str(TESTS))

import test_cov_engine as tce  # noqa: E402

from fpga_sim.counts import our_multiplications  # noqa: E402
from fpga_sim.engine_format import (  # noqa: E402
    PADD_SHARED,
    in_words,
    multiplications_issued,
    out_words,
)

TARGET = 33_500
PAPER_CYCLES = 1_951_875  # 0.015615 s at 125 MHz


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lanes", type=int, nargs="+", default=[1, 6, 36])
    ap.add_argument("--jobs", default="0:64:s,20:16:s,0:64:sz",
                    help="m:n:mode list (N = 13 + 6m; mode z: skip Civera's zero dv columns)")
    ap.add_argument("--out-words", type=int, default=4, choices=(1, 2, 4, 8),
                    help="OUT_WORDS of the build (64-bit words per output beat)")
    args = ap.parse_args(argv)

    rows = []
    for lanes in args.lanes:
        t0 = time.perf_counter()
        tce.build(lanes, 64, 613, args.out_words)
        t1 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "bench.json"
            tce.run(lanes, 64, 613, ["bench_jobs"], out_words=args.out_words, tag="bench",
                    env={"COV_BENCH_JOBS": args.jobs, "COV_BENCH_OUT": str(out)})
            if not out.is_file():
                print(f"LANES={lanes}: simulation failed, see build/sim/"
                      f"{tce.config_name(lanes, 64, 613, args.out_words)}/sim_bench.log")
                return 1
            got = json.loads(out.read_text())
        t2 = time.perf_counter()
        for r in got:
            r["build_s"], r["sim_s"] = t1 - t0, t2 - t1
        rows += got

    ok = True
    print()
    print(f"{'LANES':>5} {'n':>3} {'N':>4} {'compute':>9} {'model':>9} {'bound':>9} "
          f"{'bound*':>9} {'eff':>6} {'total':>9} {'in':>6} {'out_beats':>9} "
          f"{'muls':>9} {'design':>9}  result")
    for r in rows:
        L, n, N = r["lanes"], r["n"], r["N"]
        k = r["k"]
        bound = math.ceil(multiplications_issued(N, n, k) / L)
        bound_d = math.ceil(our_multiplications(n, N) / L)
        beats = math.ceil(out_words(N, n) / r["out_words"])
        verdict = "bit-exact" + ("" if k == 13 else f", K={k} dv columns (DV_COLS)")
        if r["compute"] > r["model_compute"]:
            verdict += f", output-bound ({beats:,} beats)"
        if L == 36 and n == 64 and N == 13 and k == 13:
            hit = r["compute"] <= TARGET
            ok &= hit
            verdict += f", {'PASS' if hit else 'MISS'} vs {TARGET:,} (paper {PAPER_CYCLES:,})"
        print(f"{L:>5} {n:>3} {N:>4} {r['compute']:>9,} {r['model_compute']:>9,} {bound:>9,} "
              f"{bound_d:>9,} {bound / r['compute']:>6.1%} {r['cycles']:>9,} "
              f"{in_words(N, n, PADD_SHARED):>6,} {beats:>9,} {r['muls']:>9,} "
              f"{our_multiplications(n, N):>9,}  {verdict}")
    print()
    print("compute: COMPUTE counter (first operand fetch to last result); model: rtl/README.md")
    print("bound: ceil(muls issued / LANES); bound*: ceil(docs/design.md §2 "
          "'78Nn+468n(n+1)/2+162n' / LANES); eff = bound / compute")
    print("total: CYCLES counter (START to last output beat, cocotbext-axi drivers, 64-bit "
          "input one word per cycle); in: input words; out_beats: output beats at "
          f"OUT_WORDS={args.out_words}")
    print("muls: MULS counter (= 78Nn + 468n(n-1)/2 + 390n; with K dv columns "
          "6KNn + 18Kn(n-1) + 21Kn + 117n); design: docs/design.md §2 count "
          "(diagonal blocks in full)")
    for L in sorted({r["lanes"] for r in rows}):
        r = next(x for x in rows if x["lanes"] == L)
        print(f"LANES={L}: build {r['build_s']:.0f} s (0 if cached), simulation {r['sim_s']:.0f} s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
