"""Tables of a benchmark result: the comparison with the paper's Table 3, the
hardware cost next to its Figure 13, the target checks, and their Markdown."""

from __future__ import annotations

from bench.paper import CLOCK_HZ, FIGURE13, PAPER_64_SECONDS, TABLE3

# Targets of project issue 8 (n = 64, N = 13).
TARGET_COMPUTE_CYCLES = 33_500
TARGET_COMPUTE_S = 0.27e-3
TARGET_SPEEDUP = 58
TARGET_ENGINE_MULS = 1_048_704
PAPER_MULS_64 = 2_057_088


def _find(rows, **key):
    for r in rows:
        if all(r.get(k) == v for k, v in key.items()):
            return r
    return None


def table3(res: dict) -> list[dict]:
    """The paper's five designs, our engine modeled at 125 MHz (LANES = 1, 6, 36;
    compute counter and total counter), and the CPU figures measured here; n = 64, N = 13."""
    rows = [{"design": name, "seconds": s, "source": "paper"} for name, s in TABLE3]
    for lanes in sorted({r["lanes"] for r in res["cycles"]}):
        r = _find(res["cycles"], lanes=lanes, N=13, n=64)
        if r is None:
            continue
        rows.append({"design": f"ours, LANES={lanes}, compute (COMPUTE counter)",
                     "seconds": r["compute_cycles"] / CLOCK_HZ, "cycles": r["compute_cycles"],
                     "source": "ours (modeled)"})
        rows.append({"design": f"ours, LANES={lanes}, job incl. 64-bit I/O (CYCLES)",
                     "seconds": r["total_cycles"] / CLOCK_HZ, "cycles": r["total_cycles"],
                     "source": "ours (modeled)"})
    w = _find(res["walltime"]["rows"], N=13, n=64)
    if w is not None:
        names = {"conventional_augment": "CPU here: conventional J P J' (numpy)",
                 "conventional_augment_1thread": "CPU here: conventional J P J', 1 thread",
                 "block_augment": "CPU here: block form, bit-exact (numpy)",
                 "blas_block_augment": "CPU here: block form, BLAS",
                 "blas_block_augment_1thread": "CPU here: block form, BLAS, 1 thread",
                 "cosim_round_trip": "co-simulated FPGA round trip (Verilator)"}
        for key, name in names.items():
            m = w["methods"][key]
            rows.append({"design": name, "seconds": m["median_s"], "source": "measured here",
                         "min_s": m["min_s"], "max_s": m["max_s"], "runs": m["runs"]})
    for r in rows:
        r["vs_paper_reduced"] = PAPER_64_SECONDS / r["seconds"]
    return rows


def _check(name: str, value, limit, ok: bool | None, unit: str = "", note: str = "",
           info: bool = False) -> dict:
    status = "info" if info else "not measured" if ok is None else ("pass" if ok else "miss")
    return {"target": name, "value": value, "limit": limit, "unit": unit, "status": status,
            "note": note}


