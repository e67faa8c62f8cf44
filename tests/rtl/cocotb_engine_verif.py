"""cocotb tests of rtl/cov_engine.v for verification depth (run by
tests/rtl/test_engine_verif.py): AXI4-Lite timing variety, resets in the middle of a
job, IEEE special values through the datapath, and the job set the X-propagation
builds run under several seeds.

The job driver, the data generators and the register map are those of
cocotb_cov_engine.py (Tb, make_job, reg.*); only the raw AXI4-Lite driver (AW and W
with their own delays, response stalls) is new here, because cocotbext-axi's master
always presents AW and W together.

Environment:
  COV_DIGEST_OUT  xprop_jobs writes the sha256 of every result word of its jobs there
"""

from __future__ import annotations

import hashlib
import os
import random

import cocotb
import numpy as np
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, FallingEdge, RisingEdge
from cocotb_cov_engine import Tb, make_job
from cocotbext.axi import AxiStreamFrame

from fpga_sim import engine_format as reg
from fpga_sim.engine_format import ALL_COLS, E_OK, input_words
from fpga_sim.engine_format import CTRL_SOFT_RESET as SOFT_RESET
from fpga_sim.engine_format import CTRL_START as START
from fpga_sim.engine_format import output_words as expected_words
from fpga_sim.golden import block_augment

CANONICAL_NAN = 0x7FF8000000000000
MIN_NORMAL = 2.2250738585072014e-308


