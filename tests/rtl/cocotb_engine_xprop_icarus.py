"""cocotb test of rtl/cov_engine.v under a 4-state simulator (Icarus Verilog), run by
tests/rtl/test_engine_xprop_icarus.py: after reset no output port has an X or Z bit, in
any cycle, while the engine idles and while it runs small jobs driven through the
AXI4-Lite registers and the streams (with input gaps and output back-pressure, special
values, a short input, a SOFT_RESET during the output); the jobs are bit-exact to the
golden model. The one
exception, recorded and reported but not a failure, is the output stream's payload while
its `m_axis_tvalid` is low (XWatch says why).

Verilator is 2-state (its X-propagation tests, cocotb_engine_verif.xprop_jobs, can only
randomise the unknowns); Icarus keeps X and Z, so an output that depends on a register
the reset does not reach, or on an undriven net, shows up here as X.

The job driver (Tb.run_job, bit-exact against fpga_sim.golden.block_augment) and the
special-value job (run_special) are those of cocotb_cov_engine.py and
cocotb_engine_verif.py.

Environment (set by the pytest side, which reads the port list of rtl/cov_engine.v):
  COV_OUTPUTS     comma-separated output ports, all of them are checked
  COV_INPUTS      comma-separated input ports, all driven to 0 at time 0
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
from cocotb_engine_verif import Handshakes, expect_idle, flush_streams, run_special, special_jobs
from cocotbext.axi import AxiStreamFrame

from fpga_sim import engine_format as reg
from fpga_sim.engine_format import CTRL_CLEAR as CLEAR
from fpga_sim.engine_format import CTRL_SOFT_RESET as SOFT_RESET
from fpga_sim.engine_format import CTRL_START as START
from fpga_sim.engine_format import E_SHORT, input_words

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
    armed, and records every sample that is not fully 0/1.

    One exception is recorded apart, not as a failure: an AXI4-Stream master's payload
    (its outputs `m_axis_*` other than `m_axis_tvalid`) while `m_axis_tvalid` is 0, when
    AXI4-Stream makes it a don't-care. The engine's output register slice
    (cov_engine_skid) does not reset its data registers (rtl/README.md: datapath registers
    are not reset), and in the cycle after each reset of the slice (hard reset, job start,
    flush: `s_ready_q` low, `m_ready_i` high) it copies its temporary register into the
    output register; the temporary register is X until the first stalled beat, so each
    such cycle before that stall has an X payload (here cycle 1 and the first job's
    start)."""

    def __init__(self, dut, outputs: list[str]):
        self.clk = dut.clk
        self.ports = {name: getattr(dut, name) for name in outputs}
        self.tvalid = dut.m_axis_tvalid
        self.payload = {n for n in outputs if n.startswith("m_axis_") and n != "m_axis_tvalid"}
        self.armed = False
        self.cycles = 0
        self.bad: dict[str, dict] = {}
        self.payload_x_while_invalid: dict[str, dict] = {}

    async def run(self):
        while True:
            await FallingEdge(self.clk)
            if not self.armed:
                continue
            self.cycles += 1
            invalid = str(self.tvalid.value) == "0"
            for name, h in self.ports.items():
                if _unknown(h):
                    seen = (self.payload_x_while_invalid if invalid and name in self.payload
                            else self.bad)
                    rec = seen.setdefault(name, {"first_cycle": self.cycles, "count": 0,
                                                 "cycles": [], "value": str(h.value)})
                    rec["count"] += 1
                    if len(rec["cycles"]) < 20:
                        rec["cycles"].append(self.cycles)
                    # fail at the first one: the drivers would trip over the X later,
                    # with a less telling message (a value they cannot convert)
                    assert seen is not self.bad, (
                        f"{name} is {h.value} in cycle {self.cycles} after reset")


@cocotb.test()
async def no_x_after_reset(dut):
    outputs, inputs = _names("COV_OUTPUTS"), _names("COV_INPUTS")
    # every input at a known value from time 0, so an X on an output comes from the RTL.
    # rst starts low: cocotbext-axi's endpoints enter reset on an edge of rst (Tb.reset
    # raises it before the first clock edge), not on its level at their construction
    for name in inputs:
        getattr(dut, name).value = 0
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

    # an input error: a short input (5 words missing) ends the job with INPUT_SHORT
    P, dv, dd, padd = make_job(rng, m, n, False)
    words = input_words(P, dv, dd, padd)
    await tb.program(n, P.shape[0], False)
    await tb.wr(reg.CTRL, START)
    await tb.src.send(AxiStreamFrame(words[:-5].astype("<f8").tobytes()))
    await tb.wait_done(1000)
    assert await tb.status() == (0, 1, E_SHORT)
    await tb.wr(reg.CTRL, CLEAR)
    jobs.append({"error": "short input", "words_sent": int(words.size - 5)})

    # SOFT_RESET with the output half sent under back-pressure, then a bit-exact job
    hs = Handshakes(dut)
    P, dv, dd, padd = make_job(rng, m, n, True)
    await tb.program(n, P.shape[0], True)
    await tb.wr(reg.CTRL, START)
    tb.sink.set_pause_generator(pauses(0.7))
    tb.src.send_nowait(AxiStreamFrame(input_words(P, dv, dd, padd).astype("<f8").tobytes()))
    while hs.out < 10:
        await RisingEdge(dut.clk)
    await tb.wr(reg.CTRL, SOFT_RESET)
    flush_streams(tb)
    tb.no_pauses()
    await expect_idle(tb)
    jobs.append({"soft_reset": "during output", "beats_out": hs.out})
    P, dv, dd, padd = make_job(rng, m, n, False)
    got, _ = await tb.run_job(P, dv, dd, padd)
    jobs.append({"m": m, "n": n, "per_feature": False, "words": int(got.size),
                 "after": "soft reset"})
    await ClockCycles(dut.clk, IDLE_AFTER_JOBS)

    summary = {"outputs": outputs, "inputs": inputs, "cycles_checked": watch.cycles,
               "pre_reset_x": pre_reset_x, "x_after_reset": watch.bad,
               "payload_x_while_tvalid_low": watch.payload_x_while_invalid, "jobs": jobs,
               "caps": {k: tb.caps[k] for k in ("lanes", "max_n", "max_state",
                                                "out_words", "in_words")}}
    out = os.environ.get("COV_XPROP_OUT")
    if out:
        with open(out, "w") as f:
            json.dump(summary, f, indent=1)
    assert not watch.bad, f"X/Z on outputs after reset: {watch.bad}"
    assert watch.cycles > IDLE_AFTER_RESET + IDLE_AFTER_JOBS, watch.cycles
