"""The engine's interface as data: the single source of its formats (rtl/README.md).

Stream word layouts and word counts, the multiplication counter and the cycle model,
the AXI4-Lite register map and the LANES values the RTL accepts. The protocol, the
coprocessor, the driver, the simulator server, the node's backends and the cocotb tests
take them from here. numpy only: importable without cocotb, rclpy or a simulator.
"""

from __future__ import annotations

import array
import functools
import math

import numpy as np

from fpga_sim.shapes import CAMERA_STATE, FEATURE_DIM, MEASUREMENT_DIM

# -- capabilities ---------------------------------------------------------------------------

# lane grid LANES x 1 up to 6 lanes, 6 x LANES/6 above (both must tile a 6 x 6 block)
SUPPORTED_LANES = (1, 2, 3, 6, 12, 18, 36)
SUPPORTED_IN_WORDS = (1, 2, 4)  # 64-bit words per input beat (IN_WORDS)
DEFAULT_IN_WORDS = 1
DEFAULT_OUT_WORDS = 4  # 64-bit words per output beat (OUT_WORDS)
ENGINE_VERSION = 0x00020000  # 2.0: IN_WORDS, the input order that overlaps input and compute
ENGINE_MAGIC = 0x434F5645  # "COVE"
OPERAND_PIPELINE_DEPTH = 4  # op -> multiplier issue, GEOMETRY[31:24] (rtl/README.md)
ACC_LOOP_EXTRA = 1  # the lanes' adder input register: interleave G = FP_ADD_LATENCY + 1
# cycles from a group's start to the next group's start besides its tiles: the tile
# generator fills the next group (one tile a cycle) only after the current one started,
# then flags it ready and registers its fit in the result buffer (cov_engine_sched)
GEN_EXTRA = 2

# -- register map (byte offsets) ------------------------------------------------------------
CTRL, STATUS, ERR_CODE = 0x000, 0x004, 0x008
N_FEAT, N_STATE, PADD_MODE, DV_COLS = 0x010, 0x014, 0x018, 0x01C
CYCLES_LO, CYCLES_HI = 0x020, 0x024
COMPUTE_LO, COMPUTE_HI = 0x028, 0x02C
MULS_LO, MULS_HI = 0x030, 0x034
IN_COUNT, OUT_COUNT = 0x038, 0x03C
EXPECT_IN, EXPECT_OUT = 0x040, 0x044
MAGIC, VERSION, LANES, MAX_N, MAX_STATE = 0x080, 0x084, 0x088, 0x08C, 0x090
FLOAT_FORMAT, OUT_WORDS, FP_LATENCY, GEOMETRY = 0x094, 0x098, 0x09C, 0x0A0
IN_WORDS = 0x0A4

CTRL_START, CTRL_SOFT_RESET, CTRL_CLEAR = 1, 2, 4
STATUS_BUSY, STATUS_DONE, STATUS_ERROR = 1, 2, 4

# ERR_CODE values (STATUS bits 15:8)
(E_OK, E_N_ZERO, E_N_RANGE, E_STATE, E_SHORT, E_LONG, E_BUSY, E_COLS,
 E_COLS_NZ) = range(9)
ERROR_NAMES = {E_N_ZERO: "N_FEAT_ZERO", E_N_RANGE: "N_FEAT_RANGE", E_STATE: "N_STATE_RANGE",
               E_SHORT: "INPUT_SHORT", E_LONG: "INPUT_LONG", E_BUSY: "START_BUSY",
               E_COLS: "DV_COLS_ZERO", E_COLS_NZ: "DV_COLS_NONZERO"}

# DV_COLS: which dv columns take part; Civera's columns 7..12 (v, w) are zero.
# DV_PACKED (bit 15): the input stream carries only those columns of each dv_k.
ALL_COLS, CIVERA_COLS = 0x1FFF, 0x007F
DV_PACKED = 0x8000

PADD_SHARED, PADD_PER_FEATURE = 0, 1

