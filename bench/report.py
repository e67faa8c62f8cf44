"""Tables of a benchmark result: the comparison with the paper's Table 3, the
hardware cost next to its Figure 13, the per-device table of the hardware profiles
(``fpga_sim/profiles.json``), the target checks, and their Markdown."""

from __future__ import annotations

from bench.paper import CLOCK_HZ, FIGURE13, PAPER_64_SECONDS, TABLE3
from fpga_sim import profiles as hw
from fpga_sim.engine_format import PADD_SHARED, columns_skipped, in_words, out_words

# the Table 3 job: 64 new features on the camera state alone, one shared Padd
TABLE3_N, TABLE3_STATE = 64, 13
CPU_BLOCK = "blas_block_augment"  # the fastest CPU form measured (numpy @, BLAS)
CPU_BLOCK_EXACT = "block_augment"  # the bit-exact block form (elementwise numpy)

# Targets of project issue 8 (n = 64, N = 13), stated for LANES 36: checked on the engine
# configuration of the LANES 36 hardware profile at its clock (``target_config``)
TARGET_LANES = 36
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


def device_time(profile: hw.Profile, total_cycles: int, state_dim: int, n: int) -> dict:
    """The engine's time on ``profile`` for a job of ``total_cycles`` (N, n; shared Padd):
    fpga (cycles at the profile's clock), host link (the job's words over its link model)
    and device time (their sum)."""
    fpga = total_cycles / profile.clock_hz
    link = profile.link_time_s(in_words(state_dim, n, PADD_SHARED), out_words(state_dim, n))
    return {"fpga_s": fpga, "link_s": link, "device_s": fpga + link}


def run_rtl_hash(res: dict) -> str:
    """The RTL hash of the run that made ``res`` (stored by the run; for an older result,
    from git at its commit; '' when unknown, e.g. a run on an uncommitted tree)."""
    meta = res.get("meta", {})
    stored = meta.get("profiles", {}).get("rtl_sha256")
    if stored:
        return stored
    commit = str(meta.get("git_commit", ""))
    if not commit or commit.endswith("+dirty") or commit == "unknown":
        return ""
    from bench.profiles import git_rtl_hash

    return git_rtl_hash(commit)


def device_rows(res: dict, table: hw.ProfileTable | None = None) -> list[dict]:
    """One row per hardware profile: device, lanes, clock and its source, resources, the
    n = 64, N = 13 device time (the engine's CYCLES counter of this run at the profile's
    LANES, the profile's clock and link), its ratio to the paper's 15.6 ms and to the CPU
    block forms measured in the same run (> 1: the device is faster)."""
    table = table or hw.load()
    here = run_rtl_hash(res)
    w = _find(res.get("walltime", {}).get("rows", []), N=TABLE3_STATE, n=TABLE3_N)
    cpu = {k: w["methods"][k]["median_s"] for k in (CPU_BLOCK, CPU_BLOCK_EXACT)} if w else {}
    rows = []
    for p in table.profiles.values():
        r = _find(res.get("cycles", []), lanes=p.lanes, N=TABLE3_STATE, n=TABLE3_N)
        row = {"profile": p.name, "device": p.device, "lanes": p.lanes,
               "clock_mhz": p.clock_hz / 1e6, "clock_kind": p.clock_kind,
               "clock_source": p.clock_source, "rtl_sha256": p.rtl_sha256,
               "rtl_is_this_run": p.rtl_sha256 == here, "link": p.link.describe(),
               "resources": {k: dict(v) for k, v in p.resources.items()},
               "default": p.name == table.default_name, "notes": p.notes}
        if r is not None:
            t = device_time(p, r["total_cycles"], TABLE3_STATE, TABLE3_N)
            row.update(total_cycles=r["total_cycles"], **t,
                       vs_paper=PAPER_64_SECONDS / t["device_s"],
                       vs_cpu_block={k: v / t["device_s"] for k, v in cpu.items()},
                       cpu_s=cpu)
        rows.append(row)
    return rows


