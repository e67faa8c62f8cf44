"""Lean cocotb drivers for ``cov_engine`` (register map: ``fpga_sim.engine_format``),
used by the sim server.

Everything here runs inside the simulator, and Python is woken only when it has
something to do. Two ways to run a job:

* ``harness`` (the default): the top is ``cov_sim_harness`` (fpga_sim/hdl), which
  generates the clock itself and holds an ideal DMA: the whole input goes into its
  C buffer with one ctypes copy before START, the output comes out of it with one copy
  after ``irq``. Between START and ``irq`` the driver sleeps; no Python, VPI or cocotb
  scheduler work happens per simulated cycle. The driver is woken for the few AXI4-Lite
  accesses of a job (a few cycles each), once by ``irq``, and that is all; ``wakeups``
  counts them (the tests check it does not grow with the job).
* ``direct``: the top is ``cov_engine`` itself, clocked by cocotb's clock. One Python int
  per beat (IN_WORDS words, ``tkeep`` marking the last beat's words) is written to
  ``s_axis_tdata`` / read from ``m_axis_tdata`` (the old per-beat path: a Python
  wake-up per cycle while the streams flow).

Both keep ``m_axis_tready`` high and offer input every cycle unless back-pressure is
asked for (harness only, ``bp_*``), so the engine's counters are those of an ideal bus.

Sampling convention (cocotb 2 + Verilator): after ``await RisingEdge(clk)`` the
design has not yet evaluated the edge, so a read returns the value the edge
samples, and a write takes effect after the edge (inertial writes).
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np
from cocotb.triggers import First, Timer
from cocotb.utils import get_sim_time

from fpga_sim.engine_format import (
    ALL_COLS,
    COMPUTE_LO,
    CTRL,
    CTRL_SOFT_RESET,
    CTRL_START,
    CYCLES_LO,
    DV_COLS,
    E_BUSY,
    E_OK,
    ENGINE_MAGIC,
    ERROR_NAMES,
    FP_LATENCY,
    GEOMETRY,
    IN_COUNT,
    IN_WORDS,
    LANES,
    MAGIC,
    MAX_N,
    MAX_STATE,
    MULS_LO,
    N_FEAT,
    N_STATE,
    OUT_COUNT,
    OUT_WORDS,
    PADD_MODE,
    STATUS,
    STATUS_DONE,
    VERSION,
    cycle_budget,
    out_beats,
)


class EngineError(RuntimeError):
    """The engine reported an error or did not finish within its cycle budget."""


@dataclass(frozen=True)
class BackPressure:
    """Harness stream patterns (tests): ``out_stall`` / ``in_gap`` in 1/256 of the cycles."""

    seed: int = 1
    out_stall: int = 0
    in_gap: int = 0

    @classmethod
    def parse(cls, text: str) -> BackPressure:
        """From ``"out=64,in=32,seed=7"`` (any subset; empty: an ideal bus)."""
        fields = {"seed": 1, "out": 0, "in": 0}
        for item in filter(None, (t.strip() for t in text.split(","))):
            key, _, value = item.partition("=")
            if key not in fields or not value.isdigit():
                raise ValueError(f"bad back-pressure item {item!r} (expected out=, in=, seed=)")
            fields[key] = int(value)
        if not (0 <= fields["out"] <= 255 and 0 <= fields["in"] <= 255):
            raise ValueError("back-pressure out= and in= are in 0..255 (1/256 of the cycles)")
        return cls(fields["seed"] & 0xFFFFFFFF, fields["out"], fields["in"])


class _Dma:
    """The harness's C buffers (fpga_sim/hdl/cov_sim_dma.cpp), exported by the
    simulator executable this Python runs in."""

    def __init__(self):
        lib = ctypes.CDLL(None)
        try:
            self._load, self._expect, self._fetch = (
                lib.cov_dma_load, lib.cov_dma_expect, lib.cov_dma_fetch)
        except AttributeError:
            raise EngineError("the simulator does not export the harness's DMA buffers "
                              "(cov_dma_*); rebuild the model") from None
        self._load.argtypes = [ctypes.c_void_p, ctypes.c_uint64]
        self._load.restype = None
        self._expect.argtypes = [ctypes.c_uint64]
        self._expect.restype = None
        self._fetch.argtypes = [ctypes.c_void_p, ctypes.c_uint64]
        self._fetch.restype = ctypes.c_uint64

    def load(self, words: np.ndarray) -> int:
        raw = np.ascontiguousarray(words, dtype="<f8")
        self._load(raw.ctypes.data, len(raw))
        return len(raw)

    def expect(self, capacity: int) -> None:
        self._expect(capacity)

    def fetch(self, count: int) -> tuple[np.ndarray, int]:
        """(the first ``count`` output words, words written past the capacity)."""
        out = np.empty(count, dtype="<f8")
        dropped = self._fetch(out.ctypes.data, count)
        return out.astype(np.float64), int(dropped)


def _raw(handle):
    return handle._handle  # the GPI object: one C call per read/write, no LogicArray


class EngineDriver:
    def __init__(self, dut, period_ps: int, back_pressure: BackPressure = BackPressure()):
        self.dut = dut
        self.period_ps = period_ps
        self.clk_rise = None if has_signal(dut, "clk_period_ps") else dut.clk.rising_edge
        self.harness = has_signal(dut, "dma_arm_toggle")
        self.back_pressure = back_pressure
        self.wakeups = 0  # awaits that returned: what the job cost in Python wake-ups
        self.irq = dut.irq
        self._irq = _raw(dut.irq)
        self.caps: dict[str, int] = {}
        names = ["awaddr", "awprot", "awvalid", "awready", "wdata", "wstrb", "wvalid", "wready",
                 "bvalid", "bready", "araddr", "arprot", "arvalid", "arready", "rdata", "rvalid",
                 "rready"]
        if self.harness:
            self.axil_addr = _raw(dut.axil_addr)
            self.axil_wdata = _raw(dut.axil_wdata)
            self.axil_write = _raw(dut.axil_write)
            self.axil_req = dut.axil_req_toggle
            self.axil_ack = dut.axil_ack_toggle
            self.axil_rdata = _raw(dut.axil_rdata)
            self.axil_resp = _raw(dut.axil_resp)
            self._req = 0
            self.dma = _Dma()
            self.dma_arm = dut.dma_arm_toggle
            self.dma_in_words = dut.dma_in_words
            self.dma_in_sent = _raw(dut.dma_in_sent)
            self.dma_out_beats = _raw(dut.dma_out_beats)
            self.dma_out_last = _raw(dut.dma_out_last)
            self._arm = 0
        else:
            self.ax = {n: getattr(dut, f"s_axil_{n}") for n in names}
            self.s_tdata = _raw(dut.s_axis_tdata)
            self.s_tkeep = _raw(dut.s_axis_tkeep)
            self.s_bits = len(dut.s_axis_tdata)
            self.s_tvalid = _raw(dut.s_axis_tvalid)
            self.s_tlast = _raw(dut.s_axis_tlast)
            self.s_tready = _raw(dut.s_axis_tready)
            self.m_tdata = _raw(dut.m_axis_tdata)
            self.m_tvalid_h = dut.m_axis_tvalid
            self.m_tvalid = _raw(dut.m_axis_tvalid)
            self.m_tlast = _raw(dut.m_axis_tlast)

    # ------------------------------------------------------------ basics
    def now_cycles(self) -> int:
        return int(get_sim_time("ps")) // self.period_ps

    async def tick(self) -> None:
        """One rising clock edge (AXI4-Lite handshakes and reset only)."""
        self.wakeups += 1
        await self.clk_rise

    async def wait_for(self, *triggers):
        """The first of ``triggers`` to fire (the driver's only other kind of wait)."""
        self.wakeups += 1
        return await First(*triggers)

    async def cycles(self, count: int) -> None:
        if self.harness:
            # the harness's clock has no edges to wait on from here (one time step a cycle)
            self.wakeups += 1
            await Timer(count * self.period_ps, unit="ps")
            return
        for _ in range(count):
            await self.tick()

    async def reset(self) -> None:
        dut = self.dut
        dut.rst.value = 1
        if self.harness:
            dut.axil_req_toggle.value = self._req
            bp = self.back_pressure
            dut.dma_in_words.value = 0
            dut.dma_arm_toggle.value = self._arm
            dut.bp_seed.value = bp.seed
            dut.bp_out_stall.value = bp.out_stall
            dut.bp_in_gap.value = bp.in_gap
        else:
            for name in ("awvalid", "wvalid", "arvalid", "bready", "rready", "awaddr", "araddr",
                         "wdata", "awprot", "arprot"):
                self.ax[name].value = 0
            self.ax["wstrb"].value = 0xF
            dut.s_axis_tvalid.value = 0
            dut.s_axis_tlast.value = 0
            dut.s_axis_tdata.value = 0
            dut.s_axis_tkeep.value = 0
            dut.m_axis_tready.value = 1
        await self.cycles(4)
        dut.rst.value = 0
        await self.cycles(2)

    async def write(self, addr: int, data: int) -> None:
        if self.harness:
            await self._harness_access(addr, data, write=True)
            return
        ax = self.ax
        ax["awaddr"].value = addr
        ax["wdata"].value = data & 0xFFFFFFFF
        ax["awvalid"].value = 1
        ax["wvalid"].value = 1
        ax["bready"].value = 1
        aw = w = False
        for _ in range(1000):
            await self.tick()
            if not aw and int(ax["awready"].value):
                aw = True
                ax["awvalid"].value = 0
            if not w and int(ax["wready"].value):
                w = True
                ax["wvalid"].value = 0
            if aw and w:
                break
        else:
            raise EngineError(f"AXI4-Lite write to 0x{addr:03x} was not accepted")
        for _ in range(1000):
            await self.tick()
            if int(ax["bvalid"].value):
                break
        else:
            raise EngineError(f"AXI4-Lite write to 0x{addr:03x} got no response")
        ax["bready"].value = 0

    async def _harness_access(self, addr: int, data: int, write: bool) -> int:
        """One access through the harness's AXI4-Lite master: one wake-up."""
        self.axil_addr.set_signal_val_int(0, addr)
        self.axil_wdata.set_signal_val_int(0, data & 0xFFFFFFFF)
        self.axil_write.set_signal_val_int(0, int(write))
        self._req ^= 1
        self.axil_req.value = self._req
        ack = self.axil_ack.value_change
        fired = await self.wait_for(ack, Timer(2000 * self.period_ps, unit="ps"))
        what = f"AXI4-Lite {'write to' if write else 'read of'} 0x{addr:03x}"
        if fired is not ack:
            raise EngineError(f"{what} got no response")
        resp = self.axil_resp.get_signal_val_long()
        if resp != 0:
            raise EngineError(f"{what} answered {('OKAY', 'EXOKAY', 'SLVERR', 'DECERR')[resp]}")
        return self.axil_rdata.get_signal_val_long()

    async def read(self, addr: int) -> int:
        if self.harness:
            return await self._harness_access(addr, 0, write=False)
        ax = self.ax
        ax["araddr"].value = addr
        ax["arvalid"].value = 1
        ax["rready"].value = 1
        for _ in range(1000):
            await self.tick()
            if int(ax["arready"].value):
                ax["arvalid"].value = 0
                break
        else:
            raise EngineError(f"AXI4-Lite read of 0x{addr:03x} was not accepted")
        for _ in range(1000):
            await self.tick()
            if int(ax["rvalid"].value):
                data = int(ax["rdata"].value)
                ax["rready"].value = 0
                return data
        raise EngineError(f"AXI4-Lite read of 0x{addr:03x} got no data")

    async def read64(self, lo: int) -> int:
        low = await self.read(lo)
        high = await self.read(lo + 4)
        return (high << 32) | low

    async def read_caps(self) -> dict[str, int]:
        caps = {}
        for name, addr in (("magic", MAGIC), ("version", VERSION), ("lanes", LANES),
                           ("max_n", MAX_N), ("max_state", MAX_STATE),
                           ("out_words", OUT_WORDS), ("fp_latency", FP_LATENCY),
                           ("geometry", GEOMETRY), ("in_words", IN_WORDS)):
            caps[name] = await self.read(addr)
        caps["in_words"] = caps["in_words"] or 1  # engines before 2.0: 64-bit input
        if caps["magic"] != ENGINE_MAGIC:
            raise EngineError(f"engine MAGIC reads 0x{caps['magic']:08x}, "
                              f"expected 0x{ENGINE_MAGIC:08x}")
        self.caps = caps
        return caps

    # ------------------------------------------------------------- a job
    async def run_job(self, N: int, n: int, padd_mode: int, words: np.ndarray,
                      out_count: int, dv_cols: int = ALL_COLS
                      ) -> tuple[np.ndarray, dict[str, int]]:
        """Program, stream in, collect, read counters. Returns (output words, counters).
        ``dv_cols``: the DV_COLS mask (the dv columns that take part)."""
        start_cycle = self.now_cycles()
        start_wakeups = self.wakeups
        await self.write(N_FEAT, n)
        await self.write(N_STATE, N)
        await self.write(PADD_MODE, padd_mode)
        await self.write(DV_COLS, dv_cols)
        beats = out_beats(N, n, self.caps["out_words"])
        if self.harness:
            # The DMA is armed before START, its first beat waiting with tvalid high:
            # the input then flows from the first cycle of the input phase.
            self._arm_dma(words, beats)
        await self.write(CTRL, CTRL_START)
        status = await self.read(STATUS)
        if status & STATUS_DONE:
            code = (status >> 8) & 0xFF
            raise EngineError(f"the engine rejected the job: error {code} "
                              f"({ERROR_NAMES.get(code, '?')})")
        # a backstop: the client's own timeout normally fires first
        budget = cycle_budget(N, n, padd_mode, self.caps["lanes"], self.caps["out_words"])
        if self.harness:
            out = await self._run_harness(len(words), beats, budget)
        else:
            await self._send_direct(words, budget)
            out = await self._collect_direct(beats, budget)
            await self._wait_irq()
        status = await self.read(STATUS)
        code = (status >> 8) & 0xFF
        if code not in (E_OK, E_BUSY):
            raise EngineError(f"the engine finished with error {code} "
                              f"({ERROR_NAMES.get(code, '?')})")
        counters = {
            "cycles": await self.read64(CYCLES_LO),
            "compute_cycles": await self.read64(COMPUTE_LO),
            "multiplications": await self.read64(MULS_LO),
            "in_count": await self.read(IN_COUNT),
            "out_count": await self.read(OUT_COUNT),
        }
        counters["sim_cycles"] = self.now_cycles() - start_cycle
        counters["wakeups"] = self.wakeups - start_wakeups
        words_out = out[:out_count]
        if len(words_out) != out_count:
            raise EngineError(f"the engine sent {len(out)} output words, expected {out_count}")
        return words_out, counters

    async def abort(self) -> None:
        """After a failed job: soft-reset the engine and the stream drivers."""
        await self.reset()
        await self.write(CTRL, CTRL_SOFT_RESET)
        await self.cycles(4)

    async def _wait_irq(self) -> None:
        if not int(self.irq.value):
            irq_rise = self.irq.rising_edge
            fired = await self.wait_for(irq_rise, Timer(1000 * self.period_ps, unit="ps"))
            if fired is not irq_rise and not int(self.irq.value):
                raise EngineError("the engine did not raise irq after its last output beat")

    # ----------------------------------------------------- harness streams
    def _arm_dma(self, words: np.ndarray, beats: int) -> None:
        count = self.dma.load(words)
        self.dma.expect(beats * self.caps["out_words"])
        self.dma_in_words.value = count
        self._arm ^= 1
        self.dma_arm.value = self._arm

    async def _run_harness(self, in_count: int, beats: int, budget: int) -> np.ndarray:
        """Sleep until irq (the engine's completion: the cycle after the beat with tlast,
        or an input error), then take the whole output from the DMA buffer."""
        irq_rise = self.irq.rising_edge
        fired = irq_rise
        if not self._irq.get_signal_val_long():  # it may have risen during the STATUS read
            fired = await self.wait_for(irq_rise, Timer(budget * self.period_ps, unit="ps"))
        sent = self.dma_in_sent.get_signal_val_long()
        got = self.dma_out_beats.get_signal_val_long()
        if fired is not irq_rise:
            raise EngineError(f"the engine did not finish within its cycle budget "
                              f"({sent} of {in_count} input words taken, {got} of {beats} "
                              f"output beats)")
        if not self.dma_out_last.get_signal_val_long():
            if sent < in_count:
                raise EngineError(f"the engine stopped taking input after {sent} of "
                                  f"{in_count} words and raised irq")
            raise EngineError(f"the engine raised irq after {got} of {beats} output beats")
        if got != beats:
            raise EngineError(f"the engine sent {got} output beats, expected {beats}")
        out, dropped = self.dma.fetch(beats * self.caps["out_words"])
        if dropped:
            raise EngineError(f"the engine sent {dropped} output words more than "
                              f"{beats} beats hold")
        return out

    # ----------------------------------------------------- direct streams
    async def _send_direct(self, words: np.ndarray, budget: int) -> None:
        # one value per beat: IN_WORDS words, word w in bits [64w+63:64w]
        per = self.s_bits // 64
        raw = np.ascontiguousarray(words, dtype="<f8").tobytes()
        step = 8 * per
        values = [int.from_bytes(raw[i:i + step], "little") for i in range(0, len(raw), step)]
        last_words = (len(raw) // 8 - 1) % per + 1
        count = len(values)
        tdata, tvalid, tlast, tready = self.s_tdata, self.s_tvalid, self.s_tlast, self.s_tready
        tkeep = self.s_tkeep
        full_keep = (1 << (8 * per)) - 1
        last_keep = (1 << (8 * last_words)) - 1
        bits = f"0{self.s_bits}b"
        clk_rise = self.clk_rise
        tdata.set_signal_val_binstr(0, format(values[0], bits))
        tkeep.set_signal_val_int(0, last_keep if count == 1 else full_keep)
        tlast.set_signal_val_int(0, int(count == 1))
        tvalid.set_signal_val_int(0, 1)
        i = 0
        idle = 0
        while True:
            await clk_rise
            self.wakeups += 1
            if tready.get_signal_val_long():
                i += 1
                if i == count:
                    break
                tdata.set_signal_val_binstr(0, format(values[i], bits))
                if i == count - 1:
                    tlast.set_signal_val_int(0, 1)
                    tkeep.set_signal_val_int(0, last_keep)
            else:
                idle += 1
                if idle > budget or self._irq.get_signal_val_long():
                    tvalid.set_signal_val_int(0, 0)
                    raise EngineError(f"the engine stopped taking input after {i} of "
                                      f"{count} beats")
        tvalid.set_signal_val_int(0, 0)
        tlast.set_signal_val_int(0, 0)

    async def _collect_direct(self, out_beats: int, budget: int) -> np.ndarray:
        beats: list[int] = []
        append = beats.append
        tdata, tvalid, tlast = self.m_tdata, self.m_tvalid, self.m_tlast
        clk_rise = self.clk_rise
        tvalid_rise = self.m_tvalid_h.rising_edge
        irq_rise = self.irq.rising_edge
        start = self.now_cycles()
        while True:
            await clk_rise
            self.wakeups += 1
            if tvalid.get_signal_val_long():
                append(int(tdata.get_signal_val_binstr(), 2))
                if tlast.get_signal_val_long():
                    break
            else:
                if self._irq.get_signal_val_long():
                    raise EngineError(f"the engine raised irq after {len(beats)} of "
                                      f"{out_beats} output beats")
                if self.now_cycles() - start > budget:
                    raise EngineError("the engine did not finish within its cycle budget")
                timeout = Timer(budget * self.period_ps, unit="ps")
                await self.wait_for(tvalid_rise, irq_rise, timeout)
        if len(beats) != out_beats:
            raise EngineError(f"the engine sent {len(beats)} output beats, expected {out_beats}")
        beat_bytes = 8 * self.caps["out_words"]
        raw = b"".join(b.to_bytes(beat_bytes, "little") for b in beats)
        return np.frombuffer(raw, dtype="<f8").astype(np.float64)


def has_signal(dut, name: str) -> bool:
    try:
        getattr(dut, name)
    except AttributeError:
        return False
    return True