# ---------------------------------------------------------------------------
# AXI4-Lite: a raw driver with independent AW / W timing and response stalls
# ---------------------------------------------------------------------------
class RawAxil:
    """Drives s_axil_* directly. Every handshake is counted by a monitor that also
    checks, every cycle, that a valid response holds (with its data) until ready and
    that no response comes without an accepted request. Signals are driven after a
    rising edge and sampled at the falling edge (settled: what the next rising edge
    takes)."""

    def __init__(self, dut):
        self.dut = dut
        self.clk = dut.clk
        for name in ("awvalid", "wvalid", "arvalid", "bready", "rready"):
            getattr(dut, f"s_axil_{name}").value = 0
        dut.s_axil_awaddr.value = 0
        dut.s_axil_araddr.value = 0
        dut.s_axil_wdata.value = 0
        dut.s_axil_wstrb.value = 0xF
        dut.s_axil_awprot.value = 0
        dut.s_axil_arprot.value = 0
        self.n = {"aw": 0, "w": 0, "b": 0, "ar": 0, "r": 0}
        self.errors: list[str] = []
        cocotb.start_soon(self._monitor())

    async def _monitor(self):
        d = self.dut
        prev_b = prev_r = None
        while True:
            await FallingEdge(self.clk)
            if int(d.rst.value):
                prev_b = prev_r = None
                continue
            v = {k: int(getattr(d, f"s_axil_{k}").value) for k in (
                "awvalid", "awready", "wvalid", "wready", "bvalid", "bready", "arvalid",
                "arready", "rvalid", "rready", "rdata", "bresp", "rresp")}
            if prev_b is not None and prev_b["bvalid"] and not prev_b["bready"] and not v["bvalid"]:
                self.errors.append("bvalid dropped before bready")
            if prev_r is not None and prev_r["rvalid"] and not prev_r["rready"] and (
                    not v["rvalid"] or v["rdata"] != prev_r["rdata"]):
                self.errors.append("rvalid / rdata changed before rready")
            # outstanding requests before this edge's handshakes
            if v["bvalid"] and min(self.n["aw"], self.n["w"]) <= self.n["b"]:
                self.errors.append("B response without an outstanding write")
            if v["rvalid"] and self.n["ar"] <= self.n["r"]:
                self.errors.append("R response without an outstanding read")
            if v["bvalid"] and v["bresp"] != 0 or v["rvalid"] and v["rresp"] != 0:
                self.errors.append("response not OKAY")
            self.n["aw"] += v["awvalid"] and v["awready"]
            self.n["w"] += v["wvalid"] and v["wready"]
            self.n["b"] += v["bvalid"] and v["bready"]
            self.n["ar"] += v["arvalid"] and v["arready"]
            self.n["r"] += v["rvalid"] and v["rready"]
            prev_b, prev_r = v, v

    async def _channel(self, valid, ready, payload: dict, delay: int):
        """Present one beat after `delay` cycles and hold it until ready (AXI rule)."""
        if delay:
            await ClockCycles(self.clk, delay)
        for sig, value in payload.items():
            sig.value = value
        valid.value = 1
        while True:
            await FallingEdge(self.clk)
            taken = int(ready.value)
            await RisingEdge(self.clk)
            if taken:
                break
        valid.value = 0

    async def _response(self, valid, ready, stall: int):
        """Wait for a response valid, hold ready low `stall` cycles, then take it."""
        ready.value = 0
        while True:
            await FallingEdge(self.clk)
            if int(valid.value):
                break
        for _ in range(stall):
            await RisingEdge(self.clk)
            await FallingEdge(self.clk)
            assert int(valid.value), "response valid dropped while ready was low"
        await RisingEdge(self.clk)
        ready.value = 1
        await FallingEdge(self.clk)
        data = int(self.dut.s_axil_rdata.value)
        await RisingEdge(self.clk)
        ready.value = 0
        return data

    async def write(self, addr: int, data: int, aw_delay: int = 0, w_delay: int = 0,
                    b_stall: int = 0) -> None:
        d = self.dut
        aw = cocotb.start_soon(self._channel(d.s_axil_awvalid, d.s_axil_awready,
                                             {d.s_axil_awaddr: addr}, aw_delay))
        w = cocotb.start_soon(self._channel(d.s_axil_wvalid, d.s_axil_wready,
                                            {d.s_axil_wdata: data}, w_delay))
        b = cocotb.start_soon(self._response(d.s_axil_bvalid, d.s_axil_bready, b_stall))
        await aw
        await w
        await b

    async def read(self, addr: int, ar_delay: int = 0, r_stall: int = 0) -> int:
        d = self.dut
        ar = cocotb.start_soon(self._channel(d.s_axil_arvalid, d.s_axil_arready,
                                             {d.s_axil_araddr: addr}, ar_delay))
        r = cocotb.start_soon(self._response(d.s_axil_rvalid, d.s_axil_rready, r_stall))
        await ar
        return await r


