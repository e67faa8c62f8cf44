"""Cycle and multiplication counters of the engine, read through the co-simulated
coprocessor (``fpga_sim.Coprocessor``: Verilator model, AXI4-Lite counters), for a
sweep of (LANES, N, n), next to the lower bounds and the paper's cycle-equivalents.
Every result is also checked bit for bit against ``fpga_sim.block_augment``."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

import numpy as np

from bench.paper import CLOCK_HZ, paper_cycles
from fpga_sim import Limits, block_augment, our_multiplications
from fpga_sim.coprocessor import Coprocessor

Log = Callable[[str], None]


def scenario(state_dim: int, n: int):
    """The benchmark's job for (N, n): a seeded SPD prior with (N - 13) / 6 map
    features and dense Jacobians (every multiplication of the engine is real)."""
    from fpga_sim.scenarios import random_scenario

    rng = np.random.default_rng(1000 * state_dim + n)
    return random_scenario(rng, (state_dim - 13) // 6, n, dense=True)


def _ceil_div(a: int, b: int) -> int:
    return -(-a // b)


def row(lanes: int, out_words: int, state_dim: int, n: int, r, bit_exact: bool,
        wall_s: float) -> dict:
    ours = our_multiplications(n, state_dim)
    lb_mul = _ceil_div(r.multiplications, lanes)
    return {
        "lanes": lanes, "N": state_dim, "n": n,
        "compute_cycles": r.compute_cycles, "total_cycles": r.total_cycles,
        "engine_multiplications": r.multiplications,
        "our_multiplications": ours,
        "lower_bound_compute_cycles": lb_mul,  # ceil(engine MULS / LANES)
        # ceil(docs/design.md §2 / LANES)
        "lower_bound_compute_cycles_ours": _ceil_div(ours, lanes),
        "compute_over_bound": r.compute_cycles / lb_mul,
        "in_words": r.in_words, "out_words": r.out_words, "out_beats": r.out_beats,
        "out_words_per_beat": out_words,
        "dv_cols": r.dv_cols,  # DV_COLS the engine ran with (skip_zero_columns)
        # transfer bound: 64-bit input one word per cycle, output OUT_WORDS per beat
        "lower_bound_transfer_cycles": r.in_words + r.out_beats,
        "paper_cycles_fig9": paper_cycles(n, state_dim),
        "modeled_compute_s": r.compute_cycles / CLOCK_HZ,
        "modeled_total_s": r.total_cycles / CLOCK_HZ,
        "bit_exact_vs_block_augment": bit_exact,
        "cosim_wall_s": wall_s, "sim_wall_s": r.sim_wall_s,
    }


def sweep(lanes_list: Iterable[int], points: list[tuple[int, int]], max_n: int,
          log: Log, out_words: int = 4) -> tuple[list[dict], list[dict]]:
    """Run every (N, n) of ``points`` on an engine of each LANES.

    Returns (rows, builds): one row per job, one entry per engine configuration
    (with its build/start time, or the error if it could not be built)."""
    rows: list[dict] = []
    builds: list[dict] = []
    for lanes in lanes_list:
        mn = max(max_n, max(n for _, n in points))
        t0 = time.perf_counter()
        limits = Limits(max_n=mn)
        try:
            cop = Coprocessor(lanes=lanes, limits=limits, out_words=out_words,
                              build_log=lambda m: None, log=lambda m: None).start()
        except Exception as exc:  # noqa: BLE001 - reported in the results
            builds.append({"lanes": lanes, "max_n": mn, "error": str(exc)})
            log(f"LANES={lanes} MAX_N={mn}: could not start: {exc}")
            continue
        builds.append({"lanes": lanes, "max_n": mn, "max_state": limits.max_state,
                       "out_words": out_words,
                       "build_or_lookup_and_start_s": time.perf_counter() - t0})
        log(f"LANES={lanes} MAX_N={mn}: engine ready in {time.perf_counter() - t0:.1f} s")
        try:
            for state_dim, n in points:
                s = scenario(state_dim, n)
                t1 = time.perf_counter()
                r = cop.compute(s.P, s.dydxv, s.dydhd, s.padd)
                wall = time.perf_counter() - t1
                exact = bool(np.array_equal(r.covariance,
                                            block_augment(s.P, s.dydxv, s.dydhd, s.padd)))
                rows.append(row(lanes, out_words, state_dim, n, r, exact, wall))
                bound = rows[-1]["lower_bound_compute_cycles"]
                log(f"  LANES={lanes:2d} N={state_dim:3d} n={n:3d}: compute "
                    f"{r.compute_cycles:>9,} cycles (bound {bound:,})"
                    f", total {r.total_cycles:,}, MULS {r.multiplications:,}, "
                    f"{'bit-exact' if exact else 'MISMATCH'}, {wall:.2f} s wall")
        finally:
            cop.close()
    return rows, builds
