"""Where the simulator's CPU time goes, per RTL block: `perf record` of the simulator
running a job, the samples' source lines mapped to the generated model's signals.

    python -m bench.simspeed_profile --lanes 6 --job slam --jobs 40
    python -m bench.simspeed_profile --lanes 36 --job dense --jobs 5

The model of this tree (the harness around rtl/, the Coprocessor's default MAX_N / MAX_STATE
/ OUT_WORDS) is built with ``-g`` added to the usual C++ flags into a cache of its own
(``build/simspeed_profile/``, generated C++ kept: the line map needs it), started through a
Coprocessor, run once, then ``perf record -F <hz> -p <simulator pid>`` runs while ``--jobs``
more jobs go through. Jobs: ``slam`` (issue 14's SLAM request: N = 613, n = 8, Civera's zero
dv columns skipped) or ``dense`` (n = 64, N = 13 at LANES 36, n = 16, N = 133 below, all 13
columns: bench.engine_simspeed's jobs).

Attribution: a sample on a line of the generated C++ goes to the first signal named on it
(or on the nearest line above that names one), and the signal's hierarchical name to a block
(``BLOCKS``). A line that computes an FP unit's first stage from the lane's operand registers
names the register, not the unit, so ``fp_mul`` / ``fp_add`` are lower bounds and the
operand / adder-input rows upper bounds. Samples outside the generated C++ are listed by
library (Verilator's runtime: VPI callbacks and the timing scheduler; libc; Python).
Needs ``perf`` and a perf_event_paranoid that lets a user profile its own processes.
"""

from __future__ import annotations

import argparse
import collections
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / "build" / "simspeed_profile"
# (block, pattern on the signal's hierarchical name), first match wins
BLOCKS = (
    ("fp_mul", r"__DOT__u_mul__DOT__"),
    ("fp_add", r"__DOT__u_add__DOT__"),
    ("lanes: adder input registers, control", r"__DOT__u_lanes__DOT__"),
    ("per-lane operand registers a_q / b_q / byp_q", r"__DOT__g_opc__"),
    ("operand routing a_mux / b_mux / byp_mux",
     r"__DOT__(a_mux|b_mux|byp_mux|bank|colx|wsel|brow)"),
    ("input side (cov_engine_in)", r"__DOT__u_in__DOT__"),
    ("tile buffer, serialiser (cov_engine_obuf)", r"__DOT__u_obuf__DOT__"),
    ("gearbox (cov_engine_opack)", r"__DOT__u_opack__DOT__"),
    ("skid buffer", r"__DOT__u_skid__DOT__"),
    ("scheduler", r"__DOT__u_sched__DOT__"),
    ("register file", r"__DOT__u_regs__DOT__"),
    ("S / T / D result RAMs", r"__DOT__g_row__"),
    ("op pipeline shift registers", r"__DOT__p_\w+_sr"),
    ("engine top, other (job control, counters, ...)", r"__DOT__u_engine__DOT__"),
    ("sim harness (clock, DMA, AXI4-Lite)", r"cov_sim_harness__DOT__"),
)


def _job(kind: str, lanes: int):
    from fpga_sim.scenarios import bridge_job

    rng = np.random.default_rng(2013)
    if kind == "slam":
        return bridge_job(rng, 613, 8), True
    n, N = (64, 13) if lanes == 36 else (16, 133)
    return bridge_job(rng, N, n), False


def attribute(perf_data: Path, model_dir: Path) -> tuple[collections.Counter, int]:
    """Samples per block (and per library outside the model) of a perf recording."""
    out = subprocess.run(["perf", "report", "-i", str(perf_data), "--stdio", "--no-children",
                          "--sort", "dso,srcline", "-F", "sample,dso,srcline"],
                         capture_output=True, text=True, check=True).stdout
    sources: dict[str, list[str] | None] = {}
    agg: collections.Counter = collections.Counter()
    total = 0
    for line in out.splitlines():
        if line.startswith("#") or not line.strip():
            continue
        parts = line.split()
        count, dso, src = int(parts[0]), parts[1], parts[-1]
        total += count
        if dso != "cov_sim_harness":
            agg[f"(outside the model: {dso})"] += count
            continue
        m = re.match(r"(Vtop\w*\.cpp):(\d+)", src)
        if not m:
            agg["Verilator runtime and harness C++ (VPI, timing scheduler, DMA)"] += count
            continue
        if m.group(1) not in sources:
            path = model_dir / m.group(1)
            sources[m.group(1)] = path.read_text().splitlines() if path.exists() else None
        text = sources[m.group(1)]
        block = None
        if text is not None:
            for j in range(int(m.group(2)) - 1, max(int(m.group(2)) - 61, -1), -1):
                names = re.findall(r"cov_sim_harness__DOT__\w+", text[j])
                if names:
                    block = next((b for b, pat in BLOCKS if re.search(pat, names[0])), None)
                    break
        agg[block or "model, not attributed"] += count
    return agg, total


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.simspeed_profile", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--lanes", type=int, default=6)
    parser.add_argument("--job", choices=("slam", "dense"), default="slam")
    parser.add_argument("--jobs", type=int, default=40, help="jobs recorded")
    parser.add_argument("--hz", type=int, default=2000, help="perf sampling frequency")
    args = parser.parse_args(argv)
    if shutil.which("perf") is None:
        parser.error("perf is not installed")
    WORK.mkdir(parents=True, exist_ok=True)
    os.environ["COV_ACCEL_SIM_CACHE"] = str(WORK / "cache")
    os.environ["COV_ACCEL_SIM_OPT"] = os.environ.get("COV_ACCEL_SIM_OPT",
                                                     "-O3 -march=native") + " -g"
    import fpga_sim.build as build

    if not build.DEFAULT_OPT.endswith(" -g"):
        raise RuntimeError("fpga_sim.build was imported before COV_ACCEL_SIM_OPT was set")
    build.slim = lambda directory, toplevel: None  # keep the generated C++ for the line map
    from fpga_sim.coprocessor import Coprocessor

    (P, dydxv, dydhd, padd), skip = _job(args.job, args.lanes)
    perf_data = WORK / f"perf_l{args.lanes}_{args.job}.data"
    with Coprocessor(lanes=args.lanes, timeout_s=900.0, skip_zero_columns=skip,
                     log=lambda m: print(m, file=sys.stderr)) as cop:
        assert cop.model is not None
        cop.compute(P, dydxv, dydhd, padd)  # warm-up
        perf = subprocess.Popen(["perf", "record", "-F", str(args.hz), "-o", str(perf_data),
                                 "-p", str(cop.pids[0])],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(0.5)
        ns = []
        for _ in range(args.jobs):
            r = cop.compute(P, dydxv, dydhd, padd)
            ns.append(r.sim_cpu_s / r.sim_cycles * 1e9)
        perf.send_signal(signal.SIGINT)
        perf.wait(timeout=60)
        model_dir = cop.model.directory
    agg, total = attribute(perf_data, model_dir)
    print(f"LANES {args.lanes}, job {args.job}: {r.sim_cycles} simulated cycles, best "
          f"{min(ns):.1f} / median {np.median(ns):.1f} CPU ns per cycle (-g build) over "
          f"{args.jobs} jobs; {total} samples ({perf_data})")
    print("| block | share of samples |")
    print("|---|---|")
    for block, count in agg.most_common():
        print(f"| {block} | {100 * count / total:.1f} % |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
