"""Benchmark of the simulated coprocessor's round trip against the numpy models.

    python -m bench.bridge                  # LANES=36, n = 8 and 64, N = 13
    python -m bench.bridge --direct         # per-beat stream drivers, no harness
    python -m bench.bridge --cases 8:13,64:13,16:133 --repeats 7

For each case, in the same run and on the same inputs: ``conventional_augment``
(Civera's J P J', BLAS), ``block_augment`` (the bit-exact golden model) and
``Coprocessor.compute`` (validation, socket, simulation, assembly). Medians of
``--repeats`` runs after one warm-up; the simulator result is checked bit for bit.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np

from fpga_sim.build import EngineConfig, build_engine
from fpga_sim.coprocessor import Coprocessor
from fpga_sim.golden import block_augment
from fpga_sim.reference import conventional_augment
from fpga_sim.scenarios import bridge_job
from fpga_sim.validation import Limits


def _median_time(fn, repeats: int) -> tuple[float, object]:
    out = fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _one_blas_thread(fn):
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return float("nan")
    with threadpool_limits(limits=1, user_api="blas"):
        return fn()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.bridge", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--lanes", type=int, default=36)
    parser.add_argument("--clock-hz", type=float, default=125e6)
    parser.add_argument("--cases", default="8:13,64:13", help="n:N pairs, comma separated")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--direct", action="store_true",
                        help="per-beat drivers on the engine ports instead of the sim harness")
    parser.add_argument("--max-n", type=int, default=64)
    parser.add_argument("--max-state", type=int, default=613)
    args = parser.parse_args(argv)
    cases = [tuple(int(v) for v in c.split(":")) for c in args.cases.split(",")]
    limits = Limits(max_n=args.max_n, max_state=args.max_state)
    config = EngineConfig(lanes=args.lanes, max_n=args.max_n, max_state=args.max_state)

    t0 = time.perf_counter()
    model = build_engine(config, harness=not args.direct)
    print(f"model {model.toplevel} {config.describe()}: "
          f"{'cached' if model.cached else 'built'} in {time.perf_counter() - t0:.2f} s")
    rng = np.random.default_rng(2012)
    rows = []
    with Coprocessor(lanes=args.lanes, clock_hz=args.clock_hz, limits=limits,
                     harness=not args.direct, log=lambda m: None) as cop:
        t_start = time.perf_counter()
        print(f"simulator running ({cop.pids}); start-up {time.perf_counter() - t_start:.2f} s")
        for n, N in cases:
            job = bridge_job(rng, N, n)
            t_conv, _ = _median_time(lambda job=job: conventional_augment(*job), args.repeats)
            t_conv1 = _one_blas_thread(lambda job=job: _median_time(
                lambda: conventional_augment(*job), args.repeats)[0])
            t_block, golden = _median_time(lambda job=job: block_augment(*job), args.repeats)
            cop.compute(*job)  # warm-up
            runs = sorted((cop.compute(*job) for _ in range(args.repeats)),
                          key=lambda r: r.wall_s)
            result = runs[len(runs) // 2]  # the median run, all its figures together
            t_cop = result.wall_s
            t_cop_min = runs[0].wall_s
            exact = np.array_equal(result.covariance.view(np.uint64), golden.view(np.uint64))
            rows.append((n, N, t_conv, t_block, t_cop, result, exact))
            print(f"n={n:3d} N={N:4d}: conventional_augment {t_conv * 1e3:8.2f} ms "
                  f"(1 BLAS thread {t_conv1 * 1e3:.2f} ms) | "
                  f"block_augment {t_block * 1e3:8.2f} ms | coprocessor round trip "
                  f"{t_cop * 1e3:8.2f} ms (min {t_cop_min * 1e3:.2f}; in the simulator "
                  f"{result.sim_wall_s * 1e3:.2f} ms) | "
                  f"bit-identical: {exact}")
            cycles_per_s = result.sim_cycles / result.sim_wall_s if result.sim_wall_s else 0
            print(f"          modeled FPGA at {args.clock_hz / 1e6:.0f} MHz: "
                  f"{result.fpga_time_s * 1e3:.3f} ms ({result.total_cycles} cycles, "
                  f"compute {result.compute_cycles}, {result.multiplications} muls, "
                  f"DV_COLS 0x{result.dv_cols:04x}: {result.skipped_columns} columns skipped, "
                  f"in {result.in_words} words, out {result.out_words} words / "
                  f"{result.out_beats} beats); simulated {result.sim_cycles} cycles at "
                  f"{cycles_per_s / 1e3:.0f} k cycles/s wall, simulator CPU "
                  f"{result.sim_cpu_s * 1e3:.2f} ms "
                  f"({result.sim_cpu_s / max(result.sim_cycles, 1) * 1e6:.2f} us/cycle)")
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    print(f"\nload average during the run: {load} on {os.cpu_count()} cores")
    print("| n | N | conventional_augment | block_augment | coprocessor round trip | "
          "in simulator | modeled FPGA | exact |")
    print("|---|---|---|---|---|---|---|---|")
    for n, N, t_conv, t_block, t_cop, r, exact in rows:
        print(f"| {n} | {N} | {t_conv * 1e3:.2f} ms | {t_block * 1e3:.2f} ms | "
              f"{t_cop * 1e3:.2f} ms | {r.sim_wall_s * 1e3:.2f} ms | "
              f"{r.fpga_time_s * 1e3:.3f} ms | {exact} |")
    return 0 if all(row[-1] for row in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
