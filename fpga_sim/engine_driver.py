"""Lean cocotb drivers for ``cov_engine`` (register map: ``fpga_sim.engine_format``),
used by the sim server.

Everything here runs inside the simulator. The clock is cocotb's C++ (GPI) clock;
Python is woken only when it has something to do:

* AXI4-Lite: a handful of register accesses per job, a few cycles each.
* Streams, two ways:
  - ``direct``: the top is ``cov_engine`` itself. One Python int per beat
    (IN_WORDS words, ``tkeep`` marking the last beat's words) is
    written to ``s_axis_tdata`` / read from ``m_axis_tdata``; Python sleeps on
    ``m_axis_tvalid`` / ``irq`` while no output flows.
  - ``harness``: the top is ``cov_sim_harness`` (fpga_sim/hdl), a DMA-like gearbox
    that feeds the engine one IN_WORDS-word beat per cycle and packs output beats into wide
    chunks: one VPI write per IN_CHUNK input words, one read per OUT_BEATS beats.
  Both keep ``m_axis_tready`` high and offer input every cycle, so the engine's
  counters are those of an ideal bus either way.

Sampling convention (cocotb 2 + Verilator): after ``await RisingEdge(clk)`` the
design has not yet evaluated the edge, so a read returns the value the edge
samples, and a write takes effect after the edge (inertial writes).
"""

from __future__ import annotations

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


def _raw(handle):
    return handle._handle  # the GPI object: one C call per read/write, no LogicArray