def targets(res: dict) -> list[dict]:
    out = []
    r36 = _find(res["cycles"], lanes=36, N=13, n=64)
    w64 = _find(res["walltime"]["rows"], N=13, n=64)
    if r36:
        c = r36["compute_cycles"]
        out.append(_check("compute cycles, n=64 N=13 LANES=36", c, TARGET_COMPUTE_CYCLES,
                          c <= TARGET_COMPUTE_CYCLES, "cycles", "<="))
        t = c / CLOCK_HZ
        out.append(_check("compute time at 125 MHz", t, TARGET_COMPUTE_S, t <= TARGET_COMPUTE_S,
                          "s", "<="))
        sp = PAPER_64_SECONDS / t
        out.append(_check("speed-up over the paper's 15.6 ms (compute)", sp, TARGET_SPEEDUP,
                          sp >= TARGET_SPEEDUP, "x", ">="))
        sp_t = PAPER_64_SECONDS / (r36["total_cycles"] / CLOCK_HZ)
        out.append(_check("speed-up over the paper incl. 64-bit I/O (CYCLES)", sp_t,
                          TARGET_SPEEDUP, sp_t >= TARGET_SPEEDUP, "x",
                          "not a target: the same ratio on the whole job's cycles", info=True))
    else:
        out.append(_check("compute cycles, n=64 N=13 LANES=36", None, TARGET_COMPUTE_CYCLES, None))
    r = _find(res["cycles"], N=13, n=64)
    if r:
        m = r["engine_multiplications"]
        out.append(_check("engine MULS counter, n=64 N=13", m, TARGET_ENGINE_MULS,
                          m == TARGET_ENGINE_MULS, "multiplications",
                          f"= (the paper's design: {PAPER_MULS_64:,}); difference "
                          f"{m - TARGET_ENGINE_MULS:+,}"))
    else:
        out.append(_check("engine MULS counter, n=64 N=13", None, TARGET_ENGINE_MULS, None))
    if w64:
        fpga = w64["modeled_fpga"]["total_s"]
        blas = w64["methods"]["blas_block_augment"]["median_s"]
        best = min(v["median_s"] for k, v in w64["methods"].items() if k != "cosim_round_trip")
        out.append(_check(f"modeled FPGA time (LANES={w64['modeled_fpga']['lanes']}, 125 MHz, "
                          "CYCLES incl. I/O) < BLAS block time here, n=64",
                          fpga, blas, fpga < blas, "s",
                          f"best CPU median of any method: {best * 1e3:.3f} ms "
                          f"({'below' if fpga < best else 'NOT below'})"))
        cos = w64["methods"]["cosim_round_trip"]["median_s"]
        conv = w64["methods"]["conventional_augment"]["median_s"]
        conv1 = w64["methods"]["conventional_augment_1thread"]["median_s"]
        out.append(_check("co-simulated round trip < conventional_augment, n=64", cos, conv,
                          cos < conv, "s", "medians, same run, same inputs; conventional "
                          f"with 1 BLAS thread: {conv1 * 1e3:.1f} ms "
                          f"({'slower' if cos < conv1 else 'faster'} than the round trip)"))
    else:
        out.append(_check("modeled FPGA time < best CPU time, n=64", None, None, None))
        out.append(_check("co-simulated round trip < conventional_augment, n=64", None, None,
                          None))
    return out


_DEVICES = {"xc7": "Xilinx 7-series (generic)", "xc3sda": "Spartan-3A DSP (Yosys experimental)",
            "ecp5": "Lattice ECP5 LFE5UM5G-85F"}
_BRAM_UNITS = {"xc7": "RAMB36", "xc3sda": "RAMB16", "ecp5": "DP16KD"}


def hardware_rows(synth: dict) -> list[dict]:
    """Synthesis estimates next to the paper's Figure 13 (one row per target)."""
    rows = [{"design": "paper, Figure 13",
             "device": f"{FIGURE13['device']} ({FIGURE13['slices']:,} slices)",
             "luts": FIGURE13["luts"], "ffs": FIGURE13["ffs"], "dsp": FIGURE13["dsp48"],
             "bram": FIGURE13["bram"], "slices": FIGURE13["slices"],
             "fmax_mhz": FIGURE13["fmax_mhz"], "flow": "vendor (ISE), as published"}]
    for name, t in sorted(synth.get("targets", {}).items()):
        if "summary" not in t:
            rows.append({"design": name, "error": t.get("error", "?")[:200]})
            continue
        s = t["summary"]
        fmax = None
        if t.get("fmax"):
            fmax = min(v["achieved_mhz"] for v in t["fmax"].values())
        device = _DEVICES[t["flow"]]
        rows.append({"design": name, "note": t.get("note", ""), "device": device,
                     "flow": t["flow"], "luts": s["luts"], "ffs": s["ffs"], "dsp": s["dsp"],
                     "bram": s["bram36_equiv"] if t["flow"] == "xc7" else s["bram18"],
                     "bram_unit": _BRAM_UNITS[t["flow"]],
                     "lutram_cells": s["lutram_cells"], "fmax_mhz": fmax,
                     "synth_seconds": t.get("synth_seconds"),
                     "pnr_seconds": t.get("pnr_seconds")})
    return rows