def table3(res: dict) -> list[dict]:
    """The paper's five designs, our engine on each hardware profile (the run's CYCLES
    counter at the profile's LANES and clock; with and without the host link), and the
    CPU figures measured here; n = 64, N = 13."""
    rows = [{"design": name, "seconds": s, "source": "paper"} for name, s in TABLE3]
    for d in device_rows(res):
        if "device_s" not in d:
            continue
        kind = "P&R clock" if d["clock_kind"] == hw.PLACE_AND_ROUTE else "assumed clock"
        what = f"ours, {d['profile']} (LANES={d['lanes']}, {d['clock_mhz']:.4g} MHz, {kind})"
        rows.append({"design": f"{what}: engine (CYCLES)", "seconds": d["fpga_s"],
                     "cycles": d["total_cycles"], "source": "ours (profile)"})
        rows.append({"design": f"{what}: device, incl. host link", "seconds": d["device_s"],
                     "cycles": d["total_cycles"], "source": "ours (profile)"})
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


def target_profile(table: hw.ProfileTable | None = None) -> hw.Profile | None:
    """The hardware profile issue 8's targets are checked on: the one with LANES 36
    (None when fpga_sim/profiles.json has none)."""
    table = table or hw.load()
    return next((p for p in table.profiles.values() if p.lanes == TARGET_LANES), None)


def target_config_text(tc: dict) -> tuple[str, str]:
    """('xczu7ev-l36: LANES 36, IN_WORDS 1, OUT_WORDS 4, MAX_N 64, MAX_STATE 613',
    '106.15 MHz, assumed'): the configuration and the clock of a ``target_config``."""
    config = (f"{tc['profile']}: LANES {tc['lanes']}, IN_WORDS {tc['in_words']}, "
              f"OUT_WORDS {tc['out_words']}, MAX_N {tc['max_n']}, MAX_STATE {tc['max_state']}")
    return config, f"{tc['clock_hz'] / 1e6:.5g} MHz, {tc['clock_kind']}"