class EngineDriver:
    def __init__(self, dut, period_ps: int):
        self.dut = dut
        self.period_ps = period_ps
        self.clk_rise = dut.clk.rising_edge
        self.harness = _has(dut, "in_hold")
        self.irq = dut.irq
        self._irq = _raw(dut.irq)
        self.caps: dict[str, int] = {}
        names = ["awaddr", "awprot", "awvalid", "awready", "wdata", "wstrb", "wvalid", "wready",
                 "bvalid", "bready", "araddr", "arprot", "arvalid", "arready", "rdata", "rvalid",
                 "rready"]
        self.ax = {n: getattr(dut, f"s_axil_{n}") for n in names}
        if self.harness:
            self.in_hold = _raw(dut.in_hold)
            self.in_hold_bits = len(dut.in_hold)
            self.in_chunk = self.in_hold_bits // 64
            self.in_hold_words = dut.in_hold_words
            self.in_hold_last = dut.in_hold_last
            self.in_hold_toggle = dut.in_hold_toggle
            self.in_taken = dut.in_taken_toggle
            self.out_chunk = _raw(dut.out_chunk)
            self.out_chunk_bytes = len(dut.out_chunk) // 8
            self.out_chunk_beats = _raw(dut.out_chunk_beats)
            self.out_chunk_last = _raw(dut.out_chunk_last)
            self.out_toggle = dut.out_toggle
            self._toggle = 0
            self._written = 0
        else:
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

    async def cycles(self, count: int) -> None:
        for _ in range(count):
            await self.clk_rise

    async def reset(self) -> None:
        dut = self.dut
        dut.rst.value = 1
        for name in ("awvalid", "wvalid", "arvalid", "bready", "rready", "awaddr", "araddr",
                     "wdata", "awprot", "arprot"):
            self.ax[name].value = 0
        self.ax["wstrb"].value = 0xF
        if self.harness:
            dut.in_hold_words.value = 0
            dut.in_hold_last.value = 0
            dut.in_hold_toggle.value = 0
            self._toggle = 0
            self._written = 0
        else:
            dut.s_axis_tvalid.value = 0
            dut.s_axis_tlast.value = 0
            dut.s_axis_tdata.value = 0
            dut.s_axis_tkeep.value = 0
            dut.m_axis_tready.value = 1
        await self.cycles(4)
        dut.rst.value = 0
        await self.cycles(2)

    async def write(self, addr: int, data: int) -> None:
        ax = self.ax
        ax["awaddr"].value = addr
        ax["wdata"].value = data & 0xFFFFFFFF
        ax["awvalid"].value = 1
        ax["wvalid"].value = 1
        ax["bready"].value = 1
        aw = w = False
        for _ in range(1000):
            await self.clk_rise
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
            await self.clk_rise
            if int(ax["bvalid"].value):
                break
        else:
            raise EngineError(f"AXI4-Lite write to 0x{addr:03x} got no response")
        ax["bready"].value = 0

    async def read(self, addr: int) -> int:
        ax = self.ax
        ax["araddr"].value = addr
        ax["arvalid"].value = 1
        ax["rready"].value = 1
        for _ in range(1000):
            await self.clk_rise
            if int(ax["arready"].value):
                ax["arvalid"].value = 0
                break
        else:
            raise EngineError(f"AXI4-Lite read of 0x{addr:03x} was not accepted")
        for _ in range(1000):
            await self.clk_rise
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
        await self.write(N_FEAT, n)
        await self.write(N_STATE, N)
        await self.write(PADD_MODE, padd_mode)
        await self.write(DV_COLS, dv_cols)
        if self.harness:
            # The first chunk waits in the harness, tvalid high, before START: the
            # input then flows from the first cycle of the input phase, as from a DMA.
            chunks = self._chunks(words)
            self._write_chunk(*chunks[0])
        await self.write(CTRL, CTRL_START)
        status = await self.read(STATUS)
        if status & STATUS_DONE:
            code = (status >> 8) & 0xFF
            raise EngineError(f"the engine rejected the job: error {code} "
                              f"({ERROR_NAMES.get(code, '?')})")
        beats = out_beats(N, n, self.caps["out_words"])
        # a backstop: the client's own timeout normally fires first
        budget = cycle_budget(N, n, padd_mode, self.caps["lanes"], self.caps["out_words"])
        if self.harness:
            await self._send_harness(chunks, budget)
            out = await self._collect_harness(beats, budget)
        else:
            await self._send_direct(words, budget)
            out = await self._collect_direct(beats, budget)
        if not int(self.irq.value):
            fired = await First(self.irq.rising_edge, Timer(1000 * self.period_ps, unit="ps"))
            if fired is not self.irq.rising_edge and not int(self.irq.value):
                raise EngineError("the engine did not raise irq after its last output beat")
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
        words_out = out[:out_count]
        if len(words_out) != out_count:
            raise EngineError(f"the engine sent {len(out)} output words, expected {out_count}")
        return words_out, counters

    async def abort(self) -> None:
        """After a failed job: soft-reset the engine and the stream drivers."""
        await self.reset()
        await self.write(CTRL, CTRL_SOFT_RESET)
        await self.cycles(4)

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
                await First(tvalid_rise, irq_rise, Timer(budget * self.period_ps, unit="ps"))
        if len(beats) != out_beats:
            raise EngineError(f"the engine sent {len(beats)} output beats, expected {out_beats}")
        beat_bytes = 8 * self.caps["out_words"]
        raw = b"".join(b.to_bytes(beat_bytes, "little") for b in beats)
        return np.frombuffer(raw, dtype="<f8").astype(np.float64)

    # ---------------------------------------------------- harness streams
    def _chunks(self, words: np.ndarray) -> list[tuple[int, int, bool]]:
        """(value, words, last) per input chunk; word 0 of a chunk in bits [63:0]."""
        raw = np.ascontiguousarray(words, dtype="<f8").tobytes()
        step = 8 * self.in_chunk
        count = len(raw)
        return [(int.from_bytes(raw[i:i + step], "little"), len(raw[i:i + step]) // 8,
                 i + step >= count) for i in range(0, count, step)]

    def _write_chunk(self, value: int, words: int, last: bool) -> None:
        self.in_hold.set_signal_val_binstr(0, format(value, f"0{self.in_hold_bits}b"))
        self.in_hold_words.value = words
        self.in_hold_last.value = int(last)
        self._toggle ^= 1
        self.in_hold_toggle.value = self._toggle
        self._written += 1

    async def _send_harness(self, chunks: list[tuple[int, int, bool]], budget: int) -> None:
        """Write chunks 1.. (chunk 0 is already held). Chunk k may be written once
        the harness has taken k chunks of this job; in_taken_toggle flips per take."""
        taken = self.in_taken.value_change
        for chunk in chunks[1:]:
            # the hold register is free once every chunk written so far was taken
            while int(self.in_taken.value) != self._written_parity():
                timeout = Timer(budget * self.period_ps, unit="ps")
                fired = await First(taken, self.irq.rising_edge, timeout)
                if fired is not taken:
                    raise EngineError("the engine stopped taking input")
            self._write_chunk(*chunk)

    def _written_parity(self) -> int:
        # in_taken_toggle after the harness has taken every chunk written so far
        return self._written & 1

    async def _collect_harness(self, out_beats: int, budget: int) -> np.ndarray:
        pieces: list[bytes] = []
        beat_bytes = 8 * self.caps["out_words"]
        toggle_change = self.out_toggle.value_change
        irq_rise = self.irq.rising_edge
        got = 0
        while True:
            timeout = Timer(budget * self.period_ps, unit="ps")
            fired = await First(toggle_change, irq_rise, timeout)
            if fired is toggle_change:
                beats = self.out_chunk_beats.get_signal_val_long()
                value = int(self.out_chunk.get_signal_val_binstr(), 2)
                pieces.append(value.to_bytes(self.out_chunk_bytes, "little")[:beats * beat_bytes])
                got += beats
                if self.out_chunk_last.get_signal_val_long():
                    break
            elif fired is irq_rise:
                raise EngineError(f"the engine raised irq after {got} of {out_beats} "
                                  f"output beats")
            else:
                raise EngineError(f"the engine did not finish within its cycle budget "
                                  f"({got} of {out_beats} output beats)")
        if got != out_beats:
            raise EngineError(f"the engine sent {got} output beats, expected {out_beats}")
        return np.frombuffer(b"".join(pieces), dtype="<f8").astype(np.float64)


def _has(dut, name: str) -> bool:
    try:
        getattr(dut, name)
    except AttributeError:
        return False
    return True
