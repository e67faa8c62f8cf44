"""Simulation speed of the engine: two source trees, the same jobs, one run, alternated.

Each side is a Coprocessor (bench/simspeed_worker.py in its own process, with its own
simulator) built from one tree; the jobs go to the two sides in turn, ``--rounds`` times
each, and the best round of each side is kept. Printed per configuration: CPU ns per
simulated cycle of each side (the simulator process's CPU time for the job, all its threads,
over the cycles it simulated, AXI4-Lite accesses included), wall ns per simulated cycle (the
time the client waits, what a multithreaded model can lower), the ratios, simulated cycles
per CPU second, and a hash of each side's output matrices (equal: bit-identical results).

Three comparisons:

* RTL (default): ``rtl/`` of a git revision (``--base``, default 17f3502, the first
  engine) against the working tree's ``rtl/``, both inside this tree's simulator stack
  (sim harness, driver, build flags): what the engine's RTL structure costs per cycle.
* harness (``--harness-base REV``): ``fpga_sim/`` of REV (its harness, driver, server and
  build recipe) against this tree's, both simulating REV's ``rtl/``: the fixed per-cycle
  cost outside the RTL, before and after (685035b is the last revision with the chunked
  stream harness and cocotb's clock).
* build variants (``--variant NAME:VAR=VALUE``): this tree as it builds by default against
  the same tree built with VAR=VALUE in its worker's environment (``COV_ACCEL_SIM_THREADS``,
  ``COV_ACCEL_SIM_OPT``, ``COV_ACCEL_SIM_VERILATOR_ARGS``, ``COV_ACCEL_SIM_PGO``; the
  default side has none of them). ``--busy K`` runs K busy-looping processes beside the
  rounds, to see a variant on a loaded machine.

    python -m bench.engine_simspeed                            # RTL, LANES 36, 6, 1
    python -m bench.engine_simspeed --lanes 36 --rounds 5
    python -m bench.engine_simspeed --lanes 36 --stack main   # also main as a whole, same run
    python -m bench.engine_simspeed --harness-base HEAD --lanes 6 --job slam --pgo   # PGO's gain
    python -m bench.engine_simspeed --harness-base 685035b --lanes 1
    python -m bench.engine_simspeed --floor        # the loop alone: the harness clock, a counter
                                                   # (its main loop, and the delay loop before)
    python -m bench.engine_simspeed --base edeb6a2 --lanes 6 --job slam   # issue 14's request
    python -m bench.engine_simspeed --lanes 6 --job slam --variant threads2:COV_ACCEL_SIM_THREADS=2
    python -m bench.engine_simspeed --lanes 36 --variant threads2:COV_ACCEL_SIM_THREADS=2 --busy 1

``--job slam`` runs issue 14's SLAM request instead (N = 613, n = 8, Civera's zero dv columns
skipped through DV_COLS, the Coprocessor's default): both revisions need an engine with
DV_COLS (2.0 or later, so not 17f3502).

Trees are assembled under build/simspeed_engine/run<pid>/ (git archive of the revision),
removed at the end; the models go to the usual build cache (one build per tree contents and
configuration). An engine before 2.0 gets the input in its own order (sim_server).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fpga_sim.build import EXTRA_ARGS_ENV, OPT_ENV, PGO_ENV, THREADS_ENV
from fpga_sim.scenarios import bridge_job

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / "build" / "simspeed_engine"
WORKER = Path(__file__).resolve().parent / "simspeed_worker.py"
RTL_BASE = "17f3502"
HARNESS_BASE = "685035b"
# per LANES: (n, N) of the job, and OUT_WORDS (the Coprocessor defaults)
JOBS = {36: (64, 13), 6: (16, 133), 1: (8, 49)}
SLAM_JOB = (8, 613)  # issue 14's SLAM request, its zero dv columns skipped
OUT_WORDS = 4
# what decides how the model is built, besides the tree: a variant's "current build" has none
BUILD_ENV = (THREADS_ENV, EXTRA_ARGS_ENV, PGO_ENV, OPT_ENV)


@dataclass
class Side:
    name: str
    tree: Path
    proc: subprocess.Popen | None = None
    ns_per_cycle: list[float] = field(default_factory=list)
    hashes: set[str] = field(default_factory=set)
    cycles: int = 0
    sim_cycles: int = 0  # the driver's count: the job's cycles plus its register accesses
    idle_ns: float = float("nan")
    env: dict[str, str] = field(default_factory=dict)  # extra environment of its worker
    unset: tuple[str, ...] = ()  # variables of this environment its worker does not get
    wall_ns_per_cycle: list[float] = field(default_factory=list)  # wall time in the simulator

    def start(self, lanes: int, out_words: int, idle_cycles: int, skip: bool = False) -> None:
        env = {k: v for k, v in os.environ.items() if k not in self.unset}
        env.update(PYTHONPATH=str(self.tree), **self.env)
        self.proc = subprocess.Popen(
            [sys.executable, str(WORKER), "--lanes", str(lanes), "--max-n", "64",
             "--max-state", "613", "--out-words", str(out_words),
             "--idle-cycles", str(idle_cycles)] + (["--skip-zero-columns"] if skip else []),
            cwd=self.tree, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        ready = json.loads(self._line())
        self.idle_ns = ready.get("idle_ns", float("nan"))
        if not ready["fpga_sim"].startswith(str(self.tree)):
            raise RuntimeError(f"{self.name}: the worker imported {ready['fpga_sim']}, not the "
                               f"tree {self.tree}")

    def _line(self) -> str:
        assert self.proc is not None and self.proc.stdout is not None
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"{self.name}: the worker exited ({self.proc.wait()})")
        return line

    def run(self, job_path: Path) -> dict:
        assert self.proc is not None and self.proc.stdin is not None
        self.proc.stdin.write(f"{job_path}\n")
        self.proc.stdin.flush()
        reply = json.loads(self._line())
        self.ns_per_cycle.append(reply["sim_cpu_s"] / reply["sim_cycles"] * 1e9)
        self.wall_ns_per_cycle.append(reply["sim_wall_s"] / reply["sim_cycles"] * 1e9)
        self.hashes.add(reply["hash"])
        self.cycles = reply["cycles"]
        self.sim_cycles = reply["sim_cycles"]
        return reply

    def stop(self) -> None:
        if self.proc is not None:
            if self.proc.stdin is not None:
                self.proc.stdin.close()
            self.proc.wait(timeout=60)
            self.proc = None


def _git(*args: str) -> bytes:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True,
                          check=True).stdout


def _tree(name: str, fpga_sim_rev: str | None, rtl_rev: str | None) -> Path:
    """A source tree: fpga_sim/ and rtl/ each from a git revision or the working tree
    (under a folder of this run's own: two runs at once do not share trees)."""
    tree = WORK / f"run{os.getpid()}" / name
    shutil.rmtree(tree, ignore_errors=True)
    tree.mkdir(parents=True)
    for folder, rev in (("fpga_sim", fpga_sim_rev), ("rtl", rtl_rev)):
        if rev is None:
            shutil.copytree(ROOT / folder, tree / folder,
                            ignore=shutil.ignore_patterns("__pycache__"))
        else:
            archive = _git("archive", "--format=tar", rev, folder)
            subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    return tree


def _describe(rev: str | None) -> str:
    if rev is None:
        dirty = " (with uncommitted changes)" if _git("status", "--porcelain").strip() else ""
        return f"working tree at {_git('rev-parse', '--short', 'HEAD').decode().strip()}{dirty}"
    return _git("rev-parse", "--short", rev).decode().strip()


def compare(pairs: list[tuple[Side, Side]], lanes: int, rounds: int, seed: int,
            idle_cycles: int, job: str = "dense", busy: int = 0) -> list[dict]:
    """Every side of ``pairs`` runs the job in turn, ``rounds`` times; one row per (base,
    new) pair. With ``busy`` > 0, that many busy-looping processes run beside the rounds."""
    n, N = SLAM_JOB if job == "slam" else JOBS[lanes]
    rng = np.random.default_rng(seed)
    P, dydxv, dydhd, padd = bridge_job(rng, N, n)
    sides = list({id(side): side for pair in pairs for side in pair}.values())
    with tempfile.TemporaryDirectory() as tmp:
        job_path = Path(tmp) / "job.npz"
        np.savez(job_path, P=P, dydxv=dydxv, dydhd=dydhd, padd=padd)
        for side in sides:
            side.ns_per_cycle.clear()
            side.wall_ns_per_cycle.clear()
            side.hashes.clear()
            side.start(lanes, OUT_WORDS, idle_cycles, skip=(job == "slam"))
        spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
                    for _ in range(busy)]
        try:
            time.sleep(0.5 if busy else 0.0)
            for side in sides:
                side.run(job_path)  # warm-up (page faults, first-call costs)
                side.ns_per_cycle.clear()
                side.wall_ns_per_cycle.clear()
            for _ in range(rounds):
                for side in sides:
                    side.run(job_path)
        finally:
            for spinner in spinners:
                spinner.kill()
                spinner.wait()
            for side in sides:
                side.stop()
    what = " (SLAM request, zero dv columns skipped)" if job == "slam" else ""
    beside = f", {busy} busy process{'es' if busy > 1 else ''} beside" if busy else ""
    print(f"LANES {lanes:2d}, n = {n}, N = {N}{what} ({sides[-1].cycles} engine cycles, "
          f"{sides[-1].sim_cycles} simulated; best of {rounds}{beside}):", flush=True)
    for side in sides:
        best = min(side.ns_per_cycle)
        print(f"          {side.name}: {best:7.1f} CPU ns/cycle (median "
              f"{np.median(side.ns_per_cycle):.1f}), {min(side.wall_ns_per_cycle):7.1f} wall "
              f"ns/cycle (median {np.median(side.wall_ns_per_cycle):.1f}), "
              f"{1e9 / best / 1e6:.2f} M cycles per CPU second", flush=True)
    rows = []
    for base, new in pairs:
        best_base, best_new = min(base.ns_per_cycle), min(new.ns_per_cycle)
        wall_base, wall_new = min(base.wall_ns_per_cycle), min(new.wall_ns_per_cycle)
        identical = (base.hashes == new.hashes and len(new.hashes) == 1
                     and base.sim_cycles == new.sim_cycles)
        print(f"          {new.name} against {base.name}: {best_base / best_new:.2f}x in CPU, "
              f"{wall_base / wall_new:.2f}x in wall time; outputs "
              f"{'identical' if identical else 'DIFFER'} "
              f"({', '.join(sorted(base.hashes | new.hashes))})", flush=True)
        if idle_cycles:
            print(f"          idle engine ({idle_cycles} cycles, CPU, before the rounds): "
                  f"{base.name} {base.idle_ns:.1f} ns/cycle, {new.name} {new.idle_ns:.1f} "
                  f"ns/cycle -> {base.idle_ns / new.idle_ns:.2f}x", flush=True)
        rows.append({"lanes": lanes, "n": n, "N": N, "base": base.name, "new": new.name,
                     "base_ns": best_base, "new_ns": best_new, "ratio": best_base / best_new,
                     "base_wall": wall_base, "new_wall": wall_new,
                     "wall_ratio": wall_base / wall_new, "identical": identical,
                     "base_idle": base.idle_ns, "new_idle": new.idle_ns, "busy": busy})
    return rows


