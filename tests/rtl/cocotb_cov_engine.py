"""cocotb tests of rtl/cov_engine.v (run by tests/rtl/test_cov_engine.py).

Drives the engine through cocotbext-axi (AxiLiteMaster, AxiStreamSource,
AxiStreamSink) and checks every result word bit for bit against
``fpga_sim.golden.block_augment``, the counters against the formulas of
rtl/README.md, and the error paths.

Environment:
  COV_JOBS   jobs for ``jobs_bit_exact``: "m:n:mode,..." (mode s = shared Padd,
             f = per feature, z = skip Civera's zero dv columns, p = and leave them out
             of the stream, DV_PACKED), default a CI set
  COV_SEED   random seed (default 1)
"""

from __future__ import annotations

import logging
import os
import random

import cocotb
import numpy as np
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, RisingEdge, SimTimeoutError, with_timeout
from cocotbext.axi import (
    AxiLiteBus,
    AxiLiteMaster,
    AxiStreamBus,
    AxiStreamFrame,
    AxiStreamSink,
    AxiStreamSource,
)

# register map (reg.*), error codes, stream layouts, counter formulas and the cycle
# model: the engine format module is their one source (the RTL is checked against it)
from fpga_sim import engine_format as reg
from fpga_sim.counts import our_multiplications
from fpga_sim.engine_format import (
    ACC_LOOP_EXTRA,
    ALL_COLS,
    CIVERA_COLS,
    E_BUSY,
    E_COLS,
    E_COLS_NZ,
    E_LONG,
    E_N_RANGE,
    E_N_ZERO,
    E_OK,
    E_SHORT,
    E_STATE,
    compute_model,
    geometry,
    in_words,
    input_words,
)
from fpga_sim.engine_format import CTRL_CLEAR as CLEAR
from fpga_sim.engine_format import CTRL_SOFT_RESET as SOFT_RESET
from fpga_sim.engine_format import CTRL_START as START
from fpga_sim.engine_format import multiplications_issued as muls_issued
from fpga_sim.engine_format import out_words as expect_out
from fpga_sim.engine_format import output_words as expected_words
from fpga_sim.golden import block_augment

# ... "1": one dv column (DV_COLS 0x1, K = 1: the tile generator binds the group starts;
# a feature whose dv is all zero gets it from the Coprocessor)
DEFAULT_JOBS = ("0:1:s,1:2:f,5:3:s,0:7:f,1:16:s,5:16:f,5:7:s,0:2:s,1:7:sz,5:3:fz,1:7:szp,"
                "5:3:fzp,0:1:s1p,1:3:f1,5:2:s1p")


# ---------------------------------------------------------------------------
# job data, stream formats and models (shared with test_cov_engine / bench)
# ---------------------------------------------------------------------------
def spd_prior(rng: np.random.Generator, state_dim: int) -> np.ndarray:
    a = rng.standard_normal((state_dim, state_dim))
    p = a @ a.T / state_dim + 0.1 * np.eye(state_dim)
    return (p + p.T) / 2


def make_job(rng: np.random.Generator, m: int, n: int, per_feature: bool):
    """A random SPD prior with m features and n new features (Civera zero columns)."""
    N = 13 + 6 * m
    P = spd_prior(rng, N)
    dv = rng.standard_normal((n, 6, 13))
    dv[:, :, 7:] = 0.0
    dd = rng.standard_normal((n, 6, 3))
    if per_feature:
        padd = np.stack([np.diag(rng.uniform(0.5, 2.0, 3)) for _ in range(n)])
        padd[:, 0, 1] = padd[:, 1, 0] = rng.uniform(-0.1, 0.1, n)
    else:
        padd = np.diag([1.5, 1.5, 0.7])
    return P, dv, dd, padd


def assemble(w: np.ndarray, P: np.ndarray, n: int) -> np.ndarray:
    """The reassembly recipe of rtl/README.md, verbatim."""
    N = P.shape[0]
    out = np.zeros((N + 6 * n, N + 6 * n))
    L = w[:6 * n * N].reshape(n, N, 6).transpose(0, 2, 1).reshape(6 * n, N)
    out[:N, :N] = P
    out[N:, :N] = L
    out[:N, N:] = L.T
    pos = 6 * n * N
    for k in range(n):
        for j in range(k + 1):
            blk = np.zeros((6, 6))
            if j < k:
                blk[:, :] = w[pos:pos + 36].reshape(6, 6).T
                pos += 36
            else:
                for l in range(6):  # noqa: E741
                    blk[l:, l] = blk[l, l:] = w[pos:pos + 6 - l]
                    pos += 6 - l
            r, s = N + 6 * k, N + 6 * j
            out[r:r + 6, s:s + 6] = blk
            out[s:s + 6, r:r + 6] = blk.T
    return out


