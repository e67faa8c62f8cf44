"""Simulation speed of the FP units: two RTL revisions, same operands, one run.

Builds the register-wrapped unit (rtl/fp_<op>_io.v: inputs and outputs registered)
with Verilator and a C++ clock loop (bench/fp_simspeed_main.cpp) once from a git
revision's rtl/fp_* files and once from the working tree, then runs the two
alternately (``--rounds`` times each, best kept) on the same table of random mixed
operands (normal, near overflow, near underflow, subnormal, zero, infinity, NaN;
for the adder also near-cancelling pairs), at each input duty (in_valid high in
that fraction of the cycles). Prints ns per simulated cycle of each revision, the
ratio, and a hash of the outputs (equal hashes: bit-identical result streams).

Below full duty two in_valid patterns are run (``--pattern``): "random", in_valid
drawn independently every cycle (the worst case for the host's branch predictor:
each valid-gated stage becomes an unpredictable branch in the C++ model), and
"burst", alternating on/off runs of geometric length (mean on-run 16 cycles), the
way the engine issues groups of operations. Both are reported; neither is the
single definition of "50 % duty".

The time is the loop thread's CPU time (CLOCK_THREAD_CPUTIME_ID), so time spent
preempted on a shared host is not counted; both revisions are built with the
same Verilator flags and the same harness (bench/fp_simspeed_main.cpp), which
also prints the wall-clock figure.

Every row is measured with two entry points into the same binary (``--eval``):
"root", the model's own evaluation function (the cost of the RTL), and "api",
Verilator's public ``eval()``, which adds ~200 host instructions of per-call
housekeeping (a mutex, message queues) that does nothing for these designs but
is the same for every revision (see the harness). And with two C++ optimisation
levels (``--opt``): "-O3 -march=native", the project's co-simulation build
(fpga_sim/build.py), and "-O2", this benchmark's setting before. Verilator
flags: ``-O3 --x-assign fast --x-initial fast`` (the project's; no ``-fno-*``
switches: none helped, see rtl/README_fp.md).

    python bench/fp_simspeed.py                          # mul and add, b64, vs 17f3502
    python bench/fp_simspeed.py --base 17f3502 --ops mul --duty 1,0.5 --rounds 7
    python bench/fp_simspeed.py --opt "-O3 -march=native" --eval root

The revision's own fp_<op>_io.v is used if it has one, else the working tree's (the
wrapper only instantiates fp_<op> through its unchanged ports). Builds go to
build/simspeed/.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RTL = ROOT / "rtl"
WORK = ROOT / "build" / "simspeed"
MAIN_CPP = Path(__file__).resolve().parent / "fp_simspeed_main.cpp"
FORMATS = {"b64": (11, 52), "b32": (8, 23)}


def _rtl_files_at(rev: str) -> dict[str, bytes]:
    names = subprocess.run(["git", "-C", str(ROOT), "ls-tree", "--name-only", rev, "rtl/"],
                           capture_output=True, text=True, check=True).stdout.split()
    out = {}
    for n in names:
        base = Path(n).name
        if base.startswith("fp_") and (base.endswith(".v") or base.endswith(".vh")):
            out[base] = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:{n}"],
                                       capture_output=True, check=True).stdout
    return out


def _rtl_files_worktree() -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(RTL.glob("fp_*"))
            if p.suffix in (".v", ".vh")}


OPT_DEFAULT = ("-O3 -march=native", "-O2")


def build(label: str, files: dict[str, bytes], op: str, fmt: str,
          opt: str = OPT_DEFAULT[0]) -> Path:
    """Verilate fp_<op>_io from the given rtl files with C++ optimisation `opt`
    (model and harness; libverilated at -O1, as fpga_sim/build.py); return the
    executable."""
    wrapper = f"fp_{op}_io.v"
    if wrapper not in files:
        files = dict(files)
        files[wrapper] = (RTL / wrapper).read_bytes()
    tag = "".join(c if c.isalnum() else "_" for c in opt).strip("_")
    wd = WORK / f"{label}_{op}_{fmt}_{tag}"
    src = wd / "rtl"
    if wd.exists():
        shutil.rmtree(wd)
    src.mkdir(parents=True)
    for name, data in files.items():
        (src / name).write_bytes(data)
    exp_w, frac_w = FORMATS[fmt]
    top = f"fp_{op}_io"
    # The -O level goes into OPT_FAST/OPT_SLOW, the rest (e.g. -march=native) into CFLAGS
    # (Verilator splits -MAKEFLAGS at spaces).
    level = next((t for t in opt.split() if t.startswith("-O")), "-O2")
    extra = [t for t in opt.split() if not t.startswith("-O")]
    vfiles = sorted(str(src / n) for n in files if n.endswith(".v"))
    cmd = ["verilator", "--cc", "--exe", "--build", "-j", "1", "-O3",
           "--x-assign", "fast", "--x-initial", "fast", "-Wno-fatal", "-Wno-lint",
           "--top-module", top, f"-GEXP_W={exp_w}", f"-GFRAC_W={frac_w}", f"-I{src}",
           "-CFLAGS", f"{' '.join(extra)} -DVTOP=V{top} -DVTOP_H='\"V{top}.h\"' "
           f"-DVROOT=V{top}___024root -DVROOT_H='\"V{top}___024root.h\"' "
           f"-DVROOT_EVAL=V{top}___024root___eval",
           "-MAKEFLAGS", f"OPT_FAST={level} OPT_SLOW={level} OPT_GLOBAL=-O1",
           "--Mdir", str(wd / "obj"), "-o", "simspeed", *vfiles, str(MAIN_CPP)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise SystemExit(f"build {label} {op} {fmt} failed:\n{res.stdout[-3000:]}\n"
                         f"{res.stderr[-3000:]}")
    return wd / "obj" / "simspeed"


def _operand(rng: np.random.Generator, n: int, exp_w: int, frac_w: int,
             op: str) -> np.ndarray:
    emax = (1 << exp_w) - 1
    bias = emax >> 1
    frac = rng.integers(0, 1 << frac_w, n, dtype=np.uint64)
    cls = rng.choice(8, n, p=[0.55, 0.10, 0.08, 0.07, 0.07, 0.05, 0.04, 0.04])
    span = 40 if op == "add" else bias // 2
    exp = np.where(cls == 0, rng.integers(bias - 60, bias + 60, n),        # normal
          np.where(cls == 1, rng.integers(1, emax, n),                     # any normal
          np.where(cls == 2, 0,                                            # subnormal
          np.where(cls == 3, rng.integers(emax - span, emax, n),           # near overflow
          np.where(cls == 4, rng.integers(1, 1 + span, n),                 # near underflow
          np.where(cls == 5, 0,                                            # zero
                   emax))))))                                              # inf / NaN
    frac = np.where(cls == 5, 0, frac)
    frac = np.where(cls == 6, 0, frac)                                     # inf
    frac = np.where((cls == 7) & (frac == 0), 1, frac)                     # NaN
    sign = rng.integers(0, 2, n, dtype=np.uint64)
    w = exp_w + frac_w + 1
    return ((sign << np.uint64(w - 1)) | (exp.astype(np.uint64) << np.uint64(frac_w))
            | frac.astype(np.uint64))


def valid_pattern(rng: np.random.Generator, n: int, duty: float, pattern: str) -> np.ndarray:
    """in_valid per cycle: "random" (independent per cycle, the worst case for the host's
    branch predictor) or "burst" (alternating on/off runs of geometric length, mean on-run
    16 cycles, as the engine issues groups)."""
    if duty >= 1.0:
        return np.ones(n, dtype=np.uint64)
    if pattern == "random":
        return (rng.random(n) < duty).astype(np.uint64)
    mean_on = 16.0
    mean_off = mean_on * (1.0 - duty) / duty
    out = np.zeros(n, dtype=np.uint64)
    i, on = 0, True
    while i < n:
        run = int(rng.geometric(1.0 / (mean_on if on else mean_off)))
        if on:
            out[i:i + run] = 1
        i += run
        on = not on
    return out


def operand_table(path: Path, op: str, fmt: str, duty: float, n: int, seed: int,
                  pattern: str = "random") -> None:
    exp_w, frac_w = FORMATS[fmt]
    rng = np.random.default_rng(seed)
    a = _operand(rng, n, exp_w, frac_w, op)
    b = _operand(rng, n, exp_w, frac_w, op)
    if op == "add":
        # near-cancelling pairs: b = -a with a few low bits changed
        near = rng.random(n) < 0.15
        flip = np.uint64(1) << np.uint64(exp_w + frac_w)
        b = np.where(near, (a ^ flip) ^ rng.integers(0, 64, n, dtype=np.uint64), b)
    valid = valid_pattern(rng, n, duty, pattern)
    tab = np.stack([a, b, valid], axis=1).astype("<u8")
    with open(path, "wb") as fh:
        fh.write(np.array([n], dtype="<u8").tobytes())
        fh.write(tab.tobytes())


def run(exe: Path, table: Path, cycles: int, mode: str = "root") -> tuple[float, str, int]:
    out = subprocess.run([str(exe), str(table), str(cycles), mode], capture_output=True,
                         text=True, check=True).stdout.split()
    return float(out[1]), out[3], int(out[5])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", default="17f3502", help="git revision to compare against")
    ap.add_argument("--ops", default="mul,add")
    ap.add_argument("--fmt", default="b64", choices=sorted(FORMATS))
    ap.add_argument("--duty", default="1,0.5", help="comma-separated in_valid duties")
    ap.add_argument("--pattern", default="random,burst",
                    help="in_valid patterns below full duty: random, burst (comma-separated)")
    ap.add_argument("--opt", action="append",
                    help="C++ optimisation flags of model and harness (repeatable; default: "
                         + " and ".join(f"'{o}'" for o in OPT_DEFAULT) + ")")
    ap.add_argument("--eval", default="root,api",
                    help="entry points, comma-separated: root (the model's evaluation), "
                         "api (Verilator's eval(), with its per-call housekeeping)")
    ap.add_argument("--cycles", type=int, default=2_000_000)
    ap.add_argument("--rounds", type=int, default=5, help="alternating runs per revision")
    ap.add_argument("--table", type=int, default=1 << 16, help="operand table entries")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    opts = args.opt or list(OPT_DEFAULT)
    modes = args.eval.split(",")
    if any(m not in ("root", "api") for m in modes):
        raise SystemExit(f"--eval: root and/or api, not {args.eval}")
    if not shutil.which("verilator"):
        raise SystemExit("verilator not on PATH (source scripts/env.sh)")
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True, check=True).stdout.strip()
    dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "rtl"],
                           capture_output=True, text=True, check=True).stdout.strip()
    new_label = f"worktree ({head}{', dirty' if dirty else ''})"
    base_files = _rtl_files_at(args.base)
    new_files = _rtl_files_worktree()
    WORK.mkdir(parents=True, exist_ok=True)
    print(f"fp simulation speed, {args.fmt}, {args.cycles} cycles per run, best of "
          f"{args.rounds} alternating runs, host {os.uname().nodename} "
          f"({os.cpu_count()} cpus, load {os.getloadavg()[0]:.2f})")
    print(f"{'unit':8s} {'C++ opt':18s} {'eval':4s} {'duty':>5s} {'pattern':8s} "
          f"{args.base + ' ns/cyc':>16s} {'new ns/cyc':>11s} {'speed-up':>9s}  hashes")
    ok = True
    for op in args.ops.split(","):
        runs = []
        for duty in (float(d) for d in args.duty.split(",")):
            for pattern in (["full"] if duty >= 1.0 else args.pattern.split(",")):
                runs.append((duty, pattern))
        tables = {}
        for duty, pattern in runs:
            tables[duty, pattern] = WORK / f"operands_{op}_{args.fmt}_{duty:g}_{pattern}.bin"
            operand_table(tables[duty, pattern], op, args.fmt, duty, args.table, args.seed,
                          pattern)
        first_hash: dict = {}   # every build, mode and round must give the same stream
        for opt in opts:
            exes = {"base": build("base", base_files, op, args.fmt, opt),
                    "new": build("new", new_files, op, args.fmt, opt)}
            for duty, pattern in runs:
                for mode in modes:
                    best = {"base": float("inf"), "new": float("inf")}
                    seen = set()
                    nout = 0
                    for _ in range(args.rounds):
                        for label, exe in exes.items():
                            ns, h, nout = run(exe, tables[duty, pattern], args.cycles, mode)
                            best[label] = min(best[label], ns)
                            seen.add(h)
                    ref = first_hash.setdefault((duty, pattern), next(iter(seen)))
                    same = seen == {ref}
                    ok &= same
                    print(f"fp_{op:5s} {opt:18s} {mode:4s} {duty:5.2f} {pattern:8s} "
                          f"{best['base']:16.2f} {best['new']:11.2f} "
                          f"{best['base'] / best['new']:8.2f}x  "
                          f"{ref if same else 'DIFFER: ' + ' '.join(sorted(seen))} "
                          f"({nout} outputs)", flush=True)
    print(f"new = {new_label}; base = {args.base}; hashes: every revision, build, entry point "
          f"and round of a row {'agree' if ok else 'DO NOT agree'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