# ---------------------------------------------------------------- markdown

def _fmt_s(s: float) -> str:
    if s >= 0.1:
        return f"{s:.4f} s"
    if s >= 1e-4:
        return f"{s * 1e3:.3f} ms"
    return f"{s * 1e6:.1f} µs"


def md_table3(rows: list[dict]) -> str:
    lines = ["| design | source | time (64 features, N = 13) | cycles at 125 MHz "
             "| x faster than the paper's 15.6 ms |", "|---|---|---:|---:|---:|"]
    for r in rows:
        spread = ""
        if "min_s" in r:
            spread = f" ({_fmt_s(r['min_s'])} – {_fmt_s(r['max_s'])}, {r['runs']} runs)"
        cyc = f"{r['cycles']:,}" if "cycles" in r else (
            f"{round(r['seconds'] * CLOCK_HZ):,}" if r["source"] == "paper" else "")
        lines.append(f"| {r['design']} | {r['source']} | {_fmt_s(r['seconds'])}{spread} | {cyc} "
                     f"| {r['vs_paper_reduced']:.3g} |")
    return "\n".join(lines)


def md_cycles(rows: list[dict]) -> str:
    lines = ["| LANES | N | n | COMPUTE | ceil(MULS/LANES) | ratio | CYCLES (job) | input words "
             "| output beats | paper Fig. 9 at 1 mul/cycle | bit-exact |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---:|"]
    for r in sorted(rows, key=lambda r: (r["N"], r["lanes"], r["n"])):
        lines.append(f"| {r['lanes']} | {r['N']} | {r['n']} | {r['compute_cycles']:,} "
                     f"| {r['lower_bound_compute_cycles']:,} | {r['compute_over_bound']:.3f} "
                     f"| {r['total_cycles']:,} | {r['in_words']:,} | {r['out_beats']:,} "
                     f"| {r['paper_cycles_fig9']:,} "
                     f"| {'yes' if r['bit_exact_vs_block_augment'] else 'NO'} |")
    return "\n".join(lines)


def md_multiplications(rows: list[dict]) -> str:
    lines = [("| N | n | conventional J P J' | paper (Fig. 9) | ours (docs/design.md §2) | "
              "engine MULS |"),
             "|---:|---:|---:|---:|---:|---:|"]
    for r in sorted(rows, key=lambda r: (r["N"], r["n"])):
        eng = f"{r['engine_counter']:,}" if r.get("engine_counter") is not None else "–"
        lines.append(f"| {r['N']} | {r['n']} | {r['conventional']:,} | {r['paper']:,} "
                     f"| {r['ours']:,} | {eng} |")
    return "\n".join(lines)


def md_walltime(wt: dict) -> str:
    keys = ["conventional_augment", "conventional_augment_1thread", "block_augment",
            "blas_block_augment",
            "blas_block_augment_1thread", "cosim_round_trip"]
    lines = ["| N | n | " + " | ".join(keys) + f" | modeled FPGA, LANES={wt['lanes']}, "
             "125 MHz (CYCLES) |", "|---:|---:|" + "---:|" * (len(keys) + 1)]
    for r in sorted(wt["rows"], key=lambda r: (r["N"], r["n"])):
        cells = []
        for k in keys:
            m = r["methods"][k]
            cells.append(f"{_fmt_s(m['median_s'])} [{_fmt_s(m['min_s'])}–{_fmt_s(m['max_s'])}]")
        lines.append(f"| {r['N']} | {r['n']} | " + " | ".join(cells)
                     + f" | {_fmt_s(r['modeled_fpga']['total_s'])} |")
    return "\n".join(lines)