def expect_in(N: int, n: int, per_feature: bool) -> int:
    return in_words(N, n, int(per_feature))


def muls_design(N: int, n: int) -> int:
    return our_multiplications(n, N)


# ---------------------------------------------------------------------------
# testbench
# ---------------------------------------------------------------------------
class Tb:
    def __init__(self, dut):
        self.dut = dut
        Clock(dut.clk, 10, unit="ns").start()
        self.axil = AxiLiteMaster(AxiLiteBus.from_prefix(dut, "s_axil"), dut.clk, dut.rst)
        self.src = AxiStreamSource(AxiStreamBus.from_prefix(dut, "s_axis"), dut.clk, dut.rst)
        self.sink = AxiStreamSink(AxiStreamBus.from_prefix(dut, "m_axis"), dut.clk, dut.rst)
        self.caps = {}
        for log in (self.axil.write_if.log, self.axil.read_if.log, self.src.log, self.sink.log):
            log.setLevel(logging.WARNING)

    def no_pauses(self):
        # clear_pause_generator() leaves .pause at its last value
        for ep in (self.src, self.sink):
            ep.clear_pause_generator()
            ep.pause = False

    async def reset(self):
        self.dut.rst.value = 1
        await ClockCycles(self.dut.clk, 5)
        self.dut.rst.value = 0
        await ClockCycles(self.dut.clk, 2)
        for name, addr in (("lanes", reg.LANES), ("max_n", reg.MAX_N),
                           ("max_state", reg.MAX_STATE), ("out_words", reg.OUT_WORDS),
                           ("lat", reg.FP_LATENCY), ("geo", reg.GEOMETRY),
                           ("in_words", reg.IN_WORDS)):
            self.caps[name] = await self.rd(addr)
        self.lm = self.caps["lat"] & 0xFF
        self.la = (self.caps["lat"] >> 8) & 0xFF
        self.g = (self.caps["geo"] >> 16) & 0xFF
        self.opd = (self.caps["geo"] >> 24) & 0xFF

    def model(self, n: int, N: int, k: int, per_feature: bool, packed: bool = False) -> dict:
        """compute_model for this build, input arriving without gaps (IN_WORDS a beat)."""
        return compute_model(n, N, self.caps["lanes"], self.lm, self.la, k, self.opd, self.g,
                             in_words=self.caps["in_words"], padd_mode=int(per_feature),
                             packed=packed)

    async def rd(self, addr: int) -> int:
        return await self.axil.read_dword(addr)

    async def wr(self, addr: int, value: int) -> None:
        await self.axil.write_dword(addr, value)

    async def rd64(self, addr: int) -> int:
        lo = await self.rd(addr)
        hi = await self.rd(addr + 4)
        return (hi << 32) | lo

    async def status(self) -> tuple[int, int, int]:
        s = await self.rd(reg.STATUS)
        return s & 1, (s >> 1) & 1, (s >> 8) & 0xFF

    async def program(self, n: int, N: int, per_feature: bool, dv_cols: int = ALL_COLS):
        await self.wr(reg.N_FEAT, n)
        await self.wr(reg.N_STATE, N)
        await self.wr(reg.PADD_MODE, int(per_feature))
        await self.wr(reg.DV_COLS, dv_cols)
        # EXPECT_IN / EXPECT_OUT follow a configuration write after 4 cycles (rtl/README.md)
        await ClockCycles(self.dut.clk, 4)

    async def wait_done(self, timeout_us: float = 100_000) -> None:
        await self.src.wait()
        if not int(self.dut.irq.value):
            await with_timeout(RisingEdge(self.dut.irq), timeout_us, "us")

    async def run_job(self, P, dv, dd, padd, *, words=None, check=True, busy_start=False,
                      timeout_us: float = 100_000, dv_cols: int = ALL_COLS):
        """Program, start, stream, collect; returns (result words, counters)."""
        n, N = dv.shape[0], P.shape[0]
        per_feature = np.asarray(padd).ndim == 3
        await self.program(n, N, per_feature, dv_cols)
        packed = dv_cols & reg.DV_PACKED
        cols = dv_cols & ALL_COLS
        assert await self.rd(reg.DV_COLS) == dv_cols
        assert await self.rd(reg.EXPECT_IN) == in_words(N, n, int(per_feature),
                                                        cols if packed else None)
        assert await self.rd(reg.EXPECT_OUT) == expect_out(N, n)
        await self.wr(reg.CTRL, START)
        busy, done, err = await self.status()
        assert (busy, done, err) == (1, 0, E_OK), (busy, done, err)
        if words is None:
            words = input_words(P, dv, dd, padd, cols if packed else None)
        await self.src.send(AxiStreamFrame(words.astype("<f8").tobytes()))
        if busy_start:
            await self.wr(reg.CTRL, START)
            _, _, err = await self.status()
            assert err == E_BUSY, err
        try:
            frame = await with_timeout(self.sink.recv(), timeout_us, "us")
        except SimTimeoutError:
            info = {"status": hex(await self.rd(reg.STATUS)), "in": await self.rd(reg.IN_COUNT),
                    "out": await self.rd(reg.OUT_COUNT), "sink_words": self.sink.count()}
            raise AssertionError(f"no output packet: {info}") from None
        got = np.frombuffer(bytes(frame.tdata), dtype="<u8")
        await self.wait_done()
        busy, done, err = await self.status()
        assert (busy, done) == (0, 1)
        assert err == (E_BUSY if busy_start else E_OK), err
        cnt = {"cycles": await self.rd64(reg.CYCLES_LO), "compute": await self.rd64(reg.COMPUTE_LO),
               "muls": await self.rd64(reg.MULS_LO), "in": await self.rd(reg.IN_COUNT),
               "out": await self.rd(reg.OUT_COUNT)}
        if check:
            ref = block_augment(P, dv, dd, padd)
            exp = expected_words(ref, N, n).view("<u8")
            assert got.size == exp.size, (got.size, exp.size)
            bad = np.flatnonzero(got != exp)
            assert bad.size == 0, (
                f"{bad.size} of {exp.size} words differ, first at {bad[:8]}: "
                f"got {got[bad[:4]].view('<f8')} want {exp[bad[:4]].view('<f8')}")
            # the README's reassembly gives the golden matrix bit for bit
            full = assemble(got.view("<f8"), P, n)
            assert np.array_equal(full.view("<u8"), ref.view("<u8"))
            assert cnt["in"] == words.size and cnt["out"] == exp.size
            k = bin(cols).count("1")
            assert cnt["muls"] == muls_issued(N, n, k), (cnt["muls"], muls_issued(N, n, k))
        return got, cnt


