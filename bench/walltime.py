"""Wall time on this machine, in one run on the same inputs: Civera's conventional
J P J' (numpy), the bit-exact block form (numpy elementwise), the BLAS block form,
and the co-simulated FPGA round trip; next to the modeled FPGA time at 125 MHz."""

from __future__ import annotations

import time
from collections.abc import Callable

from bench.cpu_baselines import blas_block_augment, summarize_times
from bench.engine_sweep import scenario
from bench.paper import CLOCK_HZ
from fpga_sim import Limits, block_augment, conventional_augment
from fpga_sim.coprocessor import Coprocessor

Log = Callable[[str], None]

CPU_METHODS = {
    "conventional_augment": conventional_augment,
    "block_augment": block_augment,
    "blas_block_augment": blas_block_augment,
}

# also timed with BLAS limited to one thread (block_augment uses no BLAS)
ONE_THREAD = ("conventional_augment", "blas_block_augment")


def _timed(fn: Callable[[], object]) -> Callable[[], float]:
    def run() -> float:
        t0 = time.perf_counter()
        fn()
        return time.perf_counter() - t0
    return run


def _timed_one_thread(fn: Callable[[], object], controller) -> Callable[[], float]:
    """Time ``fn()`` with BLAS limited to one thread (threadpoolctl). Only the call
    is timed: OpenBLAS re-creates its threads when the limit is lifted, and that
    happens outside the measured interval."""
    def run() -> float:
        with controller.limit(limits=1, user_api="blas"):
            t0 = time.perf_counter()
            fn()
            return time.perf_counter() - t0
    return run


def interleaved(timers: dict[str, Callable[[], float]], reps: dict[str, int]) -> dict:
    """Round-robin timing: round i runs every method that still needs a run, so a
    change of machine load during the measurement affects every method alike. One
    untimed warm-up call of each method first. Each timer returns its seconds."""
    for timer in timers.values():
        timer()
    times: dict[str, list[float]] = {k: [] for k in timers}
    for i in range(max(reps.values())):
        for name, timer in timers.items():
            if i < reps[name]:
                times[name].append(timer())
    return times


def measure(points: list[tuple[int, int]], lanes: int, cpu_repeats: int, cosim_repeats: int,
            log: Log, max_n: int = 64) -> dict:
    """Median and spread of each method for each (N, n), interleaved; the
    co-simulation runs on one engine of ``lanes`` lanes, started once (not timed)."""
    t0 = time.perf_counter()
    cop = Coprocessor(lanes=lanes, limits=Limits(max_n=max(max_n, *(n for _, n in points))),
                      build_log=lambda m: None, log=lambda m: None).start()
    start_s = time.perf_counter() - t0
    from threadpoolctl import ThreadpoolController

    controller = ThreadpoolController()
    rows = []
    try:
        for state_dim, n in points:
            s = scenario(state_dim, n)
            args = (s.P, s.dydxv, s.dydhd, s.padd)
            last: dict = {}

            def cosim(last=last, a=args):
                last["r"] = cop.compute(*a)

            calls = {name: (lambda fn=fn, a=args: fn(*a)) for name, fn in CPU_METHODS.items()}
            timers = {name: _timed(call) for name, call in calls.items()}
            for name in ONE_THREAD:
                timers[f"{name}_1thread"] = _timed_one_thread(calls[name], controller)
            timers["cosim_round_trip"] = _timed(cosim)
            reps = {name: cpu_repeats for name in timers} | {"cosim_round_trip": cosim_repeats}
            times = interleaved(timers, reps)
            entry: dict = {"N": state_dim, "n": n,
                           "methods": {k: summarize_times(v) for k, v in times.items()}}
            r = last["r"]
            entry["methods"]["cosim_round_trip"]["sim_wall_s"] = r.sim_wall_s
            entry["modeled_fpga"] = {
                "lanes": lanes, "clock_hz": CLOCK_HZ,
                "compute_cycles": r.compute_cycles, "total_cycles": r.total_cycles,
                "compute_s": r.compute_cycles / CLOCK_HZ, "total_s": r.total_cycles / CLOCK_HZ}
            rows.append(entry)
            med = {k: v["median_s"] for k, v in entry["methods"].items()}
            log(f"  N={state_dim:3d} n={n:3d}: " + ", ".join(
                f"{k} {v * 1e3:.3f} ms" for k, v in med.items())
                + f", modeled FPGA {entry['modeled_fpga']['total_s'] * 1e3:.3f} ms")
    finally:
        cop.close()
    return {"lanes": lanes, "cosim_start_s": start_s, "rows": rows,
            "cpu_repeats": cpu_repeats, "cosim_repeats": cosim_repeats}