def _idle_text(row: dict) -> str:
    if np.isnan(row["base_idle"]):
        return "-"
    return f"{row['base_idle']:.1f} / {row['new_idle']:.1f}"


def _variants(specs: list[str]) -> dict[str, dict[str, str]]:
    """``NAME:VAR=VALUE`` options, one variable each (a NAME again adds another)."""
    variants: dict[str, dict[str, str]] = {}
    for spec in specs:
        name, sep, assignment = spec.partition(":")
        var, eq, value = assignment.partition("=")
        if not (sep and eq and name and var):
            raise ValueError(f"--variant {spec!r}: expected NAME:VAR=VALUE")
        variants.setdefault(name, {})[var] = value
    return variants


def loop_floor(cycles: int, timing_clock: bool = False) -> float:
    """CPU ns per cycle of the harness's clock around a counter (bench/simspeed_floor.v):
    its main loop's clock, or (``timing_clock``) the Verilog delay loop it had before."""
    sys.path.insert(0, str(WORKER.parent))
    from simspeed_worker import idle_ns

    from fpga_sim.build import build, harness_clock_spec

    spec = harness_clock_spec("simspeed_floor", (WORKER.parent / "simspeed_floor.v",),
                              ("clk", "rst", "clk_period_ps", "count"), timing_clock=timing_clock)
    return idle_ns(build(spec, log=lambda m: None), cycles)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.engine_simspeed", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--base", default=RTL_BASE, help="git revision of the base rtl/")
    parser.add_argument("--harness-base", metavar="REV", default=None,
                        help="compare fpga_sim/ of REV with this tree's instead (same rtl/)")
    parser.add_argument("--stack", metavar="REV", action="append", default=[],
                        help="RTL comparison: also run REV as a whole (its fpga_sim/ and rtl/), "
                             "e.g. main, alternated with the others (repeatable)")
    parser.add_argument("--lanes", default="36,6,1", help="comma-separated LANES")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seed", type=int, default=2013)
    parser.add_argument("--idle-cycles", type=int, default=200_000,
                        help="also time this many idle cycles of each model (0: no)")
    parser.add_argument("--job", choices=("dense", "slam"), default="dense",
                        help="dense: the per-LANES job above; slam: N = 613, n = 8 with "
                             "DV_COLS (both revisions need it)")
    parser.add_argument("--pgo", action="store_true",
                        help="this tree's model with profile-guided optimisation "
                             "(COV_ACCEL_SIM_PGO=1 for its worker only)")
    parser.add_argument("--variant", metavar="NAME:VAR=VALUE", action="append", default=[],
                        help="build variants of this tree instead: the model as built by "
                             "default against the same tree built with VAR=VALUE in its "
                             "worker's environment, e.g. threads2:COV_ACCEL_SIM_THREADS=2 "
                             "(repeatable; the same NAME again adds a variable)")
    parser.add_argument("--busy", type=int, default=0, metavar="K",
                        help="K busy-looping processes run beside the rounds (a loaded machine)")
    parser.add_argument("--floor", action="store_true",
                        help="only time the simulation loop around a counter")
    args = parser.parse_args(argv)
    if args.floor:
        cycles = args.idle_cycles or 200_000
        floors: dict[bool, list[float]] = {}
        for _ in range(args.rounds):  # alternated, best of --rounds
            for timing in (True, False):
                floors.setdefault(timing, []).append(loop_floor(cycles, timing))
        print(f"the harness clock around a 32-bit counter, best of {args.rounds} x 3 x "
              f"{cycles} cycles: {min(floors[False]):.1f} CPU ns per cycle (its main loop's "
              f"clock; {min(floors[True]):.1f} with the Verilog delay loop and cocotb's main "
              f"loop, --timing)")
        return 0
    lanes_list = [int(v) for v in args.lanes.split(",")]
    if any(lanes not in JOBS for lanes in lanes_list):
        parser.error(f"--lanes must be among {sorted(JOBS)}")
    if args.variant and (args.pgo or args.stack or args.harness_base is not None):
        parser.error("--variant compares builds of this tree: give PGO as a variant "
                     f"(pgo:{PGO_ENV}=1), and no --stack / --harness-base")
    if args.variant:
        try:
            variants = _variants(args.variant)
        except ValueError as exc:
            parser.error(str(exc))
        tree = _tree("new", None, None)
        build_vars = tuple(BUILD_ENV) + tuple(v for env in variants.values() for v in env)
        current = Side("current build", tree, unset=build_vars)
        pairs = [(current, Side(name, tree, env=env, unset=build_vars))
                 for name, env in variants.items()]
        what = (f"build variants of the {_describe(None)} against its current build: "
                + "; ".join(f"{name}: {' '.join(f'{k}={v!r}' for k, v in env.items())}"
                            for name, env in variants.items()))
    elif args.harness_base is None:
        bases = [Side(f"rtl {_describe(args.base)}", _tree("base", None, args.base))]
        what = f"RTL: {_describe(args.base)} against the {_describe(None)}, this tree's harness"
        for k, rev in enumerate(args.stack):
            bases.append(Side(f"{_describe(rev)} (its stack and rtl)",
                              _tree(f"stack{k}", rev, rev)))
            what += f"; and {_describe(rev)} as a whole (its fpga_sim/ and rtl/)"
        new = Side("this tree", _tree("new", None, None))
    else:
        rev = args.harness_base
        bases = [Side(f"stack {_describe(rev)}", _tree("base", rev, rev))]
        new = Side("this stack", _tree("new", None, rev))
        what = (f"sim stack (fpga_sim/): {_describe(rev)} against the {_describe(None)}, "
                f"both with the rtl/ of {_describe(rev)}")
    if not args.variant:
        if args.pgo:
            new.name += " (PGO)"
            new.env[PGO_ENV] = "1"
        pairs = [(base, new) for base in bases]
    print(f"{what} (load average {', '.join(f'{v:.1f}' for v in os.getloadavg())} at the start)")
    t0 = time.perf_counter()
    try:
        rows = [row for lanes in lanes_list
                for row in compare(pairs, lanes, args.rounds, args.seed, args.idle_cycles,
                                   args.job, args.busy)]
    finally:
        shutil.rmtree(WORK / f"run{os.getpid()}", ignore_errors=True)
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    print(f"({time.perf_counter() - t0:.0f} s, builds included; load average {load} on "
          f"{os.cpu_count()} cores; CPU time of the simulator processes)")
    print("| LANES | job | base | new | CPU ns/cycle base / new | ratio | wall ns/cycle base / "
          "new | ratio | busy beside | idle CPU ns/cycle base / new | identical |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['lanes']} | n = {r['n']}, N = {r['N']} | {r['base']} | {r['new']} | "
              f"{r['base_ns']:.1f} / {r['new_ns']:.1f} | {r['ratio']:.2f}x | "
              f"{r['base_wall']:.1f} / {r['new_wall']:.1f} | {r['wall_ratio']:.2f}x | "
              f"{r['busy']} | {_idle_text(r)} | {r['identical']} |")
    return 0 if all(r["identical"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