def parse_jobs(spec: str):
    """"m:n:mode,...": mode s = shared Padd, f = per feature, z = DV_COLS marks Civera's
    zero dv columns 7..12 (skipped), 1 = only column 0 (the others zero and skipped),
    p = and the stream leaves the skipped ones out (DV_PACKED)."""
    jobs = []
    for item in spec.split(","):
        m, n, mode = item.split(":")
        cols = 0x1 if "1" in mode else CIVERA_COLS if "z" in mode else ALL_COLS
        jobs.append((int(m), int(n), "f" in mode, cols | (reg.DV_PACKED if "p" in mode else 0)))
    return jobs


@cocotb.test()
async def registers(dut):
    """Reset values and capability registers."""
    tb = Tb(dut)
    await tb.reset()
    assert await tb.rd(reg.MAGIC) == 0x434F5645
    assert await tb.rd(reg.VERSION) == reg.ENGINE_VERSION
    assert tb.caps["in_words"] in reg.SUPPORTED_IN_WORDS
    assert int(dut.s_axis_tdata.value.n_bits if hasattr(dut.s_axis_tdata.value, "n_bits")
               else len(dut.s_axis_tdata)) == 64 * tb.caps["in_words"]
    assert await tb.rd(reg.DV_COLS) == ALL_COLS
    assert await tb.rd(reg.FLOAT_FORMAT) == 0x0001340B
    assert await tb.rd(reg.STATUS) == 0
    assert await tb.rd(reg.N_FEAT) == 0
    assert await tb.rd(reg.N_STATE) == 13
    assert await tb.rd(reg.PADD_MODE) == 0
    lanes = tb.caps["lanes"]
    R, C = geometry(lanes)
    geo = await tb.rd(reg.GEOMETRY)
    assert geo == (R | C << 8 | (tb.la + ACC_LOOP_EXTRA) << 16 | tb.opd << 24), hex(geo)
    assert tb.opd == 4, tb.opd
    dut._log.info("caps %s", tb.caps)
    await tb.wr(reg.N_FEAT, 5)
    await tb.wr(reg.N_STATE, 19)
    await tb.wr(reg.PADD_MODE, 1)
    programmed = (await tb.rd(reg.N_FEAT), await tb.rd(reg.N_STATE), await tb.rd(reg.PADD_MODE))
    assert programmed == (5, 19, 1)