@cocotb.test()
async def axil_timing(dut):
    """AW before W, W before AW, both together, bready / rready stalls, back-to-back
    and concurrent read + write: right data, one response per request."""
    Clock(dut.clk, 10, unit="ns").start()
    for name in ("s_axis_tvalid", "s_axis_tlast", "m_axis_tready"):
        getattr(dut, name).value = 0
    ax = RawAxil(dut)
    dut.rst.value = 1
    await ClockCycles(dut.clk, 5)
    dut.rst.value = 0
    await ClockCycles(dut.clk, 2)
    rng = random.Random(17)
    # DV_COLS keeps bits[12:0] (the columns) and bit 15 (PACKED), rtl/README.md
    rw = {reg.N_FEAT: 0xFFFF, reg.N_STATE: 0xFFFF, reg.PADD_MODE: 0x1,
          reg.DV_COLS: 0x1FFF | reg.DV_PACKED}
    shadow = {reg.N_FEAT: 0, reg.N_STATE: 13, reg.PADD_MODE: 0, reg.DV_COLS: ALL_COLS}
    writes = reads = 0
    # (aw_delay, w_delay, b_stall, r_stall): the orders and skews named in the docstring
    timings = [(0, 0, 0, 0), (3, 0, 0, 0), (0, 3, 0, 0), (1, 1, 0, 0), (0, 7, 4, 0),
               (7, 0, 0, 5), (2, 2, 9, 9), (0, 1, 1, 1), (1, 0, 1, 1)]
    timings += [(rng.randint(0, 6), rng.randint(0, 6), rng.randint(0, 6), rng.randint(0, 6))
                for _ in range(40)]
    for aw_d, w_d, b_s, r_s in timings:
        addr = rng.choice(list(rw))
        value = rng.getrandbits(32)
        await ax.write(addr + rng.randint(0, 3), value, aw_d, w_d, b_s)   # low bits ignored
        shadow[addr] = value & rw[addr]
        writes += 1
        got = await ax.read(addr, rng.randint(0, 3), r_s)
        reads += 1
        assert got == shadow[addr], (hex(addr), hex(got), hex(shadow[addr]), (aw_d, w_d))
    # back-to-back: the next request the cycle after the previous response
    for addr in list(rw) * 3:
        value = rng.getrandbits(32)
        await ax.write(addr, value)
        shadow[addr] = value & rw[addr]
        writes += 1
    for addr in list(rw) * 3:
        assert await ax.read(addr) == shadow[addr]
        reads += 1
    # a read and a write at the same time, with skews, and constant registers
    for i in range(12):
        addr = list(rw)[i % 4]
        value = rng.getrandbits(32)
        wr = cocotb.start_soon(ax.write(addr, value, i % 3, (i + 1) % 3, i % 4))
        got = await ax.read(reg.MAGIC, i % 2, i % 3)
        await wr
        shadow[addr] = value & rw[addr]
        writes += 1
        reads += 1
        assert got == reg.ENGINE_MAGIC
    for addr in rw:
        assert await ax.read(addr) == shadow[addr]
        reads += 1
    assert await ax.read(0xFFC) == 0          # unmapped reads 0
    assert await ax.read(0x0A8) == 0          # the first word after the map reads 0
    assert await ax.read(reg.CTRL) == 0       # CTRL reads 0
    # engine 2.0 constants, read with a stalled R channel
    assert await ax.read(reg.VERSION, 1, 2) == reg.ENGINE_VERSION
    in_words = await ax.read(reg.IN_WORDS, 2, 1)
    assert in_words == len(dut.s_axis_tdata) // 64, (in_words, len(dut.s_axis_tdata))
    reads += 5
    await ClockCycles(dut.clk, 3)
    assert not ax.errors, ax.errors[:5]
    assert ax.n == {"aw": writes, "w": writes, "b": writes, "ar": reads, "r": reads}, ax.n
    dut._log.info("AXI4-Lite: %d writes, %d reads, %d timing patterns", writes, reads,
                  len(timings))


# ---------------------------------------------------------------------------
# reset in the middle of a job
# ---------------------------------------------------------------------------
class Handshakes:
    """Counts s_axis / m_axis handshakes (cycle monitor)."""

    def __init__(self, dut):
        self.dut = dut
        self.inp = self.out = 0
        cocotb.start_soon(self._run())

    async def _run(self):
        d = self.dut
        while True:
            await FallingEdge(d.clk)   # settled: the handshakes of the next rising edge
            self.inp += int(d.s_axis_tvalid.value) and int(d.s_axis_tready.value)
            self.out += int(d.m_axis_tvalid.value) and int(d.m_axis_tready.value)


def flush_streams(tb):
    """The host resets its own stream drivers after SOFT_RESET (rtl/README.md): the
    source's frame in flight and the sink's partial frame are dropped."""
    for ep in (tb.src, tb.sink):
        ep._handle_reset(True)
        ep.clear()
        ep._handle_reset(False)


async def expect_idle(tb):
    d = tb.dut
    await ClockCycles(d.clk, 2)
    assert await tb.rd(reg.STATUS) == 0, hex(await tb.rd(reg.STATUS))
    assert int(d.s_axis_tready.value) == 0 and int(d.m_axis_tvalid.value) == 0
    assert int(d.busy.value) == 0 and int(d.irq.value) == 0
    for r in (reg.IN_COUNT, reg.OUT_COUNT, reg.CYCLES_LO):
        assert await tb.rd(r) == 0, hex(r)


