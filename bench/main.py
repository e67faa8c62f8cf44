"""``cov_accel_bench``: the project's benchmark, in one run.

Measures the engine's cycle and multiplication counters (through the co-simulated
coprocessor) for a sweep of n, N and LANES, the wall time of the CPU methods and
of the co-simulated round trip on the same inputs, builds the comparison with the
paper's Table 3, adds the hardware-cost estimates (``bench/synth.py``), checks the
targets of project issue 8 on the engine configuration and at the clock of the LANES 36
hardware profile (printing pass/miss for each), and writes
``results.json``, ``results.md`` and PNG plots.

    cov_accel_bench                  # full run, writes bench/ (about 30-60 min here)
    cov_accel_bench --quick          # subset in a few minutes, writes build/bench-quick/
    cov_accel_bench --synth          # full run that also re-runs the synthesis
    python -m bench.main ...         # the same without the console script

``--quick`` never synthesises: it copies the committed ``bench/synth.json`` into its
result and says so. The full run re-synthesises only with ``--synth``, for the same
reason (the engine takes minutes per configuration); the result says which.
``bench`` is an installed package (setup.py), so this runs from a checkout and from a
colcon install alike; outside a checkout the default output folders are under the
working directory.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

from bench import engine_cycles, engine_sweep, plots, report, walltime
from bench.cpu_baselines import blas_info
from fpga_sim import Limits
from fpga_sim import profiles as hw_profiles

BENCH_DIR = Path(__file__).resolve().parent
REPO_ROOT = BENCH_DIR.parent
IN_CHECKOUT = (REPO_ROOT / "rtl").is_dir() and (REPO_ROOT / "fpga_sim").is_dir()
SYNTH_JSON = BENCH_DIR / "synth.json"

FULL = {
    "lanes": [1, 6, 36],
    "points": ([(13, n) for n in (1, 2, 4, 8, 16, 32, 64, 128)]
               + [(133, n) for n in (1, 2, 4, 8, 16, 32, 64)]),
    "max_n": 128,
    "wall_points": [(13, 1), (13, 4), (13, 16), (13, 64), (133, 16), (133, 64)],
    "cpu_repeats": 21, "cosim_repeats": 7,
}
QUICK = {
    "lanes": [36],
    "points": [(13, 1), (13, 4), (13, 16), (13, 64), (133, 4)],
    "max_n": 64,
    "wall_points": [(13, 4), (13, 64)],
    "cpu_repeats": 5, "cosim_repeats": 3,
}
RESULT_SECTIONS = ("meta", "engine_builds", "cycles", "multiplications", "walltime", "table3",
                   "hardware", "devices", "target_config", "targets")


def default_out(quick: bool) -> Path:
    """bench/ (full) or build/bench-quick/ in a checkout; under the working directory
    when run from an install."""
    if IN_CHECKOUT:
        return REPO_ROOT / "build" / "bench-quick" if quick else BENCH_DIR
    return Path.cwd() / ("bench-quick" if quick else "bench-results")


def _log(msg: str) -> None:
    print(f"[bench] {msg}", flush=True)


def _git_commit() -> str:
    try:
        out = subprocess.run(["git", "-C", str(REPO_ROOT), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO_ROOT), "status", "--porcelain",
                                "--untracked-files=no", "rtl", "fpga_sim", "bench/*.py"],
                               capture_output=True, text=True, check=True).stdout.strip()
        return out + ("+dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def multiplications(cycles: list[dict], points: list[tuple[int, int]]) -> list[dict]:
    from fpga_sim import (
        conventional_multiplications,
        our_multiplications,
        paper_multiplications,
    )

    rows = []
    for N, n in sorted(set(points)):
        eng = next((r["engine_multiplications"] for r in cycles
                    if r["N"] == N and r["n"] == n), None)
        rows.append({"N": N, "n": n, "conventional": conventional_multiplications(n, N),
                     "paper": paper_multiplications(n, N), "ours": our_multiplications(n, N),
                     "engine_counter": eng})
    return rows


def target_config_run(log) -> dict:
    """Issue 8's job (n = 64, N = 13, dense) on the engine configuration of the hardware
    profile its targets are stated for (LANES 36, ``report.target_profile``): the
    profile's IN_WORDS, OUT_WORDS, MAX_N and MAX_STATE, and its clock for the targets'
    times (the sweep's engines differ: MAX_N 128, the default IN_WORDS)."""
    p = report.target_profile()
    if p is None:
        log(f"no LANES={report.TARGET_LANES} hardware profile: issue 8's targets not measured")
        return {"error": f"no LANES={report.TARGET_LANES} profile in fpga_sim/profiles.json"}
    log(f"issue 8's targets on profile {p.describe()}")
    rows = engine_cycles.run([p.lanes], [(p.in_words, p.out_words)], log,
                             jobs=(engine_cycles.DENSE_64,),
                             limits=Limits(max_n=p.max_n, max_state=p.max_state))
    return {"profile": p.name, "lanes": p.lanes, "in_words": p.in_words,
            "out_words": p.out_words, "max_n": p.max_n, "max_state": p.max_state,
            "clock_hz": p.clock_hz, "clock_kind": p.clock_kind, "clock_source": p.clock_source,
            "rtl_sha256": p.rtl_sha256, "row": rows[0]}


def hardware(run_synth: bool, quick: bool) -> dict:
    if run_synth:
        _log("synthesis: python bench/synth.py (every target)")
        subprocess.run([sys.executable, str(BENCH_DIR / "synth.py")], check=False)
    synth = json.loads(SYNTH_JSON.read_text()) if SYNTH_JSON.exists() else {}
    how = ("re-run in this benchmark run" if run_synth else
           "read from the committed bench/synth.json (not re-run: "
           + ("--quick never synthesises)" if quick else "pass --synth to re-run)"))
    return {"source": how, "synth": synth, "rows": report.hardware_rows(synth)}


def run(cfg: dict, out: Path, mode: str, run_synth: bool) -> dict:
    t0 = time.perf_counter()
    res: dict = {"meta": {
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "mode": mode, "git_commit": _git_commit(),
        "command": [Path(sys.argv[0]).name, *sys.argv[1:]],
        "config": {k: v for k, v in cfg.items()},
        "host": {"cpu": _cpu_model(), "nproc": os.cpu_count(), "python": sys.version.split()[0],
                 "platform": platform.platform()},
        "blas": blas_info(),
        "load_average_at_start": os.getloadavg(),
        # the cycle and wall-time tables' "modeled" times (the paper's clock); issue 8's
        # targets use the clock of their profile (target_config)
        "clock_hz_modeled": 125e6,
        "profiles": {"default": hw_profiles.load().default_name,
                     "rtl_sha256": hw_profiles.rtl_hash()},
        "inputs": "fpga_sim.scenarios.random_scenario(seed 1000 N + n, dense=True): "
                  "SPD prior with (N-13)/6 map features, dense Jacobians, shared Padd = I",
    }}
    _log(f"cycle sweep: LANES {cfg['lanes']}, {len(cfg['points'])} (N, n) points")
    res["cycles"], res["engine_builds"] = engine_sweep.sweep(cfg["lanes"], cfg["points"],
                                                             cfg["max_n"], _log)
    res["multiplications"] = multiplications(res["cycles"], cfg["points"])
    _log(f"wall time: {cfg['wall_points']}, co-simulation on LANES=36")
    res["walltime"] = walltime.measure(cfg["wall_points"], 36, cfg["cpu_repeats"],
                                       cfg["cosim_repeats"], _log)
    res["table3"] = report.table3(res)
    res["hardware"] = hardware(run_synth, mode == "quick")
    res["devices"] = report.device_rows(res)  # per hardware profile (fpga_sim/profiles.json)
    res["target_config"] = target_config_run(_log)
    res["targets"] = report.targets(res)
    res["meta"]["run_seconds"] = time.perf_counter() - t0
    res["meta"]["load_average_at_end"] = os.getloadavg()
    write_outputs(res, out)
    return res


def write_outputs(res: dict, out: Path) -> None:
    """results.json, results.md, the plots, and the generated part of bench/README.md."""
    out.mkdir(parents=True, exist_ok=True)
    res["plots"] = plots.all_plots(res, out)
    (out / "results.json").write_text(json.dumps(res, indent=1, default=float) + "\n")
    (out / "results.md").write_text(report.markdown(res))
    if out.resolve() == BENCH_DIR.resolve():
        report.update_readme(BENCH_DIR / "README.md", res, res["plots"])


def print_targets(res: dict) -> None:
    for t in res["targets"]:
        print(f"[target] {t['status'].upper():12s} {t['target']}: value {t['value']!r} "
              f"limit {t['limit']!r} {t['note']}", flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="cov_accel_bench",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="a subset (LANES=36, n <= 64, few repeats), no synthesis")
    ap.add_argument("--synth", action="store_true",
                    help="re-run the synthesis (bench/synth.py) in this run")
    ap.add_argument("--out", type=Path, default=None,
                    help="output folder (default bench/, or build/bench-quick/ with --quick)")
    ap.add_argument("--report-only", type=Path, default=None, metavar="RESULTS_JSON",
                    help="measure nothing: redraw the plots, results.md (and bench/README.md "
                         "when the output is bench/) from an existing results.json")
    args = ap.parse_args(argv)
    if args.report_only is not None:
        out = args.out or args.report_only.resolve().parent
        res = json.loads(args.report_only.read_text())
        res["hardware"]["rows"] = report.hardware_rows(res["hardware"]["synth"])
        # the profiles as they are now, with this result's cycles and CPU times
        res["devices"] = report.device_rows(res)
        res["table3"] = report.table3(res)
        # the target checks as this version states them, on the result's measurements (a
        # result without a run at the target profile's configuration: not measured)
        res["targets"] = report.targets(res)
        write_outputs(res, out)
        print_targets(res)
        return 0
    if args.quick and args.synth:
        ap.error("--quick never synthesises; run bench/synth.py separately")
    cfg = QUICK if args.quick else FULL
    out = args.out or default_out(args.quick)
    res = run(cfg, out, "quick" if args.quick else "full", args.synth)
    print_targets(res)
    _log(f"wrote {out / 'results.json'}, {out / 'results.md'} and {', '.join(res['plots'])} "
         f"in {res['meta']['run_seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
