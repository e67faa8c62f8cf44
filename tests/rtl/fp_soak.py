"""Operand generators, reference models and the soak run for rtl/fp_mul.v and rtl/fp_add.v.

Used three ways:

* imported by ``cocotb_fp_units.py`` (vectors and checking inside the simulator),
* imported by ``test_fp_units.py`` (pytest: builds, runs),
* as a script: ``python tests/rtl/fp_soak.py --count 1000000`` streams COUNT vectors
  (all directed corner cases, the rest mixed random) per operation and format through
  ``tests/rtl/tb_fp_stream.v`` and compares every result bit for bit against numpy and
  Berkeley SoftFloat (softfloatpy).
  Exits non-zero on any mismatch.

Reference rules: non-NaN results must equal numpy's and SoftFloat's bits exactly. For
NaN results numpy (x86) propagates an input payload, so against numpy only "is NaN" is
compared, while the RTL must output the canonical quiet NaN (0x7FF8000000000000 /
0x7FC00000). softfloatpy's build returns exactly that canonical NaN for every NaN result
(checked at start-up by ``check_softfloat_nan``), so against SoftFloat all bits are
compared.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import softfloatpy as sf

REPO = Path(__file__).resolve().parents[2]
RTL = REPO / "rtl"
TESTS = Path(__file__).resolve().parent
BUILD = REPO / "build" / "sim"

OPS = ("mul", "add")


@dataclass(frozen=True)
class Fmt:
    name: str
    exp_w: int
    frac_w: int
    ftype: type
    utype: type

    @property
    def width(self) -> int:
        return 1 + self.exp_w + self.frac_w

    @property
    def bias(self) -> int:
        return (1 << (self.exp_w - 1)) - 1

    @property
    def emax(self) -> int:  # all-ones exponent field
        return (1 << self.exp_w) - 1

    @property
    def qnan(self) -> int:
        return (self.emax << self.frac_w) | (1 << (self.frac_w - 1))

    @property
    def sign(self) -> int:
        return 1 << (self.width - 1)

    @property
    def params(self) -> dict[str, int]:
        return {"EXP_W": self.exp_w, "FRAC_W": self.frac_w}


FORMATS = {
    "b64": Fmt("b64", 11, 52, np.float64, np.uint64),
    "b32": Fmt("b32", 8, 23, np.float32, np.uint32),
}


# ---------------------------------------------------------------------------
# Operand generation
# ---------------------------------------------------------------------------
def _pack(f: Fmt, s, e, m) -> np.ndarray:
    """Assemble encodings from sign (0/1), exponent field and fraction arrays."""
    s = np.asarray(s, dtype=np.uint64)
    e = np.asarray(e, dtype=np.uint64)
    m = np.asarray(m, dtype=np.uint64)
    word = (s << np.uint64(f.width - 1)) | (e << np.uint64(f.frac_w)) | m
    return word.astype(f.utype)


def _frac(f: Fmt, rng, n) -> np.ndarray:
    return rng.integers(0, 1 << f.frac_w, n, dtype=np.uint64)


def _bits(f: Fmt, rng, n) -> np.ndarray:
    return rng.integers(0, 1 << f.width, n, dtype=np.uint64).astype(f.utype)


def special_values(f: Fmt) -> list[int]:
    """Zeros, infinities, NaNs, boundaries and their 1-ulp neighbours (both signs)."""
    fw, emax = f.frac_w, f.emax
    one = f.bias << fw
    pos = [
        0,                                    # +0
        1,                                    # min subnormal
        2, 3,
        (1 << (fw - 1)),                      # subnormal, half of min normal
        (1 << fw) - 1,                        # max subnormal
        (1 << fw) - 2,
        1 << fw,                              # min normal
        (1 << fw) + 1,
        (2 << fw) - 1,
        ((emax - 1) << fw) | ((1 << fw) - 1),  # max normal
        ((emax - 1) << fw) | ((1 << fw) - 2),
        (emax - 1) << fw,                     # largest power of two
        one,                                  # 1.0
        one + 1,                              # 1 + ulp
        one - 1,                              # 1 - ulp/2
        one + (1 << fw),                      # 2.0
        one - (1 << fw),                      # 0.5
        one | (1 << (fw - 1)),                # 1.5
        (f.bias + fw) << fw,                  # 2^frac_w (ulp 1)
        (f.bias - fw) << fw,                  # 2^-frac_w
        emax << fw,                           # inf
        f.qnan,                               # canonical quiet NaN
        f.qnan | 0x5A5,                       # quiet NaN with payload
        (emax << fw) | 1,                     # signalling NaN
        (emax << fw) | ((1 << (fw - 1)) - 1),  # signalling NaN, full payload
        (emax << fw) | ((1 << fw) - 1),       # quiet NaN, all ones
    ]
    return pos + [v | f.sign for v in pos]


def directed_vectors(f: Fmt, op: str) -> tuple[np.ndarray, np.ndarray]:
    """All pairs of special values plus hand-built rounding / range corner cases."""
    sv = np.array(special_values(f), dtype=np.uint64)
    a = np.repeat(sv, len(sv))
    b = np.tile(sv, len(sv))
    fw, bias, emax = f.frac_w, f.bias, f.emax
    one = bias << fw
    maxn = ((emax - 1) << fw) | ((1 << fw) - 1)
    extra: list[tuple[int, int]] = []
    if op == "mul":
        half = (bias - 1) << fw
        extra += [
            (1, half),                          # min_sub * 0.5: tie -> 0 (even)
            (1, half | (1 << (fw - 1))),        # * 0.75 -> min_sub
            (1, one | (1 << (fw - 1))),         # * 1.5: tie -> 2 * min_sub
            (3, half),                          # 1.5 * min_sub: tie -> 2
            (5, half),                          # 2.5: tie -> 2
            ((1 << fw) - 1, half),              # max_sub / 2
            (1 << fw, half),                    # min_normal / 2: exact subnormal
            ((1 << fw) + 1, half),              # tie in the subnormal range
            (1 << fw, (one - 1)),               # min_normal * (1 - ulp/2)
            ((1 << fw) | ((1 << fw) - 1), half),  # rounds up to min normal
            (maxn, one + (1 << fw)),            # overflow
            (maxn, one + 1),                    # max * (1 + ulp): overflow by rounding
            (maxn, one - 1),
            ((emax - 1) << fw, one + (1 << fw)),  # 2^emax: overflow, exact
            (1, 1),                             # underflow to zero
            (1, (emax - 1) << fw),              # min_sub * 2^emax
            (1, maxn),
            # (1 + ulp)^2 = 1 + 2 ulp + ulp^2 scaled to e0 = 0: a tie at the guard bit
            # whose only sticky bit is the one shifted out by the subnormal right shift
            ((((bias - 1) // 2) << fw) | 1, ((bias - 1 - (bias - 1) // 2) << fw) | 1),
        ]
    else:
        ulp_half_of_max = (emax - 1 - fw - 1) << fw   # 2^(emax_unbiased - fw - 1)
        extra += [
            (maxn, ulp_half_of_max),             # max + ulp/2: tie, odd -> inf
            (maxn, ulp_half_of_max - 1),         # just below the tie -> max
            (maxn, maxn),                        # overflow
            (maxn, maxn | f.sign),               # exactly +0
            (1 << fw, 1 | f.sign),               # min_normal - min_sub -> max_sub
            ((1 << fw) - 1, 1),                  # max_sub + min_sub -> min_normal
            ((1 << fw) + 1, (1 << fw) | f.sign),  # -> min_sub
            (one, 1),                            # 1 + tiny: sticky only
            (one, 1 | f.sign),                   # 1 - tiny -> 1
            (one, ((bias - fw - 1) << fw)),      # 1 + ulp/2: tie -> 1
            (one + 1, ((bias - fw - 1) << fw)),  # (1+ulp) + ulp/2: tie -> 1+2ulp
            (one, ((bias - fw - 1) << fw) | 1),  # just above the tie
            (one, ((bias - fw - 2) << fw) | ((1 << fw) - 1)),  # just below the tie
            (one, ((bias - fw - 1) << fw) | f.sign),  # 1 - ulp/2 (exact)
            (one, ((bias - fw - 2) << fw) | f.sign),  # 1 - ulp/4: tie -> 1
            (one, (one - 1) | f.sign),           # 1 - (1 - ulp/2): exact, normalise
        ]
    ea = np.array([x for x, _ in extra], dtype=np.uint64)
    eb = np.array([y for _, y in extra], dtype=np.uint64)
    # both operand orders and all sign combinations of the hand-built cases
    sign = np.uint64(f.sign)
    xs = [ea, ea ^ sign, ea, ea ^ sign]
    ys = [eb, eb, eb ^ sign, eb ^ sign]
    ca = np.concatenate([a] + xs + ys)
    cb = np.concatenate([b] + ys + xs)
    return ca.astype(f.utype), cb.astype(f.utype)


def _similar_normals(f: Fmt, rng, n, spread=3):
    e = rng.integers(1 + spread, f.emax - 1 - spread, n)
    d = rng.integers(-spread, spread + 1, n)
    a = _pack(f, rng.integers(0, 2, n), e, _frac(f, rng, n))
    b = _pack(f, rng.integers(0, 2, n), e + d, _frac(f, rng, n))
    return a, b


def _mul_product_range(f: Fmt, rng, n, lo, hi):
    """Normal operands whose exact product exponent lies in [lo, hi] (unbiased)."""
    ea = rng.integers(1, f.emax - 1, n)
    target = rng.integers(lo, hi + 1, n) + f.bias
    eb = target - ea + f.bias
    ok = (eb >= 1) & (eb <= f.emax - 1)
    ea, eb = ea[ok], eb[ok]
    m = len(ea)
    a = _pack(f, rng.integers(0, 2, m), ea, _frac(f, rng, m))
    b = _pack(f, rng.integers(0, 2, m), eb, _frac(f, rng, m))
    return a, b


def _subnormal_mixed(f: Fmt, rng, n):
    """One subnormal operand, the other anything finite-ish (both orders)."""
    sub = _pack(f, rng.integers(0, 2, n), 0, _frac(f, rng, n))
    kind = rng.integers(0, 3, n)
    other_sub = _pack(f, rng.integers(0, 2, n), 0, _frac(f, rng, n))
    other_small = _pack(f, rng.integers(0, 2, n), rng.integers(1, f.frac_w + 3, n),
                         _frac(f, rng, n))
    other_big = _pack(f, rng.integers(0, 2, n),
                      rng.integers(f.bias, f.emax - 1, n), _frac(f, rng, n))
    other = np.where(kind == 0, other_sub, np.where(kind == 1, other_small, other_big))
    swap = rng.integers(0, 2, n).astype(bool)
    return np.where(swap, other, sub), np.where(swap, sub, other)


def _odd_significand(rng, n, nbits):
    """Random odd integers with exactly nbits bits (2 <= nbits <= 62), as uint64."""
    top = np.left_shift(np.uint64(1), (np.asarray(nbits) - 1).astype(np.uint64))
    r = rng.integers(0, 1 << 62, n, dtype=np.uint64) & (top - np.uint64(1))
    return top | r | np.uint64(1)


def _to_float_int(f: Fmt, m, e):
    """Float m * 2^e, exact for m < 2^(frac_w + 1) and a normal result."""
    with np.errstate(all="ignore"):
        return np.ldexp(m.astype(f.ftype), e.astype(np.int32)).astype(f.ftype).view(f.utype)


def _signs(f: Fmt, rng, n):
    return rng.integers(0, 2, n).astype(f.utype) << f.utype(f.width - 1)


def _tail_bits(rng, n):
    """Bits below the rounding point: 1 (an exact tie for an odd product) 40 % of the
    time, else 2..12 (quarter points, 10..01 / 01..1 just above / below a tie)."""
    return np.where(rng.random(n) < 0.4, 1, rng.integers(2, 13, n))


def _mul_ties(f: Fmt, rng, n):
    """Products of odd integers with a short exact tail below the rounding point, in
    the normal range and in the subnormal range (where the rounding point moves up
    with the exponent)."""
    man = f.frac_w + 1
    lo = rng.random(n) < 0.3                            # subnormal / underflow results
    want = man + _tail_bits(rng, n)                     # product bit length (+0/+1)
    na = np.where(lo, rng.integers(2, man // 2 + 1, n), rng.integers(2, man + 1, n))
    nb = np.where(lo, rng.integers(2, man // 2 + 1, n), np.clip(want + 1 - na, 2, man))
    ma = _odd_significand(rng, n, na)
    mb = _odd_significand(rng, n, nb)
    plen = np.array([(x * z).bit_length() for x, z in zip(ma.tolist(), mb.tolist(),
                                                          strict=True)])
    emin = 1 - f.bias - f.frac_w                         # exponent of the min subnormal
    # subnormal: precision is pe - emin + 1 bits, so pe = plen - tail + emin - 1
    pe = np.where(lo, plen - _tail_bits(rng, n) + emin - 1, rng.integers(-30, 31, n))
    ua = pe // 2 + rng.integers(-10, 11, n)              # operands stay normal: exact
    ub = pe - ua
    a = _to_float_int(f, ma, ua - (na - 1))
    # product leading bit: (plen - 1) + (ua - na + 1) + eb_lsb = pe
    b = _to_float_int(f, mb, ub - plen + na)
    return a ^ _signs(f, rng, n), b ^ _signs(f, rng, n)


def _sparse_frac(f: Fmt, rng, n, max_bits=3):
    """Fractions with 0..max_bits set bits at random positions (or all-ones tails)."""
    m = np.zeros(n, dtype=np.uint64)
    for _ in range(max_bits):
        pos = rng.integers(0, f.frac_w, n).astype(np.uint64)
        m |= np.where(rng.random(n) < 0.6, np.uint64(1) << pos, np.uint64(0))
    ones = (np.uint64(1) << rng.integers(0, f.frac_w, n).astype(np.uint64)) - np.uint64(1)
    m = np.where(rng.random(n) < 0.15, ones ^ m, m)
    return m & np.uint64((1 << f.frac_w) - 1)


def _mul_sparse(f: Fmt, rng, n):
    """Sparse significands (1 + 2^-i + 2^-j ...): products made of bit clusters with
    long zero runs between them, so ties plus far-away sticky bits occur, including
    after the right shift into the subnormal range (bits shifted out of the window)."""
    emin = 1 - f.bias - f.frac_w
    lo = rng.random(n) < 0.5
    pe = np.where(lo, rng.integers(emin - 2, emin + f.frac_w + 3, n) + f.bias,
                  rng.integers(-40, 41, n) + f.bias)          # biased product exponent
    ea = pe // 2 + rng.integers(-20, 21, n) + (f.bias + 1) // 2
    eb = pe - ea + f.bias
    ea, eb = np.clip(ea, 1, f.emax - 1), np.clip(eb, 0, f.emax - 1)
    a = _pack(f, rng.integers(0, 2, n), ea, _sparse_frac(f, rng, n))
    b = _pack(f, rng.integers(0, 2, n), eb, _sparse_frac(f, rng, n))
    swap = rng.random(n) < 0.5
    return np.where(swap, b, a), np.where(swap, a, b)


def _add_sparse(f: Fmt, rng, n):
    """Sparse significands over all exponent differences: the shifted-out part of the
    smaller operand is a lone bit / cluster at any distance below the guard bit."""
    d = rng.integers(0, f.frac_w + 8, n)
    ea = rng.integers(d + 1, f.emax - 1)
    low_edge = rng.random(n) < 0.2
    ea = np.where(low_edge, d + 1, ea)
    eb = ea - d
    eb = np.where(low_edge & (rng.random(n) < 0.5), 0, eb)
    a = _pack(f, rng.integers(0, 2, n), ea, _sparse_frac(f, rng, n))
    b = _pack(f, rng.integers(0, 2, n), eb, _sparse_frac(f, rng, n))
    swap = rng.random(n) < 0.5
    return np.where(swap, b, a), np.where(swap, a, b)


def _add_near_overflow(f: Fmt, rng, n):
    """Large same-sign operands: sums that round to max normal or overflow."""
    e = rng.integers(f.emax - 3, f.emax, n)
    s = rng.integers(0, 2, n)
    fa = (1 << f.frac_w) - 1 - rng.integers(0, 1 << 8, n).astype(np.uint64)
    a = _pack(f, s, e, np.where(rng.random(n) < 0.5, fa, _frac(f, rng, n)))
    b = _pack(f, s, rng.integers(f.emax - f.frac_w - 4, f.emax, n), _frac(f, rng, n))
    return a, b


def _add_ties(f: Fmt, rng, n):
    """Addends whose bits below the larger operand's ulp are 10..0 (tie), 01..1, 10..01
    or 0..01; both effective add and subtract; some pairs in the subnormal range."""
    fw = f.frac_w
    d = rng.integers(1, fw + 4, n)                      # exponent difference
    ea = rng.integers(d + 1, f.emax - 1)
    eb = ea - d
    fa = _frac(f, rng, n)
    fb = _frac(f, rng, n)
    dd = np.minimum(d, fw).astype(np.uint64)
    one = np.uint64(1)
    low_mask = (one << dd) - one
    half = one << (dd - one)
    pat = rng.integers(0, 4, n)
    low = np.select([pat == 0, pat == 1, pat == 2], [half, half - one, half | one], one)
    fb = (fb & ~low_mask) | (low & low_mask)
    # move some pairs down so the smaller one sits in the lowest binade or is subnormal
    low_edge = rng.random(n) < 0.2
    ea = np.where(low_edge, 1 + d, ea)
    eb = np.where(low_edge, np.where(rng.random(n) < 0.5, 0, 1), eb)
    a = _pack(f, rng.integers(0, 2, n), ea, fa)
    b = _pack(f, rng.integers(0, 2, n), eb, fb)
    swap = rng.integers(0, 2, n).astype(bool)
    return np.where(swap, b, a), np.where(swap, a, b)


def _cancellation(f: Fmt, rng, n):
    """a ~ -b: equal exponents or off by one, magnitudes a few ulps apart."""
    a = _bits(f, rng, n) & f.utype(f.sign - 1)
    e = (a >> f.utype(f.frac_w)).astype(np.int64)
    a = np.where((e == f.emax) | (e == 0), a ^ f.utype(1 << (f.width - 2)), a)
    delta = rng.integers(-(1 << 12), 1 << 12, n)
    delta = np.where(rng.random(n) < 0.5, rng.integers(-4, 5, n), delta)
    mag = (a.astype(np.int64) + delta).clip(0, (f.emax << f.frac_w) - 1)
    b = mag.astype(np.uint64).astype(f.utype) ^ f.utype(f.sign)
    s = _signs(f, rng, n)
    return a ^ s, b ^ s


def _near_boundaries(f: Fmt, rng, n):
    """Operands drawn from a few ulps around the special values."""
    sv = np.array(special_values(f), dtype=np.uint64)
    # uint64 wrap-around plus the mask give modular +-3 on the encodings
    pick_a = sv[rng.integers(0, len(sv), n)] + rng.integers(-3, 4, n).astype(np.uint64)
    pick_b = sv[rng.integers(0, len(sv), n)] + rng.integers(-3, 4, n).astype(np.uint64)
    mask = np.uint64((1 << f.width) - 1)
    return (pick_a & mask).astype(f.utype), (pick_b & mask).astype(f.utype)


def random_vectors(f: Fmt, op: str, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """COUNT operand pairs drawn from a fixed mix of generators, shuffled."""
    if count <= 0:
        return np.zeros(0, dtype=f.utype), np.zeros(0, dtype=f.utype)
    rng = np.random.default_rng(seed)
    if op == "mul":
        mix = [
            (0.15, lambda n: (_bits(f, rng, n), _bits(f, rng, n))),
            (0.12, lambda n: _similar_normals(f, rng, n)),
            (0.13, lambda n: _mul_ties(f, rng, n)),
            (0.10, lambda n: _mul_sparse(f, rng, n)),
            (0.13, lambda n: _mul_product_range(f, rng, n, -f.bias - f.frac_w - 3,
                                                -f.bias + 2)),      # subnormal / zero
            (0.08, lambda n: _mul_product_range(f, rng, n, f.bias - 2, f.bias + 2)),
            (0.14, lambda n: _subnormal_mixed(f, rng, n)),
            (0.10, lambda n: _near_boundaries(f, rng, n)),
        ]
    else:
        mix = [
            (0.15, lambda n: (_bits(f, rng, n), _bits(f, rng, n))),
            (0.10, lambda n: _similar_normals(f, rng, n)),
            (0.05, lambda n: _similar_normals(f, rng, n, spread=1)),
            (0.20, lambda n: _cancellation(f, rng, n)),
            (0.18, lambda n: _add_ties(f, rng, n)),
            (0.07, lambda n: _add_sparse(f, rng, n)),
            (0.03, lambda n: _add_near_overflow(f, rng, n)),
            (0.14, lambda n: _subnormal_mixed(f, rng, n)),
            (0.10, lambda n: _near_boundaries(f, rng, n)),
        ]
    parts_a, parts_b = [], []
    got = 0
    while got < count:
        for w, gen in mix:
            ga, gb = gen(max(1, int(w * count * 1.1)))
            parts_a.append(ga.astype(f.utype))
            parts_b.append(gb.astype(f.utype))
            got += len(ga)
    a = np.concatenate(parts_a)
    b = np.concatenate(parts_b)
    perm = rng.permutation(len(a))[:count]
    return a[perm], b[perm]


# ---------------------------------------------------------------------------
# Reference models and checking
# ---------------------------------------------------------------------------
def ref_numpy(f: Fmt, op: str, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    fa, fb = a.view(f.ftype), b.view(f.ftype)
    with np.errstate(all="ignore"):
        r = fa * fb if op == "mul" else fa + fb
    return r.view(f.utype)


def _sf_funcs(f: Fmt, op: str):
    if f.name == "b64":
        cls, fn = sf.Float64, (sf.f64_mul if op == "mul" else sf.f64_add)
    else:
        cls, fn = sf.Float32, (sf.f32_mul if op == "mul" else sf.f32_add)
    return cls, fn, f.width // 8


def ref_softfloat(f: Fmt, op: str, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Berkeley SoftFloat 3e result bits, round to nearest even."""
    sf.set_rounding_mode(sf.RoundingMode.NEAR_EVEN)
    cls, fn, nbytes = _sf_funcs(f, op)
    frm = cls.from_bytes
    big = np.dtype(f.utype).newbyteorder(">")   # softfloatpy takes big-endian bytes
    ab = a.astype(big).tobytes()
    bb = b.astype(big).tobytes()
    out = bytearray(len(ab))
    for i in range(0, len(ab), nbytes):
        out[i:i + nbytes] = fn(frm(ab[i:i + nbytes]), frm(bb[i:i + nbytes])).to_bytes()
    return np.frombuffer(bytes(out), dtype=big).astype(f.utype)