def md_hardware(rows: list[dict]) -> str:
    lines = ["| design | device / flow | LUTs | FFs | DSP | BRAM | LUTRAM cells | Fmax "
             "| tool time |", "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['design']} | failed: {r['error'][:80]} | | | | | | | |")
            continue
        bram = r["bram"]
        if "bram_unit" in r:
            bram = f"{bram:g} {r['bram_unit']}"
        fmax = f"{r['fmax_mhz']:.1f} MHz" if r.get("fmax_mhz") else "–"
        tt = ""
        if r.get("synth_seconds") is not None:
            tt = f"{r['synth_seconds']:.0f} s"
            if r.get("pnr_seconds") is not None:
                tt += f" + P&R {r['pnr_seconds']:.0f} s"
        name = r["design"] + (f" ({r['note']})" if r.get("note") else "")
        lines.append(f"| {name} | {r['device']} | {r['luts']:,} | {r['ffs']:,} | {r['dsp']} "
                     f"| {bram} | {r.get('lutram_cells', '')} | {fmax} "
                     f"| {tt} |")
    return "\n".join(lines)


def md_targets(rows: list[dict]) -> str:
    lines = ["| target | value | limit | status | note |", "|---|---:|---:|:---:|---|"]
    for t in rows:
        def f(v, unit=t["unit"]):
            if v is None:
                return "–"
            if unit == "s":
                return _fmt_s(v)
            if unit == "x":
                return f"{v:.1f}x"
            return f"{v:,}"
        lines.append(f"| {t['target']} | {f(t['value'])} | {f(t['limit'])} "
                     f"| **{t['status']}** | {t['note']} |")
    return "\n".join(lines)


def markdown(res: dict) -> str:
    meta = res["meta"]
    pools = meta["blas"].get("threadpools")
    blas = ", ".join(f"{p['internal_api']} {p['version']} ({p['architecture']}, "
                     f"{p['num_threads']} threads)" for p in pools) if isinstance(pools, list) \
        else str(pools)
    load = "/".join(f"{x:.1f}" for x in meta["load_average_at_start"])
    load_end = "/".join(f"{x:.1f}" for x in meta["load_average_at_end"])
    parts = [
        f"Run: {meta['date']}, commit `{meta['git_commit']}`, mode `{meta['mode']}`, "
        f"{meta['run_seconds']:.0f} s. Machine: {meta['host']['cpu']}, "
        f"{meta['host']['nproc']} cores, numpy {meta['blas']['numpy']}, BLAS: {blas}; "
        f"OPENBLAS_CORETYPE={meta['blas']['OPENBLAS_CORETYPE']}. Load average (1/5/15 min) "
        f"{load} at the start, {load_end} at the end (the machine is shared).",
        "### Targets", md_targets(res["targets"]),
        "### Against the paper's Table 3 (64 features, N = 13)", md_table3(res["table3"]),
        "### Cycles (engine counters)", md_cycles(res["cycles"]),
        "### Multiplications", md_multiplications(res["multiplications"]),
        "### Wall time on this machine (median [min–max])", md_walltime(res["walltime"]),
        "### Hardware cost (Yosys / nextpnr estimates) next to the paper's Figure 13",
        md_hardware(res["hardware"]["rows"]),
    ]
    return "\n\n".join(parts) + "\n"


BEGIN = "<!-- BEGIN GENERATED (cov_accel_bench rewrites this part; edit the text above) -->"
END = "<!-- END GENERATED -->"


def update_readme(readme, res: dict, plots: list[str]) -> bool:
    """Replace the generated part of bench/README.md with the plots and the tables of
    ``res``. Returns False (and changes nothing) if the markers are missing."""
    text = readme.read_text()
    if BEGIN not in text or END not in text:
        return False
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    figs = "\n\n".join(f"![{p[:-4]}]({p})" for p in plots)
    body = f"\n\n## Results\n\n{figs}\n\n{markdown(res)}\n"
    readme.write_text(head + BEGIN + body + END + tail)
    return True