def targets(res: dict) -> list[dict]:
    """Issue 8's targets: the cycles and times of its job on the LANES 36 profile's
    engine configuration at that profile's clock (``target_config``), the MULS counter,
    and the CPU comparisons of the same run."""
    out = []
    tc = res.get("target_config") or {}
    r36 = tc.get("row")
    w64 = _find(res["walltime"]["rows"], N=13, n=64)
    if r36:
        config, clock = target_config_text(tc)
        clk = tc["clock_hz"]
        exact = "bit-exact" if r36["bit_exact"] else "NOT bit-exact"
        c = r36["compute_cycles"]
        out.append(_check(f"compute cycles, n=64 N=13 ({config})", c, TARGET_COMPUTE_CYCLES,
                          c <= TARGET_COMPUTE_CYCLES, "cycles", f"<=; {exact}"))
        t = c / clk
        out.append(_check(f"compute time at the profile's clock ({clock})", t,
                          TARGET_COMPUTE_S, t <= TARGET_COMPUTE_S, "s", "<="))
        sp = PAPER_64_SECONDS / t
        out.append(_check(f"speed-up over the paper's 15.6 ms (compute, {clock})", sp,
                          TARGET_SPEEDUP, sp >= TARGET_SPEEDUP, "x", ">="))
        sp_t = PAPER_64_SECONDS / (r36["total_cycles"] / clk)
        out.append(_check(f"speed-up over the paper incl. 64-bit I/O (CYCLES, {clock})", sp_t,
                          TARGET_SPEEDUP, sp_t >= TARGET_SPEEDUP, "x",
                          "not a target: the same ratio on the whole job's cycles", info=True))
    else:
        why = tc.get("error", "this result has no run at the LANES 36 profile's configuration")
        for name, limit in (("compute cycles, n=64 N=13 LANES=36", TARGET_COMPUTE_CYCLES),
                            ("compute time at the LANES 36 profile's clock", TARGET_COMPUTE_S),
                            ("speed-up over the paper's 15.6 ms (compute)", TARGET_SPEEDUP)):
            out.append(_check(name, None, limit, None, note=why))
    r = _find(res["cycles"], N=13, n=64)
    if r:
        m = r["engine_multiplications"]
        out.append(_check("engine MULS counter, n=64 N=13", m, TARGET_ENGINE_MULS,
                          m == TARGET_ENGINE_MULS, "multiplications",
                          f"= (the paper's design: {PAPER_MULS_64:,}); difference "
                          f"{m - TARGET_ENGINE_MULS:+,}"))
    else:
        out.append(_check("engine MULS counter, n=64 N=13", None, TARGET_ENGINE_MULS, None))
    if w64 and r36:
        fpga = r36["total_cycles"] / tc["clock_hz"]
        blas = w64["methods"]["blas_block_augment"]["median_s"]
        best = min(v["median_s"] for k, v in w64["methods"].items() if k != "cosim_round_trip")
        out.append(_check(f"modeled FPGA time ({tc['profile']}, {target_config_text(tc)[1]}, "
                          "CYCLES incl. I/O) < BLAS block time here, n=64",
                          fpga, blas, fpga < blas, "s",
                          f"best CPU median of any method: {best * 1e3:.3f} ms "
                          f"({'below' if fpga < best else 'NOT below'})"))
    else:
        out.append(_check("modeled FPGA time < BLAS block time here, n=64", None, None, None))
    if w64:
        cos = w64["methods"]["cosim_round_trip"]["median_s"]
        conv = w64["methods"]["conventional_augment"]["median_s"]
        conv1 = w64["methods"]["conventional_augment_1thread"]["median_s"]
        out.append(_check("co-simulated round trip < conventional_augment, n=64", cos, conv,
                          cos < conv, "s", "medians, same run, same inputs; conventional "
                          f"with 1 BLAS thread: {conv1 * 1e3:.1f} ms "
                          f"({'slower' if cos < conv1 else 'faster'} than the round trip)"))
    else:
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
    lines = ["| design | source | time (64 features, N = 13) | cycles (paper: at its 125 MHz) "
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


def _dv_cols(row: dict) -> str:
    """'0x007f (6 skipped)': the DV_COLS a job ran with; '-' in results recorded before."""
    cols = row.get("dv_cols")
    if not cols:
        return "-"
    return f"0x{cols:04x} ({columns_skipped(cols)} skipped)"


def md_cycles(rows: list[dict]) -> str:
    lines = ["| LANES | N | n | COMPUTE | ceil(MULS/LANES) | ratio | CYCLES (job) | input words "
             "| output beats | DV_COLS | paper Fig. 9 at 1 mul/cycle | bit-exact |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---:|"]
    for r in sorted(rows, key=lambda r: (r["N"], r["lanes"], r["n"])):
        lines.append(f"| {r['lanes']} | {r['N']} | {r['n']} | {r['compute_cycles']:,} "
                     f"| {r['lower_bound_compute_cycles']:,} | {r['compute_over_bound']:.3f} "
                     f"| {r['total_cycles']:,} | {r['in_words']:,} | {r['out_beats']:,} "
                     f"| {_dv_cols(r)} | {r['paper_cycles_fig9']:,} "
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


def _res_cell(res: dict, key: str) -> str:
    r = res.get(key)
    if not r:
        return "–"
    used = "?" if r["used"] is None else f"{r['used']:,.0f}"
    return f"{used} / {r['available']:,}"


def md_devices(rows: list[dict]) -> str:
    lines = ["| profile | device | LANES | clock | clock source | LUT | FF | DSP | BRAM "
             "| n = 64 device time (engine + link) | x paper's 15.6 ms | x CPU block (BLAS) "
             "| x CPU block (bit-exact) |",
             "|---|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for d in rows:
        res = d["resources"]
        name = d["profile"] + (" (default)" if d["default"] else "")
        rtl = "" if d["rtl_is_this_run"] else ", other RTL than this run's"
        clock = f"{d['clock_mhz']:.4g} MHz, {d['clock_kind']}{rtl}"
        if "device_s" in d:
            t = (f"{_fmt_s(d['device_s'])} ({_fmt_s(d['fpga_s'])} + "
                 f"{_fmt_s(d['link_s'])})")
            vs = f"{d['vs_paper']:.3g}"
            cpu = d["vs_cpu_block"]
            blas = f"{cpu[CPU_BLOCK]:.3g}" if CPU_BLOCK in cpu else "–"
            exact = f"{cpu[CPU_BLOCK_EXACT]:.3g}" if CPU_BLOCK_EXACT in cpu else "–"
        else:
            t, vs, blas, exact = f"not measured (no LANES={d['lanes']} run)", "–", "–", "–"
        lines.append(f"| {name} | {d['device']} | {d['lanes']} | {clock} | {d['clock_source']} "
                     f"| {_res_cell(res, 'lut')} | {_res_cell(res, 'ff')} "
                     f"| {_res_cell(res, 'dsp')} | {_res_cell(res, 'bram')} | {t} | {vs} "
                     f"| {blas} | {exact} |")
    return "\n".join(lines)


def devices_paragraph(rows: list[dict]) -> str:
    """Where an FPGA of each class stands against this machine's CPU, in words, from the
    figures of the run (nothing typed by hand)."""
    measured = [d for d in rows if "device_s" in d and CPU_BLOCK in d["vs_cpu_block"]]
    if not measured:
        return ("No profile's lane count was run with n = 64, N = 13 in this run, so no "
                "device time is compared with the CPU here.")
    cpu = measured[0]["cpu_s"]
    out = [f"Against this machine's CPU (the BLAS block form, median "
           f"{_fmt_s(cpu[CPU_BLOCK])}; the bit-exact numpy block form "
           f"{_fmt_s(cpu[CPU_BLOCK_EXACT])}; n = 64, N = 13, same run):", ""]
    for d in measured:
        ratio = d["vs_cpu_block"][CPU_BLOCK]
        verdict = (f"{ratio:.3g}x faster than" if ratio > 1 else
                   f"{1 / ratio:.3g}x slower than")
        link_share = d["link_s"] / d["device_s"]
        clock = ("a placed-and-routed clock" if d["clock_kind"] == hw.PLACE_AND_ROUTE else
                 "an assumed clock (no P&R for this device)")
        rtl = "" if d["rtl_is_this_run"] else ", measured on other RTL than this run's"
        spare = cpu[CPU_BLOCK] - d["link_s"]
        if ratio > 1:
            need = ""
        elif spare > 0:
            need = (f" To match the CPU it would need {d['total_cycles'] / spare / 1e6:,.0f} "
                    f"MHz at these cycles (or more lanes).")
        else:
            need = " Its host link alone takes longer than the CPU's whole job."
        out.append(f"* {d['profile']} ({d['device']}, LANES = {d['lanes']}, "
                   f"{d['clock_mhz']:.4g} MHz, {clock}{rtl}): {_fmt_s(d['device_s'])}, "
                   f"{verdict} the CPU, {d['vs_paper']:.3g}x the paper's speed; the host link "
                   f"is {link_share:.0%} of it ({d['link']}).{need}")
    out.append("")
    out.append("Device time is the engine's cycle count at the profile's clock plus the "
               "job's words over the profile's link, one after the other (an upper bound if "
               "the DMA overlapped the compute); the link figures are nominal or published "
               "effective rates, not measured on a board; an assumed clock is a placeholder "
               "until that device is placed and routed.")
    return "\n".join(out)


def md_targets_config(tc: dict | None) -> str:
    """The sentence above the target table: where and at what clock they were measured."""
    if not tc or "row" not in tc:
        why = (tc or {}).get("error", "this result has no run at the LANES 36 profile's "
                             "engine configuration (an older result)")
        return f"Issue 8's cycle and time targets: not measured ({why})."
    config, clock = target_config_text(tc)
    return (f"Issue 8's cycle and time targets are measured on the engine configuration of "
            f"hardware profile {config} (fpga_sim/profiles.json), at that profile's clock: "
            f"{clock} ({tc['clock_source']}). The other tables model their times at the "
            f"paper's {CLOCK_HZ / 1e6:g} MHz.")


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
        "### Targets", md_targets_config(res.get("target_config")), md_targets(res["targets"]),
        "### Against the paper's Table 3 (64 features, N = 13)", md_table3(res["table3"]),
        "### Per device: the hardware profiles (fpga_sim/profiles.json), n = 64, N = 13",
        md_devices(res["devices"]), devices_paragraph(res["devices"]),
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