def check_softfloat_nan() -> None:
    """softfloatpy must return the canonical quiet NaN for every NaN result."""
    for f in FORMATS.values():
        nans = [f.qnan, f.qnan | 7, (f.emax << f.frac_w) | 1, f.sign | f.qnan | 9]
        a = np.array(nans + [f.emax << f.frac_w], dtype=np.uint64).astype(f.utype)
        b = np.array([0] * len(nans) + [f.sign | (f.emax << f.frac_w)],
                     dtype=np.uint64).astype(f.utype)
        got = ref_softfloat(f, "add", a, b)
        if not np.all(got == f.qnan):
            raise RuntimeError(f"softfloatpy NaN is not canonical for {f.name}: {got}")


@dataclass
class Report:
    op: str
    fmt: str
    count: int
    mism_numpy: int
    mism_softfloat: int
    non_canonical_nan: int
    examples: list[str]

    @property
    def ok(self) -> bool:
        return self.mism_numpy == 0 and self.mism_softfloat == 0 and self.non_canonical_nan == 0

    def line(self) -> str:
        return (f"fp_{self.op} {self.fmt}: {self.count} vectors, "
                f"mismatches vs numpy {self.mism_numpy}, vs softfloat {self.mism_softfloat}, "
                f"non-canonical NaN {self.non_canonical_nan}")