@cocotb.test()
async def reset_mid_job(dut):
    """SOFT_RESET and the hard reset during input, during compute and during output
    (tready mostly low): the engine is idle after it and the next job is bit-exact.

    Engine 2.0 computes during the input but holds its output until the input has
    ended cleanly, so the reset points are: "input" = half of the words in (L groups may
    be computing; no output beat may have left, m_axis_tvalid low); "compute" = the
    input has ended, compute still runs (STATUS.PHASE 2..5) and the sink holds
    m_axis_tready low, so no output beat has been taken (a beat may be waiting in the
    skid buffer); "output" = three beats taken, tready mostly low."""
    tb = Tb(dut)
    await tb.reset()
    hs = Handshakes(dut)
    rng = np.random.default_rng(23)
    prng = random.Random(29)

    def stalls():
        while True:
            yield prng.random() < 0.85

    m, n = (1, 3) if tb.caps["lanes"] == 1 else (2, 5)
    for point in ("input", "compute", "output"):
        for kind in ("soft", "hard"):
            P, dv, dd, padd = make_job(rng, m, n, kind == "hard")
            words = input_words(P, dv, dd, padd)
            await tb.program(n, P.shape[0], np.ndim(padd) == 3)
            await tb.wr(reg.CTRL, START)
            if point == "output":
                tb.sink.set_pause_generator(stalls())
            elif point == "compute":
                tb.sink.pause = True    # output held: the reset comes before any beat
            in0, out0 = hs.inp, hs.out
            tb.src.send_nowait(AxiStreamFrame(words.astype("<f8").tobytes()))
            if point == "input":
                while hs.inp - in0 < words.size // 2:
                    await RisingEdge(dut.clk)
                phase = (await tb.rd(reg.STATUS) >> 16) & 0xF
                assert phase == 1, phase
                # the output is held until the input has ended (rtl/README.md)
                assert hs.out == out0 and int(dut.m_axis_tvalid.value) == 0, hs.out - out0
            elif point == "compute":
                await tb.src.wait()
                await ClockCycles(dut.clk, 30)
                phase = (await tb.rd(reg.STATUS) >> 16) & 0xF
                assert 2 <= phase <= 5 and hs.out == out0, (phase, hs.out - out0)
            else:
                while hs.out - out0 < 3:
                    await RisingEdge(dut.clk)
                assert int(dut.m_axis_tvalid.value) == 1 and (await tb.status())[0] == 1
            at = (hs.inp - in0, hs.out - out0)
            comp = await tb.rd(reg.COMPUTE_LO)     # compute cycles so far (overlap shown)
            if point == "compute":
                assert comp > 0, comp
            if kind == "soft":
                await tb.wr(reg.CTRL, SOFT_RESET)
                flush_streams(tb)
                tb.no_pauses()
                await expect_idle(tb)
            else:
                tb.no_pauses()
                await tb.reset()        # the drivers reset with rst
                await expect_idle(tb)
            dut._log.info("%s reset during %s (after %d words in, %d beats out, COMPUTE %d): "
                          "idle", kind, point, *at, comp)
            P, dv, dd, padd = make_job(rng, m, n, False)
            await tb.run_job(P, dv, dd, padd)
            assert tb.sink.empty()


# ---------------------------------------------------------------------------
# IEEE special values
# ---------------------------------------------------------------------------
def bits(x: int) -> float:
    return np.array([x], dtype="<u8").view("<f8")[0]