# -- word counts ----------------------------------------------------------------------------
DV_WORDS = FEATURE_DIM * CAMERA_STATE  # 78 per dydxv block
DD_WORDS = FEATURE_DIM * MEASUREMENT_DIM  # 18 per dydhd block
PADD_WORDS = MEASUREMENT_DIM * MEASUREMENT_DIM  # 9 per Padd


def dv_words(packed_cols: int | None = None) -> int:
    """dv words per feature record: 78, or 6 per column of a packed stream's DV_COLS."""
    if packed_cols is None:
        return DV_WORDS
    return FEATURE_DIM * bin(packed_cols & ALL_COLS).count("1")


def in_words(N: int, n: int, padd_mode: int, packed_cols: int | None = None) -> int:
    """Input stream words: Pv, dv and dd per feature, one Padd or n (input_words);
    ``packed_cols``: the DV_COLS of a packed stream (only those dv columns are sent)."""
    padd = PADD_WORDS * n if padd_mode == PADD_PER_FEATURE else PADD_WORDS
    return CAMERA_STATE * N + (dv_words(packed_cols) + DD_WORDS) * n + padd


def out_words(N: int, n: int) -> int:
    """Output stream words: the L_k blocks, then the lower triangle of the new block."""
    return 6 * n * N + 18 * n * (n - 1) + 21 * n


def out_beats(N: int, n: int, words_per_beat: int = DEFAULT_OUT_WORDS) -> int:
    return math.ceil(out_words(N, n) / words_per_beat)


def in_beats(N: int, n: int, padd_mode: int, words_per_beat: int = DEFAULT_IN_WORDS,
             packed_cols: int | None = None) -> int:
    return math.ceil(in_words(N, n, padd_mode, packed_cols) / words_per_beat)


def record_words(padd_mode: int, packed_cols: int | None = None) -> int:
    """Words of one feature record (dv_k, dd_k and, per feature, Padd_k)."""
    return (dv_words(packed_cols) + DD_WORDS
            + (PADD_WORDS if padd_mode == PADD_PER_FEATURE else 0))


def input_marks(N: int, n: int, padd_mode: int, packed_cols: int | None = None) -> dict:
    """Stream positions (word index of the last word) the L phase waits for:
    ``record_end[k]`` of feature record k, ``pv_col_end[c]`` of Pv column c, and
    ``last`` of the whole input (rtl/README.md, Input stream)."""
    head = PADD_WORDS if padd_mode == PADD_SHARED else 0
    rec = record_words(padd_mode, packed_cols)
    pv0 = head + rec
    record_end = [head + rec - 1] + [pv0 + CAMERA_STATE * N + k * rec - 1 for k in range(1, n)]
    pv_col_end = [pv0 + CAMERA_STATE * (c + 1) - 1 for c in range(N)]
    return {"record_end": record_end, "pv_col_end": pv_col_end,
            "last": in_words(N, n, padd_mode, packed_cols) - 1}


def ob_tiles(lanes: int, g: int, ofifo_words: int = 512) -> int:
    """Result tile buffer depth OB_TILES (rtl/README.md, Parameters); ``g``: the
    interleave G (a group is G tiles; the buffer holds at least 4 groups)."""
    need = max(math.ceil(ofifo_words / lanes), 4 * g, 512)
    return 1 << (need - 1).bit_length()


def dv_cols_of(dydxv: np.ndarray) -> int:
    """The DV_COLS mask of a job: the dv columns with a nonzero entry in some dv_k
    (+0.0 and -0.0 count as zero; at least column 0, since DV_COLS = 0 is an error). With
    finite inputs skipping the others is bit-exact (rtl/README.md, Skipping zero dv
    columns)."""
    nonzero = np.any(np.asarray(dydxv) != 0.0, axis=(0, 1))
    mask = sum(1 << j for j in range(CAMERA_STATE) if nonzero[j])
    return mask or 1


def columns_skipped(dv_cols: int) -> int:
    """The dv columns a DV_COLS mask leaves out (bit 15, PACKED, ignored): 0 for 0x1FFF,
    6 for Civera's 0x007F."""
    return CAMERA_STATE - bin(dv_cols & ALL_COLS).count("1")


def padd_mode_of(padd: np.ndarray) -> int:
    return PADD_SHARED if np.ndim(padd) == 2 else PADD_PER_FEATURE