def compare(f: Fmt, op: str, a, b, y, max_examples: int = 10) -> Report:
    """Bit-exact comparison of RTL results y against numpy and SoftFloat."""
    a, b, y = (np.asarray(v).astype(f.utype) for v in (a, b, y))
    ref_np = ref_numpy(f, op, a, b)
    ref_sf = ref_softfloat(f, op, a, b)
    np_nan = np.isnan(ref_np.view(f.ftype))
    y_nan = np.isnan(y.view(f.ftype))
    bad_np = np.where(np_nan, ~y_nan, y != ref_np)
    bad_sf = y != ref_sf
    bad_nan = y_nan & (y != f.utype(f.qnan))
    examples = []
    digits = f.width // 4
    for i in np.flatnonzero(bad_np | bad_sf | bad_nan)[:max_examples]:
        examples.append(f"a={int(a[i]):0{digits}x} b={int(b[i]):0{digits}x} "
                        f"rtl={int(y[i]):0{digits}x} numpy={int(ref_np[i]):0{digits}x} "
                        f"softfloat={int(ref_sf[i]):0{digits}x}")
    return Report(op, f.name, len(a), int(bad_np.sum()), int(bad_sf.sum()),
                  int(bad_nan.sum()), examples)


# ---------------------------------------------------------------------------
# Simulation plumbing (cocotb runner + Verilator)
# ---------------------------------------------------------------------------
RTL_SOURCES = ["fp_lzc.v", "fp_round.v", "fp_delay.v", "fp_mul.v", "fp_add.v"]
# Lean builds for a shared 2-core machine. The short CI runs are dominated by
# cocotb, so their C++ is compiled at -O0 (about a third less compile time);
# the soak bench runs a million cycles per build and gets -O1.
BUILD_ARGS = ["--x-assign", "fast", "--x-initial", "fast", "-CFLAGS", "-O1"]
BUILD_ARGS_UNIT = ["--x-assign", "fast", "--x-initial", "fast", "-CFLAGS", "-O0"]


