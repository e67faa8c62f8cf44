"""One side of bench.engine_simspeed: a Coprocessor from one source tree, serving jobs.

Run as a script with ``PYTHONPATH=<tree>`` (its own ``fpga_sim`` and ``rtl/``, so an old
revision's simulator stack works unchanged):

    python bench/simspeed_worker.py --lanes 36 --max-n 64 --max-state 613 --out-words 4

It prints one JSON line when ready (with the CPU ns of an idle simulated cycle of the same
model, bench/simspeed_idle.py, when ``--idle-cycles`` is given), then for every line
``<path of a .npz job>`` on stdin one JSON line with the job's figures and a hash of the
covariance. Uses only the
Coprocessor API every revision since the harness has (``compute`` and the result's
``sim_cycles`` / ``sim_cpu_s`` / ``sim_wall_s`` / ``total_cycles``), plus
``skip_zero_columns=False`` where the Coprocessor has it: both sides run the same dense
job (an engine before 2.0 cannot take the packed DV_COLS stream the default asks for).
"""

from __future__ import annotations

import argparse
import hashlib
import inspect
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np


def main() -> int:
    parser = argparse.ArgumentParser()
    for name in ("--lanes", "--max-n", "--max-state", "--out-words"):
        parser.add_argument(name, type=int, required=True)
    parser.add_argument("--idle-cycles", type=int, default=0)
    parser.add_argument("--skip-zero-columns", action="store_true",
                        help="the job's all-zero dv columns skipped (DV_COLS), as the "
                             "Coprocessor's default does")
    args = parser.parse_args()
    import fpga_sim
    from fpga_sim.coprocessor import Coprocessor
    from fpga_sim.validation import Limits

    limits = Limits(max_n=args.max_n, max_state=args.max_state)
    extra = {}
    has_skip = "skip_zero_columns" in inspect.signature(Coprocessor).parameters
    if args.skip_zero_columns and not has_skip:
        raise SystemExit("this tree's Coprocessor has no skip_zero_columns (no DV_COLS)")
    if has_skip:
        # dense unless asked: an engine before 2.0 has no DV_COLS packing
        extra["skip_zero_columns"] = args.skip_zero_columns
    with Coprocessor(lanes=args.lanes, limits=limits, out_words=args.out_words,
                     timeout_s=600.0, log=lambda m: print(m, file=sys.stderr), **extra) as cop:
        ready = {"ready": True, "fpga_sim": fpga_sim.__file__}
        if args.idle_cycles:
            ready["idle_ns"] = idle_ns(cop.model, args.idle_cycles)
        print(json.dumps(ready), flush=True)
        for line in sys.stdin:
            job = np.load(line.strip())
            r = cop.compute(job["P"], job["dydxv"], job["dydhd"], job["padd"])
            print(json.dumps({
                "sim_cycles": r.sim_cycles, "sim_cpu_s": r.sim_cpu_s,
                "sim_wall_s": r.sim_wall_s, "wall_s": r.wall_s, "cycles": r.total_cycles,
                "hash": hashlib.sha256(r.covariance.tobytes()).hexdigest()[:16]}), flush=True)
    return 0


def idle_ns(model, cycles: int) -> float:
    """CPU ns per idle cycle of ``model``, from a run of bench/simspeed_idle.py."""
    from fpga_sim.simulator import simulator_env

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "idle.json"
        here = str(Path(__file__).resolve().parent)
        env = simulator_env(model, "simspeed_idle", extra={
            "SIMSPEED_IDLE_CYCLES": str(cycles), "SIMSPEED_IDLE_OUT": str(out),
            "COCOTB_LOG_LEVEL": "WARNING"})
        env["PYTHONPATH"] = here + os.pathsep + env["PYTHONPATH"]
        subprocess.run([str(model.executable)], env=env, cwd=tmp, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return json.loads(out.read_text())["idle_ns"]


if __name__ == "__main__":
    sys.exit(main())