@cocotb.test()
async def jobs_bit_exact(dut):
    """Random SPD priors: every word bit-identical, counters as documented."""
    tb = Tb(dut)
    await tb.reset()
    rng = np.random.default_rng(int(os.environ.get("COV_SEED", "1")))
    for m, n, pf, cols in parse_jobs(os.environ.get("COV_JOBS", DEFAULT_JOBS)):
        N = 13 + 6 * m
        if n > tb.caps["max_n"] or N > tb.caps["max_state"]:
            dut._log.info("skip m=%d n=%d (above this build's maximum)", m, n)
            continue
        P, dv, dd, padd = make_job(rng, m, n, pf)
        skipped = [c for c in range(13) if not (cols >> c) & 1]
        dv[:, :, skipped] = 0.0  # a skipped column must be zero to be bit-exact
        _, cnt = await tb.run_job(P, dv, dd, padd, dv_cols=cols)
        k = bin(cols & ALL_COLS).count("1")
        model = tb.model(n, N, k, pf, bool(cols & reg.DV_PACKED))
        dut._log.info("m=%d n=%d %s K=%d%s: %s model=%s", m, n, "pf" if pf else "shared", k,
                      " packed" if cols & reg.DV_PACKED else "", cnt, model)
        if model["exact"]:
            assert cnt["compute"] == model["compute"], (cnt["compute"], model["compute"])
        else:
            assert cnt["compute"] >= model["compute"], (cnt["compute"], model["compute"])


@cocotb.test()
async def backpressure_and_gaps(dut):
    """Random tready back-pressure on the output and gaps on the input."""
    tb = Tb(dut)
    await tb.reset()
    rng = np.random.default_rng(7)
    prng = random.Random(3)

    def pauses(p):
        while True:
            yield prng.random() < p

    for m, n, pf, pin, pout in ((1, 3, False, 0.3, 0.5), (0, 7, True, 0.5, 0.8),
                                (5, 2, False, 0.1, 0.2)):
        if n > tb.caps["max_n"] or 13 + 6 * m > tb.caps["max_state"]:
            continue
        tb.src.set_pause_generator(pauses(pin))
        tb.sink.set_pause_generator(pauses(pout))
        P, dv, dd, padd = make_job(rng, m, n, pf)
        _, cnt = await tb.run_job(P, dv, dd, padd)
        dut._log.info("backpressure m=%d n=%d: %s", m, n, cnt)
    tb.no_pauses()