def get_verilator_runner():
    from cocotb_tools import runner as cr
    cr.MAX_PARALLEL_BUILD_JOBS = 1   # shared 2-core machine: one compile at a time
    return cr.get_runner("verilator")


def build_unit(op: str, fmt: str, stream: bool):
    """Build fp_<op> (or tb_fp_stream around it) into build/sim/<name>/, return runner."""
    f = FORMATS[fmt]
    runner = get_verilator_runner()
    sources = [RTL / s for s in RTL_SOURCES]
    params = dict(f.params)
    if stream:
        name, top = f"fp_stream_{op}_{fmt}", "tb_fp_stream"
        sources.append(TESTS / "tb_fp_stream.v")
        params["OP_ADD"] = int(op == "add")
    else:
        name, top = f"fp_{op}_{fmt}", f"fp_{op}"
    build_dir = BUILD / name
    runner.build(sources=sources, includes=[RTL], hdl_toplevel=top, parameters=params,
                 build_args=BUILD_ARGS if stream else BUILD_ARGS_UNIT, build_dir=build_dir,
                 timescale=("1ns", "1ps"),
                 log_file=build_dir / "build.log")
    return runner, top, build_dir


def write_operands(path: Path, f: Fmt, a: np.ndarray, b: np.ndarray) -> None:
    digits = f.width // 4
    with open(path, "w") as fh:
        fh.write("".join(f"{x:0{digits}x} {z:0{digits}x}\n"
                         for x, z in zip(a.tolist(), b.tolist(), strict=True)))


