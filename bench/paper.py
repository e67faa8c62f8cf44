"""The paper's published figures (Idris et al. 2012), as docs/design.md §2 quotes them,
and the cycle-equivalents the benchmark sets next to ours."""

from __future__ import annotations

from fpga_sim import paper_multiplications

CLOCK_HZ = 125e6  # the paper's Table 3 clock, and the clock our times are modeled at

# Table 3: 64 features, N = 13 (seconds)
TABLE3 = [
    ("GEMM software", 1.0178),
    ("Classical FPGA", 0.4969),
    ("Idris et al.", 0.2403),
    ("Prasanna / Jang", 0.1899),
    ("Reduced multiplication (the paper)", 0.015615),
]
PAPER_64_SECONDS = 0.015615
PAPER_64_CYCLES = round(PAPER_64_SECONDS * CLOCK_HZ)  # 1,951,875

# Figure 13: Spartan-3A DSP 3400A
FIGURE13 = {"device": "Spartan-3A DSP XC3SD3400A", "slices": 4496, "ffs": 8292,
            "luts": 8519, "bram": 21, "dsp48": 9, "fmax_mhz": 133.2}


def paper_cycles(n: int, state_dim: int = 13) -> int:
    """Figure 9's multiplication count at one multiplication per cycle."""
    return paper_multiplications(n, state_dim)
