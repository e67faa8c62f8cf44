"""cocotb test module of bench.engine_simspeed: the cost of an idle simulated cycle.

Run against a built engine model (either harness: the current one with its own clock,
or one clocked by cocotb's C++ clock). Resets the engine, lets it idle for
``$SIMSPEED_IDLE_CYCLES`` cycles with nothing else happening, three times, and writes the
best CPU time per cycle to ``$SIMSPEED_IDLE_OUT`` (JSON). What an idle cycle costs is the
fixed cost of the simulation loop plus the engine's idle evaluation.
"""

from __future__ import annotations

import json
import os
import time

import cocotb
from cocotb.clock import Clock
from cocotb.triggers import Timer

PERIOD_PS = 8000


@cocotb.test()
async def idle(dut):
    cycles = int(os.environ.get("SIMSPEED_IDLE_CYCLES", "200000"))
    try:
        period = int(dut.clk_period_ps.value)  # the harness generates its clock
        own_clock = True
    except AttributeError:
        period, own_clock = PERIOD_PS, False
        Clock(dut.clk, period, unit="ps").start()
    dut.rst.value = 1
    await Timer(8 * period, unit="ps")
    dut.rst.value = 0
    await Timer(8 * period, unit="ps")
    seconds = float("inf")
    for _ in range(3):
        start = time.process_time()
        await Timer(cycles * period, unit="ps")
        seconds = min(seconds, time.process_time() - start)
    with open(os.environ["SIMSPEED_IDLE_OUT"], "w") as out:
        json.dump({"idle_ns": seconds / cycles * 1e9, "own_clock": own_clock}, out)