SPECIALS = {
    "qNaN": bits(CANONICAL_NAN),
    "-NaN payload": bits(0xFFF8000000000123),
    "sNaN": bits(0x7FF0000000000001),
    "+inf": np.inf,
    "-inf": -np.inf,
    "+0": 0.0,
    "-0": -0.0,
    "min subnormal": bits(1),
    "-max subnormal": -bits(0x000FFFFFFFFFFFFF),
    "min normal": bits(0x0010000000000000),
    "huge": 1.0e308,
    "-huge": -1.5e300,
    "tiny": 1.0e-300,
}


def plant(rng, arr: np.ndarray, names: list[str], count: int) -> list[str]:
    """Write `count` special values (drawn from names) at random positions of arr."""
    flat = arr.reshape(-1)
    used = []
    for _ in range(count):
        name = names[rng.integers(len(names))]
        flat[rng.integers(flat.size)] = SPECIALS[name]
        used.append(name)
    return used


def special_jobs(rng, m: int, n: int):
    """(label, P, dv, dd, padd): each special value class in each operand, then mixes."""
    names = list(SPECIALS)
    jobs = []
    for target in ("P", "dv", "dd", "Padd"):
        for name in names:
            P, dv, dd, padd = make_job(rng, m, n, True)
            arr = {"P": P[:13], "dv": dv, "dd": dd, "Padd": padd}[target]
            flat = arr.reshape(-1)
            flat[rng.integers(flat.size)] = SPECIALS[name]
            jobs.append((f"{name} in {target}", P, dv, dd, padd))
    # overflow to inf in products (and inf - inf = NaN in the chains)
    P, dv, dd, padd = make_job(rng, m, n, True)
    P[:13] *= 1e200
    dv *= 1e200
    dd *= 1e250
    padd *= 1e100
    jobs.append(("products overflow to inf", P, dv, dd, padd))
    # underflow into subnormals and to zero
    P, dv, dd, padd = make_job(rng, m, n, False)
    P[:13] *= 1e-300
    dv *= 1e-10
    dd *= 1e-160
    padd = padd * 1e-5
    jobs.append(("products in the subnormal range", P, dv, dd, padd))
    for k in range(3):
        P, dv, dd, padd = make_job(rng, m, n, k % 2 == 0)
        used = []
        for arr in (P[:13], dv, dd, padd):
            used += plant(rng, arr, names, 3)
        jobs.append((f"mix {k}: " + ", ".join(sorted(set(used))), P, dv, dd, padd))
    return jobs


def compare(got: np.ndarray, exp: np.ndarray) -> tuple[np.ndarray, int, int]:
    """Indices that differ (NaN = the canonical NaN), RTL NaNs, non-canonical golden NaNs."""
    exp_nan = (exp & 0x7FF0000000000000 == 0x7FF0000000000000) & (exp & 0xFFFFFFFFFFFFF != 0)
    want = np.where(exp_nan, np.uint64(CANONICAL_NAN), exp)
    bad = np.flatnonzero(got != want)
    return bad, int(np.count_nonzero(got == CANONICAL_NAN)), int(
        np.count_nonzero(exp_nan & (exp != CANONICAL_NAN)))


async def run_special(tb, label, P, dv, dd, padd):
    n, N = dv.shape[0], P.shape[0]
    got, _ = await tb.run_job(P, dv, dd, padd, check=False, dv_cols=ALL_COLS)
    with np.errstate(all="ignore"):
        ref = block_augment(P, dv, dd, padd)
    exp = expected_words(ref, N, n).view("<u8")
    assert got.size == exp.size
    bad, rtl_nan, golden_odd = compare(got, exp)
    assert bad.size == 0, (f"{label}: {bad.size} of {exp.size} words differ, first at "
                           f"{bad[:4]}: got {[hex(g) for g in got[bad[:4]]]} "
                           f"want {[hex(e) for e in exp[bad[:4]]]}")
    return got, rtl_nan, golden_odd