def read_results(path: Path, f: Fmt) -> np.ndarray:
    with open(path) as fh:
        return np.array([int(t, 16) for t in fh.read().split()], dtype=np.uint64).astype(f.utype)


def run_stream(op: str, fmt: str, a: np.ndarray, b: np.ndarray, gaps: bool = True) -> np.ndarray:
    """Stream operand pairs through tb_fp_stream; return the results in order."""
    f = FORMATS[fmt]
    runner, top, build_dir = build_unit(op, fmt, stream=True)
    in_path = build_dir / "operands.hex"
    out_path = build_dir / "results.hex"
    write_operands(in_path, f, a, b)
    out_path.unlink(missing_ok=True)
    sys.path.insert(0, str(TESTS))
    plusargs = [f"+IN={in_path}", f"+OUT={out_path}"] + (["+GAPS"] if gaps else [])
    results_xml = build_dir / "stream_results.xml"
    runner.test(test_module="cocotb_fp_units", hdl_toplevel=top, testcase="stream_file",
                plusargs=plusargs, build_dir=build_dir, test_dir=build_dir,
                extra_env={"FP_STREAM_COUNT": str(len(a))}, results_xml=str(results_xml),
                log_file=build_dir / "stream_sim.log")
    from cocotb_tools.runner import get_results
    _, failed = get_results(results_xml)
    if failed:
        raise RuntimeError(f"stream simulation of fp_{op} {fmt} failed, see {build_dir}")
    y = read_results(out_path, f)
    if len(y) != len(a):
        raise RuntimeError(f"fp_{op} {fmt}: {len(a)} operands in, {len(y)} results out")
    return y


