"""Engine 2.0 cycle targets (issue 13), measured through the coprocessor.

    python -m bench.engine_cycles                         # LANES 36, IN_WORDS 4, OUT_WORDS 8
    python -m bench.engine_cycles --lanes 36 6 1 --configs 4:8 1:4 --json cycles.json

For each engine configuration (LANES, IN_WORDS:OUT_WORDS; MAX_N = 64, MAX_STATE = 613)
it runs, through ``fpga_sim.Coprocessor`` (Verilator model, the sim harness, the
engine's own AXI4-Lite counters), the jobs of the issue's cycle targets:

* n = 64, N = 13 dense Jacobians (every dv column nonzero: DV_COLS = 0x1FFF);
* n = 64, N = 13 Civera-sparse (dv columns 7..12 zero: the Coprocessor sets DV_COLS = 0x7F
  and sends the packed stream, DV_PACKED);
* n = 8, N = 613 Civera-sparse;

checks every result bit for bit against ``fpga_sim.block_augment``, and prints COMPUTE,
CYCLES and MULS next to ``engine_format.compute_model`` (with the input overlap of
``in_words``) and the targets. The counters are exact cycle counts of the RTL, so one run
is the measurement (they do not vary between runs).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from fpga_sim import Limits, block_augment
from fpga_sim import engine_format as fmt
from fpga_sim.coprocessor import Coprocessor
from fpga_sim.scenarios import random_scenario

# (name, N, n, dense)
DENSE_64 = ("dense n=64 N=13", 13, 64, True)  # also issue 8's job (bench.main's targets)
JOBS = (DENSE_64, ("Civera n=64 N=13", 13, 64, False), ("Civera n=8 N=613", 613, 8, False))


def targets(name: str, lanes: int, out_words: int, compute: int, total: int) -> list[str]:
    """The issue's targets that apply to this row, each 'ok' or 'MISSED'."""
    if lanes != 36:
        return []
    out = []
    if name.startswith("dense"):
        out.append(f"COMPUTE <= 31,000: {'ok' if compute <= 31_000 else 'MISSED'}")
        out.append(f"CYCLES <= COMPUTE + 1,000: {'ok' if total <= compute + 1000 else 'MISSED'}")
    elif name == "Civera n=64 N=13" and out_words == 8:
        out.append(f"CYCLES <= 17,000: {'ok' if total <= 17_000 else 'MISSED'}")
    elif name == "Civera n=8 N=613":
        out.append(f"CYCLES <= 9,000: {'ok' if total <= 9_000 else 'MISSED'}")
    return out


def run(lanes_list, configs, log=print, jobs=JOBS, limits: Limits | None = None) -> list[dict]:
    """One row per job of ``jobs`` (default: the issue's three) on an engine of each
    LANES and (IN_WORDS, OUT_WORDS) of ``configs``, MAX_N / MAX_STATE from ``limits``
    (default 64 / 613)."""
    limits = limits or Limits(max_n=64, max_state=613)
    rows = []
    for lanes in lanes_list:
        for in_w, out_w in configs:
            t0 = time.perf_counter()
            cop = Coprocessor(lanes=lanes, limits=limits,
                              out_words=out_w, in_words=in_w, timeout_s=600.0,
                              build_log=lambda m: None, log=lambda m: None).start()
            log(f"LANES={lanes} IN_WORDS={in_w} OUT_WORDS={out_w}: ready in "
                f"{time.perf_counter() - t0:.0f} s")
            try:
                for name, N, n, dense in jobs:
                    rng = np.random.default_rng(1000 * N + n)
                    job = random_scenario(rng, (N - 13) // 6, n, dense=dense)
                    r = cop.compute(job.P, job.dydxv, job.dydhd, job.padd)
                    exact = bool(np.array_equal(
                        r.covariance.view(np.uint64),
                        block_augment(job.P, job.dydxv, job.dydhd, job.padd).view(np.uint64)))
                    k = bin(r.dv_cols).count("1")
                    hello = cop.hello
                    lm, la = hello.fp_latency & 0xFF, (hello.fp_latency >> 8) & 0xFF
                    model = fmt.compute_model(n, N, lanes, lm, la, k,
                                              (hello.geometry >> 24) & 0xFF,
                                              (hello.geometry >> 16) & 0xFF, in_words=in_w,
                                              padd_mode=fmt.padd_mode_of(job.padd),
                                              packed=r.dv_cols != fmt.ALL_COLS)
                    row = {"lanes": lanes, "in_words": in_w, "out_words": out_w, "job": name,
                           "N": N, "n": n, "dv_cols": r.dv_cols, "k": k,
                           "compute_cycles": r.compute_cycles, "total_cycles": r.total_cycles,
                           "multiplications": r.multiplications,
                           "model_compute": model["compute"], "model_exact": model["exact"],
                           "model_input_bound": model["input_bound"],
                           "in_words_sent": r.in_words,
                           "in_beats": -(-r.in_words // in_w),
                           "out_beats": r.out_beats, "bit_exact": exact,
                           "targets": targets(name, lanes, out_w, r.compute_cycles,
                                              r.total_cycles)}
                    rows.append(row)
                    log(f"  {name:18s} K={k:2d}  COMPUTE {r.compute_cycles:>9,} (model "
                        f"{model['compute']:,})  CYCLES {r.total_cycles:>9,}  MULS "
                        f"{r.multiplications:>9,}  {'bit-exact' if exact else 'MISMATCH'}"
                        + "".join(f"  [{t}]" for t in row["targets"]))
            finally:
                cop.close()
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.engine_cycles", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--lanes", type=int, nargs="+", default=[36])
    p.add_argument("--configs", nargs="+", default=["4:8"],
                   help="IN_WORDS:OUT_WORDS per engine build (default 4:8)")
    p.add_argument("--json", default=None, help="write the rows to this file")
    args = p.parse_args(argv)
    configs = [tuple(int(v) for v in c.split(":")) for c in args.configs]
    rows = run(args.lanes, configs)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    missed = [r for r in rows if any("MISSED" in t for t in r["targets"])]
    bad = [r for r in rows if not r["bit_exact"]]
    return 1 if missed or bad else 0


if __name__ == "__main__":
    sys.exit(main())
