"""cocotb test module of tests/bridge/test_bridge_main_loop.py: every kind of wait the
simulator's main loop must serve, on tests/bridge/clock_probe.v, as a trace.

Each step records (what, simulated time in ps, count, tick) after its trigger fired; the
trace goes to ``$PROBE_OUT`` (JSON). Steps: timers on and between clock edges, edges of a
signal that changes every few cycles while Python sleeps (RisingEdge, FallingEdge,
value_change, First with a timer), writes through VPI that take effect at the next edge,
ReadWrite / ReadOnly / NextTimeStep, and a long sleep.
"""

from __future__ import annotations

import json
import os

import cocotb
from cocotb.triggers import FallingEdge, First, NextTimeStep, ReadOnly, ReadWrite, RisingEdge, Timer
from cocotb.utils import get_sim_time


@cocotb.test()
async def probe(dut):
    period = int(dut.clk_period_ps.value)
    trace = []

    def note(what):
        trace.append([what, int(get_sim_time("ps")), int(dut.count.value), int(dut.tick.value)])

    dut.every.value = 0
    dut.rst.value = 1
    await Timer(4 * period, unit="ps")
    note("reset")
    dut.rst.value = 0
    await Timer(10 * period, unit="ps")
    note("timer 10")
    await Timer(period // 2, unit="ps")
    note("timer half")
    await Timer(period // 2 + 3 * period, unit="ps")
    note("timer 3.5")
    dut.every.value = 37
    for i in range(3):
        await RisingEdge(dut.tick)
        note(f"rise {i}")
    await FallingEdge(dut.tick)
    note("fall")
    dut.every.value = 5
    for i in range(4):
        await dut.tick.value_change
        note(f"change {i}")
    dut.every.value = 200
    fired = await First(RisingEdge(dut.tick), Timer(50 * period, unit="ps"))
    note("first: timer" if isinstance(fired, Timer) else "first: edge")
    fired = await First(dut.tick.value_change, Timer(1000 * period, unit="ps"))
    note("first: timer" if isinstance(fired, Timer) else "first: change")
    await ReadWrite()
    note("readwrite")
    await ReadOnly()
    note("readonly")
    await NextTimeStep()
    note("next time step")
    await Timer(7, unit="ps")
    note("timer 7 ps")
    dut.every.value = 0
    await Timer(100_000 * period, unit="ps")
    note("timer 100000")
    dut.rst.value = 1
    await Timer(period, unit="ps")
    note("reset again")
    with open(os.environ["PROBE_OUT"], "w") as out:
        json.dump({"period": period, "trace": trace}, out)
