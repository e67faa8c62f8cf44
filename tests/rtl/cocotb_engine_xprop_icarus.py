"""cocotb test of rtl/cov_engine.v under a 4-state simulator (Icarus Verilog), run by
tests/rtl/test_engine_xprop_icarus.py: after reset no output port has an X or Z bit, in
any cycle, while the engine idles and while it runs small jobs driven through the
AXI4-Lite registers and the streams; the jobs are bit-exact to the golden model.

Verilator is 2-state (its X-propagation tests, cocotb_engine_verif.xprop_jobs, can only
randomise the unknowns); Icarus keeps X and Z, so an output that depends on a register
the reset does not reach, or on an undriven net, shows up here as X.

The job driver (Tb.run_job, bit-exact against fpga_sim.golden.block_augment) and the
special-value job (run_special) are those of cocotb_cov_engine.py and
cocotb_engine_verif.py.

Environment (set by the pytest side, which reads the port list of rtl/cov_engine.v):
  COV_OUTPUTS     comma-separated output ports, all of them are checked
  COV_INPUTS      comma-separated input ports, all driven to 0 at time 0 (rst to 1)
  COV_XPROP_OUT   a JSON summary goes there (cycles checked, ports, first X seen)
"""

from __future__ import annotations

import json
import os
import random

import cocotb
import numpy as np
from cocotb.triggers import ClockCycles, FallingEdge, RisingEdge, Timer
from cocotb_cov_engine import Tb, make_job
from cocotb_engine_verif import run_special, special_jobs

from fpga_sim import engine_format as reg

IDLE_AFTER_RESET = 200   # cycles the engine sits idle after reset before the first access
IDLE_AFTER_JOBS = 100    # and after the last job


def _names(var: str) -> list[str]:
    return [s for s in os.environ[var].split(",") if s]


def _unknown(handle) -> bool:
    """True if any bit of the signal is not 0 or 1 (X, Z, or another 9-state value)."""
    return bool(set(str(handle.value)) - {"0", "1"})


class XWatch:
    """Samples every output port at each falling clock edge (the values the next rising
    edge takes, settled after the inputs the drivers change after a rising edge) once
    armed, and records every sample that is not fully 0/1."""

    def __init__(self, dut, outputs: list[str]):
        self.clk = dut.clk
        self.ports = {name: getattr(dut, name) for name in outputs}
        self.armed = False
        self.cycles = 0
        self.bad: dict[str, dict] = {}

    async def run(self):
        while True:
            await FallingEdge(self.clk)
            if not self.armed:
                continue
            self.cycles += 1
            for name, h in self.ports.items():
                if _unknown(h):
                    rec = self.bad.setdefault(name, {"first_cycle": self.cycles, "count": 0,
                                                     "value": str(h.value)})
                    rec["count"] += 1


@cocotb.test()
async def no_x_after_reset(dut):
    outputs, inputs = _names("COV_OUTPUTS"), _names("COV_INPUTS")
    # every input at a known value from time 0, so an X on an output comes from the RTL
    for name in inputs:
        getattr(dut, name).value = 1 if name == "rst" else 0
    await Timer(1, unit="ns")
    pre_reset_x = sorted(name for name in outputs if _unknown(getattr(dut, name)))
    watch = XWatch(dut, outputs)
    cocotb.start_soon(watch.run())
    tb = Tb(dut)    # starts the clock, the AXI4-Lite master and the stream endpoints

    async def arm_at_release():
        await FallingEdge(dut.rst)
        await RisingEdge(dut.clk)   # the first edge with reset low
        watch.armed = True

    cocotb.start_soon(arm_at_release())
    await tb.reset()                # 5 cycles of reset, then the capability registers
    await ClockCycles(dut.clk, IDLE_AFTER_RESET)
    assert await tb.rd(reg.STATUS) == 0 and await tb.rd(reg.MAGIC) == reg.ENGINE_MAGIC
    for r in (reg.IN_COUNT, reg.OUT_COUNT, reg.CYCLES_LO, reg.COMPUTE_LO, reg.MULS_LO):
        assert await tb.rd(r) == 0, hex(r)

    rng = np.random.default_rng(53)
    prng = random.Random(59)

    def pauses(p):
        while True:
            yield prng.random() < p

    jobs = []
    n = tb.caps["max_n"]
    # the largest job the build takes: m = 0 (N = 13) at the smallest MAX_STATE
    m = (tb.caps["max_state"] - 13) // 6
    for per_feature, p_in, p_out in ((False, 0.0, 0.0), (True, 0.3, 0.5)):
        tb.src.set_pause_generator(pauses(p_in))
        tb.sink.set_pause_generator(pauses(p_out))
        P, dv, dd, padd = make_job(rng, m, n, per_feature)
        got, cnt = await tb.run_job(P, dv, dd, padd)     # bit-exact or it raises
        jobs.append({"m": m, "n": n, "per_feature": per_feature, "words": int(got.size),
                     "cycles": cnt["cycles"], "in_pause": p_in, "out_pause": p_out})
    tb.no_pauses()
    label, P, dv, dd, padd = special_jobs(rng, m, n)[-1]   # a mix of NaN / inf / subnormals
    got, _, _ = await run_special(tb, label, P, dv, dd, padd)
    jobs.append({"special": label, "words": int(got.size)})
    await ClockCycles(dut.clk, IDLE_AFTER_JOBS)

    summary = {"outputs": outputs, "inputs": inputs, "cycles_checked": watch.cycles,
               "pre_reset_x": pre_reset_x, "x_after_reset": watch.bad, "jobs": jobs,
               "caps": {k: tb.caps[k] for k in ("lanes", "max_n", "max_state",
                                                "out_words", "in_words")}}
    out = os.environ.get("COV_XPROP_OUT")
    if out:
        with open(out, "w") as f:
            json.dump(summary, f, indent=1)
    assert not watch.bad, f"X/Z on outputs after reset: {watch.bad}"
    assert watch.cycles > IDLE_AFTER_RESET + IDLE_AFTER_JOBS, watch.cycles