@cocotb.test()
async def output_stalls(dut):
    """Output back-pressure patterns that stress the skid buffer and the result tile
    buffer: tready toggling every cycle, long stalls that fill the buffer and stop
    compute, short bursts; each job bit-exact (no word lost or duplicated)."""
    tb = Tb(dut)
    await tb.reset()
    rng = np.random.default_rng(5)

    def alternate():
        while True:
            yield True
            yield False

    def bursts(on, off):
        while True:
            for _ in range(on):
                yield False
            for _ in range(off):
                yield True

    def long_stalls():
        prng = random.Random(9)
        while True:
            for _ in range(prng.randint(1, 40)):
                yield False
            for _ in range(prng.randint(50, 400)):
                yield True

    cases = ((alternate(), None, 1, 3, True), (bursts(3, 1), alternate(), 0, 7, False),
             (long_stalls(), None, 5, 4, False), (bursts(1, 5), bursts(2, 2), 1, 16, True))
    for out_pat, in_pat, m, n, pf in cases:
        if n > tb.caps["max_n"] or 13 + 6 * m > tb.caps["max_state"]:
            continue
        tb.sink.set_pause_generator(out_pat)
        if in_pat is None:
            tb.src.clear_pause_generator()
            tb.src.pause = False
        else:
            tb.src.set_pause_generator(in_pat)
        P, dv, dd, padd = make_job(rng, m, n, pf)
        _, cnt = await tb.run_job(P, dv, dd, padd, timeout_us=400_000)
        model = tb.model(n, P.shape[0], 13, pf)
        if in_pat is not None:  # input gaps delay the groups waiting for input
            model = compute_model(n, P.shape[0], tb.caps["lanes"], tb.lm, tb.la, 13, tb.opd,
                                  tb.g)
        # back-pressure may only ever add stall cycles
        assert cnt["compute"] >= model["compute"], (cnt, model)
        dut._log.info("stalls m=%d n=%d: %s (model %d)", m, n, cnt, model["compute"])
    tb.no_pauses()


async def expect_reject(tb, n, N, code):
    await tb.program(n, N, False)
    await tb.wr(reg.CTRL, START)
    busy, done, err = await tb.status()
    assert (busy, done, err) == (0, 1, code), (n, N, busy, done, err)
    assert tb.dut.irq.value == 1


async def small_job(tb, rng):
    P, dv, dd, padd = make_job(rng, 1, 2, False)
    await tb.run_job(P, dv, dd, padd)


@cocotb.test()
async def error_paths(dut):
    """Every documented error code, each followed by a valid job."""
    tb = Tb(dut)
    await tb.reset()
    rng = np.random.default_rng(11)
    max_n, max_state = tb.caps["max_n"], tb.caps["max_state"]

    await expect_reject(tb, 0, 13, E_N_ZERO)
    await small_job(tb, rng)
    await expect_reject(tb, max_n + 1, 13, E_N_RANGE)
    await small_job(tb, rng)
    await expect_reject(tb, 1, max_state + 1, E_STATE)
    await small_job(tb, rng)
    await expect_reject(tb, 1, 12, E_STATE)
    await small_job(tb, rng)
    await tb.program(1, 13, False, dv_cols=0)
    await tb.wr(reg.CTRL, START)
    assert await tb.status() == (0, 1, E_COLS)
    await small_job(tb, rng)

    # DV_COLS skips a column that is not zero: whole input consumed, no output
    P, dv, dd, padd = make_job(rng, 0, 2, False)
    dv[1, 3, 9] = 0.5
    await tb.program(2, 13, False, dv_cols=CIVERA_COLS)
    await tb.wr(reg.CTRL, START)
    assert (await tb.status())[:2] == (1, 0)
    await tb.src.send(AxiStreamFrame(input_words(P, dv, dd, padd).astype("<f8").tobytes()))
    await tb.wait_done(1000)
    assert await tb.status() == (0, 1, E_COLS_NZ)
    await ClockCycles(dut.clk, 20)
    assert tb.sink.empty()
    await small_job(tb, rng)

    # too few words: tlast early
    P, dv, dd, padd = make_job(rng, 0, 2, False)
    words = input_words(P, dv, dd, padd)
    await tb.program(2, 13, False)
    await tb.wr(reg.CTRL, START)
    assert (await tb.status())[:2] == (1, 0)
    await tb.src.send(AxiStreamFrame(words[:-5].astype("<f8").tobytes()))
    await tb.wait_done(1000)
    busy, done, err = await tb.status()
    assert (busy, done, err) == (0, 1, E_SHORT)
    assert await tb.rd(reg.IN_COUNT) == words.size - 5
    await small_job(tb, rng)

    # too many words: discarded through tlast
    await tb.program(2, 13, False)
    await tb.wr(reg.CTRL, START)
    extra = np.concatenate([words, np.arange(7.0)])
    await tb.src.send(AxiStreamFrame(extra.astype("<f8").tobytes()))
    await tb.wait_done(1000)
    busy, done, err = await tb.status()
    assert (busy, done, err) == (0, 1, E_LONG)
    assert await tb.rd(reg.IN_COUNT) == extra.size
    await ClockCycles(dut.clk, 20)
    assert tb.sink.empty(), "an input error must produce no output"
    await small_job(tb, rng)

    # packed stream (DV_PACKED): its own word count; a full-length stream is too long
    P, dv, dd, padd = make_job(rng, 1, 3, True)
    await tb.program(3, 19, True, dv_cols=CIVERA_COLS | reg.DV_PACKED)
    assert await tb.rd(reg.EXPECT_IN) == in_words(19, 3, 1, CIVERA_COLS)
    await tb.wr(reg.CTRL, START)
    full = input_words(P, dv, dd, padd)
    await tb.src.send(AxiStreamFrame(full.astype("<f8").tobytes()))
    await tb.wait_done(1000)
    assert await tb.status() == (0, 1, E_LONG)
    assert await tb.rd(reg.IN_COUNT) == full.size
    await ClockCycles(dut.clk, 20)
    assert tb.sink.empty()
    await tb.run_job(P, dv, dd, padd, dv_cols=CIVERA_COLS | reg.DV_PACKED)

    # start while busy: non-fatal, the running job completes bit-exact
    P, dv, dd, padd = make_job(rng, 1, 3, True)
    await tb.run_job(P, dv, dd, padd, busy_start=True)
    await small_job(tb, rng)

    # CLEAR clears done and the code
    await expect_reject(tb, 0, 13, E_N_ZERO)
    await tb.wr(reg.CTRL, CLEAR)
    assert await tb.rd(reg.STATUS) == 0

    # soft reset right after START (nothing streamed), then a valid job
    await tb.program(2, 13, False)
    await tb.wr(reg.CTRL, START)
    assert (await tb.status())[0] == 1
    await tb.wr(reg.CTRL, SOFT_RESET)
    assert await tb.rd(reg.STATUS) == 0
    await small_job(tb, rng)

    # soft reset while results wait in a full FIFO (tready held low), then a valid job
    P, dv, dd, padd = make_job(rng, 5, 7, False)
    tb.sink.set_pause_generator(iter(lambda: True, None))
    await tb.program(7, P.shape[0], False)
    await tb.wr(reg.CTRL, START)
    await tb.src.send(AxiStreamFrame(input_words(P, dv, dd, padd).astype("<f8").tobytes()))
    await tb.src.wait()
    await ClockCycles(dut.clk, 3000)
    assert (await tb.status())[0] == 1 and int(dut.m_axis_tvalid.value) == 1
    await tb.wr(reg.CTRL, SOFT_RESET)
    assert await tb.rd(reg.STATUS) == 0
    assert await tb.rd(reg.CYCLES_LO) == 0
    tb.no_pauses()
    assert tb.sink.empty()
    P, dv, dd, padd = make_job(rng, 1, 2, False)
    await tb.run_job(P, dv, dd, padd, timeout_us=200)