# -- multiplications and cycles ---------------------------------------------------------------

def multiplications_issued(N: int, n: int, k: int = CAMERA_STATE) -> int:
    """The MULS counter: docs/design.md §2's 'ours' minus the 240 n products above the
    diagonal of the diagonal blocks; ``k`` = dv columns taken part (DV_COLS)."""
    return 6 * k * N * n + 18 * k * n * (n - 1) + 21 * k * n + 117 * n


def geometry(lanes: int) -> tuple[int, int]:
    """The lane grid (rows R, columns C) for LANES."""
    return (lanes, 1) if lanes <= 6 else (6, lanes // 6)


def tile_groups(n: int, N: int, lanes: int, G: int, k: int = CAMERA_STATE,
                with_tiles: bool = False):
    """The scheduler's groups: list of (phase, steps, [lanes used per tile]); with
    ``with_tiles`` a fourth item, (feature, column end) of the group's last tile."""
    R, C = geometry(lanes)
    phases = []
    t = []
    lpos = []
    for kk in range(n):  # L
        for ct in range(math.ceil(N / C)):
            for _rt in range(6 // R):
                t.append(R * sum(1 for c in range(C) if ct * C + c < N))
                lpos.append((kk, (ct + 1) * C))
    phases.append(("L", t))
    t = []
    for _k in range(n):  # T
        for ct in range(math.ceil(3 / C)):
            for _rt in range(6 // R):
                t.append(R * sum(1 for c in range(C) if ct * C + c < 3))
    phases.append(("T", t))

    def diag_lanes(ct, rt):
        return sum(1 for c in range(C) for r in range(R) if rt * R + r >= ct * C + c)

    t = []
    for _k in range(n):  # D
        for ct in range(6 // C):
            for rt in range(6 // R):
                if diag_lanes(ct, rt):
                    t.append(diag_lanes(ct, rt))
    phases.append(("D", t))
    t = []
    for kk in range(n):  # F
        for j in range(kk + 1):
            for ct in range(6 // C):
                for rt in range(6 // R):
                    if j < kk:
                        t.append((R * C, False))
                    elif diag_lanes(ct, rt):
                        t.append((diag_lanes(ct, rt), True))
    groups = []
    for name, tl in phases:
        for i in range(0, len(tl), G):
            last = lpos[min(i + G, len(tl)) - 1] if name == "L" else None
            groups.append((name, k if name == "L" else 3, tl[i:i + G], last))
    for i in range(0, len(t), G):
        g = t[i:i + G]
        steps = k + 1 if any(d for _, d in g) else k
        groups.append(("F", steps, [u for u, _ in g], None))
    return groups if with_tiles else [grp[:3] for grp in groups]


def compute_model(n: int, N: int, lanes: int, lm: int, la: int, k: int = CAMERA_STATE,
                  opd: int = OPERAND_PIPELINE_DEPTH, g: int | None = None, *,
                  in_words: int | None = None, padd_mode: int = PADD_SHARED,
                  ofifo_words: int = 512, packed: bool = False) -> dict:
    """Cycle model of rtl/README.md (no output back-pressure): the COMPUTE counter,
    the multiplications and the issue slots. ``lm``/``la``: FP multiplier/adder latency;
    ``opd``: cycles from an op to its multiplier issue (the engine reports it in
    GEOMETRY[31:24]); ``g``: the interleave, GEOMETRY[23:16] (default ``la + 1``: the
    lanes' adder input register plus the adder).

    ``in_words`` (IN_WORDS): model the overlap with an input that arrives without gaps,
    ``in_words`` words a beat: an L group starts at the earliest 2 cycles after the
    beat with the last word its last tile needs, every other group 2 cycles after the
    input's last beat. Then ``start`` is the first group's start in cycles after the
    input's first beat, ``input_bound`` the cycles groups waited for input, and
    ``exact`` False when the results computed before the input's end would not fit the
    result tile buffer (the output is held until then): the counter is larger then.
    None: all input in before the first group (the compute-bound figure). ``packed``: the
    stream carries only the ``k`` DV_COLS columns of each dv_k (DV_PACKED).

    A group starts at the earliest ``GEN_EXTRA`` cycles plus its tile count after the
    previous group's start (the tile generator); this binds only for one-step groups
    (``k`` = 1: the L groups, and the F groups without a diagonal tile), where
    rtl/README.md's closed formula, written for K >= 2, gives too few cycles."""
    G = la + ACC_LOOP_EXTRA if g is None else g
    PD = opd + lm + G
    t = 0
    last_op = -10 ** 9
    prev = None
    prev_start = -10 ** 9
    muls = 0
    issue = 0
    groups = tile_groups(n, N, lanes, G, k, with_tiles=True)
    packed_cols = (1 << k) - 1 if packed else None  # any k columns: only the count matters
    ready = _group_ready(groups, n, N, padd_mode, in_words, packed_cols)
    t0 = ready[0]
    release = (input_marks(N, n, padd_mode, packed_cols)["last"] // in_words + 2 - t0
               if in_words else -10 ** 9)
    held = 0
    exact = True
    waited = 0
    depth = ob_tiles(lanes, G, ofifo_words)
    for (name, steps, g, _last), rdy in zip(groups, ready, strict=True):
        start = t
        if name in ("D", "F") and prev != name:
            start = max(t, last_op + PD + 1)
        # the generator: binds only for one-step groups (K = 1), S G < G + GEN_EXTRA
        start = max(start, prev_start + len(g) + GEN_EXTRA)
        if rdy - t0 > start:
            waited += rdy - t0 - start
            start = rdy - t0
        if name in ("L", "F") and start < release:
            held += len(g)
            exact = exact and held <= depth
        last_op = start + (steps - 1) * G + len(g) - 1
        t = start + steps * G
        prev_start = start
        issue += steps * G
        mul_steps = 3 if name in ("T", "D") else k
        muls += mul_steps * sum(g)
        prev = name
    return {"compute": last_op + PD + 2, "muls": muls, "issue": issue, "start": t0,
            "input_bound": waited, "exact": exact}


def _group_ready(groups, n: int, N: int, padd_mode: int, in_words: int | None,
                 packed_cols: int | None) -> list[int]:
    """Per group the cycle (after the input's first beat) it may start at the earliest."""
    if not in_words:
        return [0] * len(groups)
    marks = input_marks(N, n, padd_mode, packed_cols)
    last = marks["last"] // in_words + 2
    ready = []
    for name, _steps, _g, tile in groups:
        if name != "L":
            ready.append(last)
            continue
        feat, col_end = tile
        word = marks["record_end"][feat]
        if feat == 0:
            word = max(word, marks["pv_col_end"][min(col_end, N) - 1])
        ready.append(word // in_words + 2)
    return ready


def cycle_budget(N: int, n: int, padd_mode: int, lanes: int,
                 words_per_beat: int = DEFAULT_OUT_WORDS) -> int:
    """Cycles one wait of a job may take before it counts as stuck: four times the beats
    moved plus the multiplications per lane (a backstop far above compute_model)."""
    lanes = max(lanes, 1)
    return 4 * (in_words(N, n, padd_mode) + out_beats(N, n, words_per_beat)
                + multiplications_issued(N, n) // lanes) + 20_000


def ideal_cycles(multiplications: int, lanes: int, N: int, n: int, padd_mode: int,
                 words_per_beat: int = DEFAULT_OUT_WORDS,
                 in_words_per_beat: int = DEFAULT_IN_WORDS) -> tuple[int, int]:
    """(compute, total) cycles of docs/design.md §4's lower bound: ceil(mults / lanes)
    compute cycles; the inputs streamed in first, the output overlapping the compute."""
    compute = math.ceil(multiplications / lanes)
    beats_in = in_beats(N, n, padd_mode, in_words_per_beat)
    return compute, beats_in + max(compute, out_beats(N, n, words_per_beat))


# -- stream layouts ---------------------------------------------------------------------------

def input_words(P: np.ndarray, dydxv: np.ndarray, dydhd: np.ndarray,
                padd: np.ndarray, packed_cols: int | None = None) -> np.ndarray:
    """The input stream of a job (rtl/README.md, Input stream): the shared Padd
    (row-major), feature record 0, Pv column by column, feature records 1..n-1; a record
    is dv_k and dd_k column by column, then (per-feature mode) Padd_k row-major.
    ``packed_cols``: a packed stream (DV_PACKED) with only these dv columns."""
    n = dydxv.shape[0]
    padd = np.asarray(padd)
    dv = np.asarray(dydxv)
    if packed_cols is not None:
        dv = dv[:, :, [j for j in range(CAMERA_STATE) if packed_cols >> j & 1]]
    parts = [dv.transpose(0, 2, 1).reshape(n, -1),
             dydhd.transpose(0, 2, 1).reshape(n, DD_WORDS)]
    head = np.empty(0)
    if padd.ndim == 3:
        parts.append(padd.reshape(n, PADD_WORDS))
    else:
        head = padd.ravel()
    records = np.concatenate(parts, axis=1)
    pv = P[:CAMERA_STATE].T.ravel()  # column-major
    return np.concatenate([head, records[0], pv, records[1:].ravel()]).astype(
        np.float64, copy=False)


@functools.lru_cache(maxsize=8)
def output_map(N: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Flat positions (lower, mirror) in the (N+6n)^2 matrix of each output word,
    in stream order."""
    D = N + 6 * n
    # L_k blocks column by column: word (k, c, i) -> row N + 6k + i, column c
    k, c, i = np.meshgrid(np.arange(n), np.arange(N), np.arange(6), indexing="ij")
    l_rows = (N + 6 * k + i).ravel()
    l_cols = c.ravel()
    # F blocks: pairs (k, j <= k) row-major, inside each (l, i), i >= l on the diagonal
    K, J = np.tril_indices(n)
    ll, ii = np.meshgrid(np.arange(6), np.arange(6), indexing="ij")
    ll, ii = ll.ravel(), ii.ravel()
    keep = ~((K == J)[:, None] & (ii < ll)[None, :])
    f_rows = (N + 6 * K[:, None] + ii[None, :])[keep]
    f_cols = (N + 6 * J[:, None] + ll[None, :])[keep]
    rows = np.concatenate([l_rows, f_rows])
    cols = np.concatenate([l_cols, f_cols])
    lower = rows * D + cols
    mirror = cols * D + rows
    lower.setflags(write=False)
    mirror.setflags(write=False)
    return lower, mirror


def output_words(augmented: np.ndarray, N: int, n: int) -> np.ndarray:
    """The output stream the engine sends for a job whose result is ``augmented``."""
    lower, _ = output_map(N, n)
    return augmented.reshape(-1)[lower]


def result_matrix(P: np.ndarray, n: int) -> np.ndarray:
    """The (N + 6n)^2 result matrix of a job with the prior P in its top-left block, for
    ``assemble(out=...)``: a numpy view of an ``array.array('d')``, which a ROS float64[]
    field takes as it is (``cov_accel_node.conversions.to_float64_array`` hands the
    buffer on without a copy). The Coprocessor makes it while the simulator computes."""
    N = P.shape[0]
    D = N + 6 * n
    out = np.frombuffer(array.array("d", [0.0]) * (D * D), dtype=np.float64).reshape(D, D)
    out[:N, :N] = P
    return out


def assemble(P: np.ndarray, n: int, words: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """The augmented covariance from the prior and the engine's output words
    (ValueError when their number does not fit N and n). ``out``: a ``result_matrix``
    of this job (P already in it) to fill instead of a new matrix."""
    N = P.shape[0]
    D = N + 6 * n
    lower, mirror = output_map(N, n)
    if len(words) != len(lower):
        raise ValueError(f"{len(words)} result words; N = {N}, n = {n} need {len(lower)}")
    if out is None:
        out = np.empty((D, D), dtype=np.float64)
        out[:N, :N] = P
    elif out.shape != (D, D) or out.dtype != np.float64:
        raise ValueError(f"out is a {out.shape} {out.dtype} matrix; N = {N}, n = {n} need "
                         f"({D}, {D}) float64")
    flat = out.reshape(-1)
    flat[lower] = words
    flat[mirror] = words
    return out
