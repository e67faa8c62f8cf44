"""cocotb tests for rtl/fp_mul.v and rtl/fp_add.v (started by test_fp_units.py / fp_soak.py).

Configuration comes from the environment set by the runner:
FP_OP (mul|add), FP_FMT (b64|b32), FP_COUNT (random vectors), FP_SEED.

* ``stream_checked``: directed corner cases plus FP_COUNT mixed random vectors, driven
  one per clock by a driver coroutine (with random in_valid bubbles) while a monitor
  coroutine collects y on out_valid. The monitor checks out_valid in every cycle against
  in_valid delayed by exactly the latency from rtl/fp_latency.vh; results are compared
  bit for bit (vectorised) against numpy and SoftFloat.
* ``reset_clears_pipeline``: a synchronous reset in the middle of a stream drops exactly
  the operations in flight and nothing else.
* ``stream_file``: for the tests/rtl/tb_fp_stream.v wrapper (soak runs): only supplies
  the clock and waits for the bench to finish; fp_soak.py compares the result file.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import cocotb
import fp_soak as fs
import numpy as np
from cocotb.clock import Clock
from cocotb.triggers import ReadOnly, RisingEdge, with_timeout

# FP_LATENCY_VH lets a one-off run check a build made with another fp_latency.vh.
LATENCY_VH = Path(os.environ.get("FP_LATENCY_VH",
                                 Path(__file__).resolve().parents[2] / "rtl" / "fp_latency.vh"))


def latency(op: str) -> int:
    name = "FP_MUL_LATENCY" if op == "mul" else "FP_ADD_LATENCY"
    m = re.search(rf"localparam\s+integer\s+{name}\s*=\s*(\d+)\s*;", LATENCY_VH.read_text())
    assert m, f"{name} not found in {LATENCY_VH}"
    return int(m.group(1))


def config():
    op = os.environ.get("FP_OP", "mul")
    fmt = os.environ.get("FP_FMT", "b64")
    count = int(os.environ.get("FP_COUNT", "20000"))
    seed = int(os.environ.get("FP_SEED", "1"))
    return op, fs.FORMATS[fmt], count, seed


async def start_unit(dut):
    """Clock and reset the unit; its op, format, vector count, seed and latency."""
    op, f, count, seed = config()
    Clock(dut.clk, 10, unit="ns").start()
    await reset(dut)
    return op, f, count, seed, latency(op)


async def reset(dut, cycles: int = 3) -> None:
    dut.rst.value = 1
    dut.in_valid.value = 0
    dut.a.value = 0
    dut.b.value = 0
    for _ in range(cycles):
        await RisingEdge(dut.clk)
    dut.rst.value = 0


async def drive(dut, schedule, junk: int) -> None:
    """Write one schedule entry per clock: (vector index or -1, a, b, rst)."""
    for _idx, a, b, rst in schedule:
        dut.rst.value = rst
        if _idx >= 0:
            dut.in_valid.value = 1
            dut.a.value = a
            dut.b.value = b
        else:
            # idle cycle: junk operands must not show up anywhere
            dut.in_valid.value = 0
            dut.a.value = junk
            dut.b.value = junk
        await RisingEdge(dut.clk)
    dut.rst.value = 0
    dut.in_valid.value = 0


async def monitor(dut, expected_valid, results, errors) -> None:
    """Sample m is taken just after clock edge m + 1 (see expected_outputs).

    expected_valid[m] is the vector index that must be on y then, or -1 if out_valid
    must be low.
    """
    for m in range(len(expected_valid)):
        await RisingEdge(dut.clk)
        await ReadOnly()
        want = expected_valid[m]
        got_valid = int(dut.out_valid.value)
        if got_valid != (want >= 0):
            if len(errors) < 10:
                errors.append(f"cycle {m}: out_valid={got_valid}, expected {int(want >= 0)}")
            else:
                errors.append("")
        if got_valid and want >= 0:
            results[want] = int(dut.y.value)


def expected_outputs(schedule, lat: int) -> list[int]:
    """Per output cycle: vector index expected on y, honouring synchronous resets.

    Entry k of the schedule is driven after edge k, sampled at edge k + 1 and is on y
    from edge k + lat on, i.e. in monitor sample k + lat - 1 (out_valid is in_valid
    delayed by exactly lat flip-flops). A reset sampled at edge r + 1 clears the valid of every
    operation sampled at edges r + 2 - lat .. r + 1, i.e. schedule entries r + 1 - lat .. r.
    """
    n = len(schedule) + lat + 2
    killed = set()
    for r, (_i, _a, _b, rst) in enumerate(schedule):
        if rst:
            killed.update(range(r + 1 - lat, r + 1))
    exp = [-1] * n
    for k, (idx, _a, _b, _rst) in enumerate(schedule):
        if idx >= 0 and k not in killed:
            exp[k + lat - 1] = idx
    return exp


def make_schedule(a, b, rng, bubble_prob: float):
    sched = []
    for i, (x, z) in enumerate(zip(a.tolist(), b.tolist(), strict=True)):
        while rng.random() < bubble_prob:
            sched.append((-1, 0, 0, 0))
        sched.append((i, x, z, 0))
    return sched


async def run_schedule(dut, f, schedule, lat, nvec):
    exp = expected_outputs(schedule, lat)
    results = [None] * nvec
    errors: list[str] = []
    junk = (1 << f.width) - 1
    mon = cocotb.start_soon(monitor(dut, exp, results, errors))
    await drive(dut, schedule, junk)
    await mon
    return exp, results, errors


@cocotb.test()
async def stream_checked(dut):
    op, f, count, seed, lat = await start_unit(dut)

    da, db = fs.directed_vectors(f, op)
    ra, rb = fs.random_vectors(f, op, count, seed)
    a = np.concatenate([da, ra])
    b = np.concatenate([db, rb])
    rng = np.random.default_rng(seed + 1000)
    sched = make_schedule(a, b, rng, bubble_prob=0.05)
    dut._log.info("fp_%s %s: %d directed + %d random vectors, %d cycles, latency %d",
                  op, f.name, len(da), len(ra), len(sched), lat)

    _, results, errors = await run_schedule(dut, f, sched, lat, len(a))
    assert not errors, f"{len(errors)} out_valid timing errors, first: {errors[:10]}"
    missing = sum(r is None for r in results)
    assert missing == 0, f"{missing} results never appeared"

    y = np.array(results, dtype=np.uint64).astype(f.utype)
    n_dir = len(da)
    for name, sl in (("directed", slice(0, n_dir)), ("random", slice(n_dir, None))):
        rep = fs.compare(f, op, a[sl], b[sl], y[sl])
        dut._log.info("%s %s", name, rep.line())
        for e in rep.examples:
            dut._log.error("  %s", e)
        assert rep.ok, f"{name}: {rep.line()}"


@cocotb.test()
async def reset_clears_pipeline(dut):
    op, f, _count, seed, lat = await start_unit(dut)

    a, b = fs.random_vectors(f, op, 60, seed + 7)
    # back-to-back stream; reset pulses of one cycle and of two cycles, and a reset
    # while the pipeline is idle
    sched = [(i, x, z, 0) for i, (x, z) in enumerate(zip(a.tolist(), b.tolist(), strict=True))]
    for r in (12, 30, 31):
        idx, x, z, _ = sched[r]
        sched[r] = (idx, x, z, 1)
    sched += [(-1, 0, 0, 0)] * (lat + 2) + [(-1, 0, 0, 1)] + [(-1, 0, 0, 0)] * 3
    exp, results, errors = await run_schedule(dut, f, sched, lat, len(a))
    assert not errors, f"out_valid errors around reset: {errors[:10]}"

    survivors = sorted(i for i in exp if i >= 0)
    dropped = len(a) - len(survivors)
    # a one-cycle pulse drops lat operations, the two-cycle pulse lat + 1
    assert dropped == 2 * lat + 1, f"dropped {dropped}"
    sel = np.array(survivors)
    y = np.array([results[i] for i in survivors], dtype=np.uint64).astype(f.utype)
    rep = fs.compare(f, op, a[sel], b[sel], y)
    assert rep.ok, rep.line()
    dut._log.info("reset test: %d of %d operations dropped by reset, survivors exact",
                  dropped, len(a))


@cocotb.test()
async def stream_file(dut):
    """Clock for tb_fp_stream; the bench reads/writes the files itself."""
    count = int(os.environ["FP_STREAM_COUNT"])
    Clock(dut.clk, 10, unit="ns").start()
    # generous bound: ~1.15 cycles per vector with bubbles, plus reset and drain
    await with_timeout(RisingEdge(dut.done), 20 * (2 * count + 100), "ns")
    await ReadOnly()
    n_in, n_out, lat_err = int(dut.n_in.value), int(dut.n_out.value), int(dut.lat_errors.value)
    dut._log.info("stream: %d in, %d out, %d latency errors", n_in, n_out, lat_err)
    assert lat_err == 0, f"{lat_err} cycles with out_valid != in_valid delayed by latency"
    assert n_in == count and n_out == count, f"in {n_in}, out {n_out}, expected {count}"