@cocotb.test()
async def bench_jobs(dut):
    """Benchmark jobs (COV_BENCH_JOBS, "m:n:mode,..."): bit-exact, counters to COV_BENCH_OUT."""
    import json

    tb = Tb(dut)
    await tb.reset()
    rng = np.random.default_rng(int(os.environ.get("COV_SEED", "1")))
    rows = []
    for m, n, pf, cols in parse_jobs(os.environ.get("COV_BENCH_JOBS", "0:64:s,20:16:s")):
        N = 13 + 6 * m
        P, dv, dd, padd = make_job(rng, m, n, pf)
        skipped = [c for c in range(13) if not (cols >> c) & 1]
        dv[:, :, skipped] = 0.0  # a skipped column must be zero to be bit-exact
        _, cnt = await tb.run_job(P, dv, dd, padd, dv_cols=cols)
        k = bin(cols & ALL_COLS).count("1")
        model = tb.model(n, N, k, pf, bool(cols & reg.DV_PACKED))
        rows.append({"lanes": tb.caps["lanes"], "out_words": tb.caps["out_words"],
                     "in_words": tb.caps["in_words"], "n": n, "N": N, "k": k,
                     "model_compute": model["compute"], "model_exact": model["exact"],
                     "model_input_bound": model["input_bound"], **cnt})
        dut._log.info("bench %s", rows[-1])
        # equal unless the result FIFO filled (output slower than compute, e.g. K < 13)
        assert cnt["compute"] >= model["compute"]
    out = os.environ.get("COV_BENCH_OUT")
    if out:
        with open(out, "w") as f:
            json.dump(rows, f)
