"""PNG plots of a benchmark result (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 - after the backend choice

from bench.paper import PAPER_64_CYCLES, PAPER_64_SECONDS  # noqa: E402
from bench.report import CPU_BLOCK, CPU_BLOCK_EXACT, device_time  # noqa: E402
from fpga_sim import profiles as hw  # noqa: E402

_LANE_COLORS = {1: "tab:blue", 6: "tab:orange", 36: "tab:green"}
_DEVICE_COLORS = {1: "black", 6: "tab:gray", 36: "tab:olive"}  # apart from the CPU methods



def _grid_and_legend(ax) -> None:
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


def _save(fig, path: Path) -> None:
    """Every plot is written the same way (size, resolution) and its figure released."""
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

def _color(lanes: int) -> str:
    return _LANE_COLORS.get(lanes, "tab:purple")


def cycles_plot(res: dict, path: Path) -> None:
    rows = res["cycles"]
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(13, 5.2))
    for N, style, mk in ((13, "-", "o"), (133, "--", "s")):
        for lanes in sorted({r["lanes"] for r in rows}):
            rs = sorted((r for r in rows if r["lanes"] == lanes and r["N"] == N),
                        key=lambda r: r["n"])
            if not rs:
                continue
            ns = [r["n"] for r in rs]
            ax.plot(ns, [r["compute_cycles"] for r in rs], style, marker=mk,
                    color=_color(lanes), label=f"engine LANES={lanes}, N={N}")
            ax.plot(ns, [r["lower_bound_compute_cycles"] for r in rs], ":",
                    color=_color(lanes), alpha=0.7)
            ax2.plot(ns, [r["compute_over_bound"] for r in rs], style, marker=mk,
                     color=_color(lanes), label=f"LANES={lanes}, N={N}")
        rs = sorted({r["n"]: r for r in rows if r["N"] == N}.values(), key=lambda r: r["n"])
        if rs:
            ax.plot([r["n"] for r in rs], [r["paper_cycles_fig9"] for r in rs], style,
                    color="black", label=f"paper, Fig. 9 at 1 mul/cycle, N={N}")
    ax.plot([64], [PAPER_64_CYCLES], "k*", markersize=14,
            label="paper, 64 features: 0.015615 s at 125 MHz")
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("new features n")
    ax.set_ylabel("compute cycles")
    ax.set_title("Engine COMPUTE counter (dotted: ceil(MULS / LANES))")
    _grid_and_legend(ax)
    ax2.set_xscale("log", base=2)
    ax2.axhline(1.0, color="grey", lw=0.8)
    ax2.set_xlabel("new features n")
    ax2.set_ylabel("compute cycles / ceil(MULS / LANES)")
    ax2.set_title("Distance from the multiplier bound")
    _grid_and_legend(ax2)
    _save(fig, path)


def multiplications_plot(res: dict, path: Path) -> None:
    rows = sorted((r for r in res["multiplications"] if r["N"] == 13), key=lambda r: r["n"])
    ns = [r["n"] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 5))
    for key, label, style in (("conventional", "conventional J P J'", "s-"),
                              ("paper", "the paper (Fig. 9)", "^-"),
                              ("ours", "ours (docs/design.md §2)", "o-"),
                              ("engine_counter", "our engine's MULS counter", "x--")):
        pts = [(n, r[key]) for n, r in zip(ns, rows, strict=True) if r.get(key) is not None]
        if pts:
            ax.plot(*zip(*pts, strict=True), style, label=label)
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("new features n (N = 13)")
    ax.set_ylabel("multiplications")
    ax.set_title("Multiplications per job")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    _save(fig, path)


def walltime_plot(res: dict, path: Path) -> None:
    wt = res["walltime"]
    Ns = sorted({r["N"] for r in wt["rows"]})
    fig, axes = plt.subplots(1, len(Ns), figsize=(6.5 * len(Ns), 5), squeeze=False)
    labels = {"conventional_augment": "conventional J P J' (numpy)",
              "conventional_augment_1thread": "conventional, 1 BLAS thread",
              "block_augment": "block, bit-exact (numpy)",
              "blas_block_augment": "block, BLAS (numpy @)",
              "blas_block_augment_1thread": "block, BLAS, 1 thread",
              "cosim_round_trip": "co-simulated FPGA round trip"}
    for ax, N in zip(axes[0], Ns, strict=True):
        rows = sorted((r for r in wt["rows"] if r["N"] == N), key=lambda r: r["n"])
        ns = [r["n"] for r in rows]
        for key, label in labels.items():
            med = [r["methods"][key]["median_s"] for r in rows]
            lo = [m - r["methods"][key]["q1_s"] for m, r in zip(med, rows, strict=True)]
            hi = [r["methods"][key]["q3_s"] - m for m, r in zip(med, rows, strict=True)]
            ax.errorbar(ns, med, yerr=[lo, hi], marker="o", capsize=3, label=label)
        for p in hw.load().profiles.values():  # device time of each profile, this run's cycles
            pts = [(n, _find_cycles(res, p.lanes, N, n)) for n in ns]
            pts = [(n, device_time(p, c["total_cycles"], N, n)["device_s"])
                   for n, c in pts if c is not None]
            if pts:
                ax.plot(*zip(*pts, strict=True), "--", marker="D",
                        color=_DEVICE_COLORS.get(p.lanes, "tab:cyan"),
                        label=f"device time, {p.name} ({p.clock_hz / 1e6:.4g} MHz "
                              f"{p.clock_kind}, + link)")
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel(f"new features n (N = {N})")
        ax.set_ylabel("seconds (median; bars: quartiles)")
        ax.set_title(f"Wall time on this machine, N = {N}")
        _grid_and_legend(ax)
    _save(fig, path)


def _find_cycles(res: dict, lanes: int, N: int, n: int) -> dict | None:
    return next((r for r in res["cycles"] if (r["lanes"], r["N"], r["n"]) == (lanes, N, n)),
                None)


def devices_plot(res: dict, path: Path) -> None:
    """n = 64, N = 13 on each hardware profile: engine and host-link time stacked, next to
    the paper's 15.6 ms and this machine's CPU block forms (same run)."""
    rows = [d for d in res.get("devices", []) if "device_s" in d]
    fig, ax = plt.subplots(figsize=(9, 0.6 * max(len(rows), 1) + 2.2))
    names = [f"{d['profile']}\nLANES={d['lanes']}, {d['clock_mhz']:.4g} MHz "
             f"({'P&R' if d['clock_kind'] == hw.PLACE_AND_ROUTE else 'assumed'})" for d in rows]
    y = range(len(rows))
    ax.barh(y, [d["fpga_s"] for d in rows], color="tab:green", label="engine (CYCLES at the "
            "profile's clock)")
    ax.barh(y, [d["link_s"] for d in rows], left=[d["fpga_s"] for d in rows],
            color="tab:olive", label="host link (profile's link model)")
    ax.set_yticks(list(y), names, fontsize=8)
    ax.invert_yaxis()
    ax.axvline(PAPER_64_SECONDS, color="tab:gray", ls="-", label="the paper: 15.6 ms")
    if rows:
        cpu = rows[0]["cpu_s"]
        for key, style, label in ((CPU_BLOCK, "--", "CPU here: block form, BLAS"),
                                  (CPU_BLOCK_EXACT, ":", "CPU here: block form, bit-exact")):
            if key in cpu:
                ax.axvline(cpu[key], color="tab:blue", ls=style, label=f"{label}: "
                           f"{cpu[key] * 1e3:.3g} ms")
        for i, d in enumerate(rows):
            ax.text(d["device_s"], i, f" {d['device_s'] * 1e3:.3g} ms", va="center", fontsize=7)
    ax.set_xscale("log")
    ax.set_xlabel("seconds, 64 features, N = 13 (log)")
    ax.set_title("Device time per hardware profile (fpga_sim/profiles.json), this run's cycles",
                 fontsize=9)
    ax.grid(True, axis="x", which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    _save(fig, path)


def table3_plot(res: dict, path: Path) -> None:
    rows = res["table3"]
    fig, ax = plt.subplots(figsize=(9, 0.42 * len(rows) + 1.2))
    names = [r["design"] for r in rows]
    secs = [r["seconds"] for r in rows]
    colors = ["tab:gray" if r["source"] == "paper" else
              "tab:green" if r["source"] == "ours (profile)" else "tab:blue" for r in rows]
    ax.barh(range(len(rows)), secs, color=colors)
    ax.set_yticks(range(len(rows)), names, fontsize=8)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel("seconds, 64 features, N = 13 (log)")
    ax.set_title("vs the paper's Table 3. Grey: paper; green: our engine on each hardware "
                 "profile\n(its clock and host link); blue: measured on this machine",
                 fontsize=9)
    for i, s in enumerate(secs):
        ax.text(s, i, f" {s * 1e3:.3g} ms", va="center", fontsize=7)
    ax.grid(True, axis="x", which="both", alpha=0.3)
    _save(fig, path)


def all_plots(res: dict, out: Path) -> list[str]:
    made = []
    for name, fn in (("cycles.png", cycles_plot), ("multiplications.png", multiplications_plot),
                     ("walltime.png", walltime_plot), ("table3.png", table3_plot),
                     ("devices.png", devices_plot)):
        fn(res, out / name)
        made.append(name)
    return made