def soak(count: int, seed: int, ops, fmts, gaps: bool = True) -> list[tuple[Report, float]]:
    check_softfloat_nan()
    out = []
    for fmt in fmts:
        f = FORMATS[fmt]
        for op in ops:
            t0 = time.monotonic()
            # all directed corner cases first, the rest mixed random, COUNT in total
            da, db = directed_vectors(f, op)
            nd = min(len(da), count)
            ra, rb = random_vectors(f, op, count - nd,
                                    seed + 17 * OPS.index(op) + (fmt == "b32"))
            a, b = np.concatenate([da[:nd], ra]), np.concatenate([db[:nd], rb])
            t1 = time.monotonic()
            y = run_stream(op, fmt, a, b, gaps=gaps)
            t2 = time.monotonic()
            rep = compare(f, op, a, b, y)
            t3 = time.monotonic()
            dt = t3 - t0
            out.append((rep, dt))
            print(f"{rep.line()}, run time {dt:.1f} s (generate {t1 - t0:.1f}, "
                  f"build + simulate {t2 - t1:.1f}, compare {t3 - t2:.1f})", flush=True)
            for e in rep.examples:
                print("    " + e, flush=True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=1_000_000,
                    help="vectors per operation per format (default 1000000)")
    ap.add_argument("--seed", type=int, default=int(os.environ.get("FP_SEED", "12345")))
    ap.add_argument("--ops", default="mul,add")
    ap.add_argument("--fmts", default="b64,b32")
    ap.add_argument("--no-gaps", action="store_true", help="no in_valid bubbles")
    args = ap.parse_args(argv)
    t0 = time.monotonic()
    res = soak(args.count, args.seed, args.ops.split(","), args.fmts.split(","),
               gaps=not args.no_gaps)
    bad = [r for r, _ in res if not r.ok]
    print(f"total {sum(r.count for r, _ in res)} vectors, {len(bad)} failing op/format, "
          f"{time.monotonic() - t0:.1f} s")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