@cocotb.test()
async def ieee_specials(dut):
    """NaN (quiet, signalling, negative with payload), +-inf, +-0, subnormals, huge and
    tiny values in P, dv, dd and Padd, overflow of products to inf and underflow into
    subnormals: every word bit-exact to the golden model, NaN as the canonical NaN
    (DV_COLS = 0x1FFF: skipping columns is only exact for finite inputs)."""
    tb = Tb(dut)
    await tb.reset()
    rng = np.random.default_rng(31)
    m, n = (0, 2) if tb.caps["lanes"] == 1 else (1, 2)
    totals = {"jobs": 0, "words": 0, "rtl_nan": 0, "golden_noncanonical_nan": 0,
              "inf": 0, "subnormal": 0, "neg_zero": 0}
    for label, P, dv, dd, padd in special_jobs(rng, m, n):
        got, rtl_nan, odd = await run_special(tb, label, P, dv, dd, padd)
        f = got.view("<f8")
        totals["jobs"] += 1
        totals["words"] += got.size
        totals["rtl_nan"] += rtl_nan
        totals["golden_noncanonical_nan"] += odd
        totals["inf"] += int(np.count_nonzero(np.isinf(f)))
        totals["subnormal"] += int(np.count_nonzero((f != 0) & (np.abs(f) < MIN_NORMAL)))
        totals["neg_zero"] += int(np.count_nonzero(got == 0x8000000000000000))
    assert (await tb.status())[2] == E_OK
    dut._log.info("IEEE specials: %s", totals)
    # the classes must really have reached the outputs (no vacuous pass). -0.0 is never
    # an output: every chain starts from +0.0 and +0 + -0 = +0 (golden alike)
    assert all(totals[k] for k in ("rtl_nan", "inf", "subnormal")), totals
    assert totals["neg_zero"] == 0, totals


# ---------------------------------------------------------------------------
# the X-propagation build's job set
# ---------------------------------------------------------------------------
@cocotb.test()
async def xprop_jobs(dut):
    """Registers after reset, bit-exact jobs (with back-pressure) and a special-value
    job; the digest of every result word goes to COV_DIGEST_OUT, so runs under
    different +verilator+seed+ values can be compared. Its second line is m_axis_tdata
    before the first reset (an unreset register: it differs between seeds when the
    random initial values are in effect)."""
    pre_reset = int(dut.m_axis_tdata.value)
    tb = Tb(dut)
    await tb.reset()
    assert await tb.rd(reg.STATUS) == 0 and await tb.rd(reg.MAGIC) == reg.ENGINE_MAGIC
    for r in (reg.IN_COUNT, reg.OUT_COUNT, reg.CYCLES_LO, reg.COMPUTE_LO, reg.MULS_LO):
        assert await tb.rd(r) == 0, hex(r)
    d = dut
    assert int(d.m_axis_tvalid.value) == 0 and int(d.s_axis_tready.value) == 0
    assert int(d.irq.value) == 0 and int(d.busy.value) == 0
    h = hashlib.sha256()
    rng = np.random.default_rng(41)
    prng = random.Random(43)

    def pauses(p):
        while True:
            yield prng.random() < p

    for m, n, pf, pout in ((0, 1, False, 0.0), (1, 3, True, 0.5), (2, 4, False, 0.2)):
        if n > tb.caps["max_n"] or 13 + 6 * m > tb.caps["max_state"]:
            continue
        tb.sink.set_pause_generator(pauses(pout))
        P, dv, dd, padd = make_job(rng, m, n, pf)
        got, _ = await tb.run_job(P, dv, dd, padd)
        h.update(got.tobytes())
    tb.no_pauses()
    for label, P, dv, dd, padd in special_jobs(rng, 0, 1)[-3:]:
        got, _, _ = await run_special(tb, label, P, dv, dd, padd)
        h.update(got.tobytes())
    out = os.environ.get("COV_DIGEST_OUT")
    if out:
        with open(out, "w") as f:
            f.write(f"{h.hexdigest()}\n{pre_reset:x}\n")
