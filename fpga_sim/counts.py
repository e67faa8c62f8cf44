"""Multiplication counts of docs/design.md §2: conventional J P J', the paper's reduced
form (its Figure 9) and ours (no redundant P dv', lower triangle only)."""

from __future__ import annotations

from fpga_sim.shapes import FEATURE_DIM, MEASUREMENT_DIM


def conventional_multiplications(n: int, state_dim: int = 13) -> int:
    """J P J' per feature k (from 1): a*b*b + a*a*b with J a x b."""
    total = 0
    for k in range(1, n + 1):
        a = state_dim + FEATURE_DIM * k  # rows of J
        b = state_dim + FEATURE_DIM * (k - 1) + MEASUREMENT_DIM  # columns of J
        total += a * b * b + a * a * b
    return total


def paper_multiplications(n: int, state_dim: int = 13) -> int:
    """The paper's Figure 9: (1014 + 1014 + 54 + 108 + 468 n) n for N = 13.

    1014 = 78 N is dv P and again P dv'; 54 and 108 are dd Padd and (dd Padd) dd';
    468 n is every 6x6 block dv P_vv dv' of the feature against all features.
    For N != 13 the two 1014 terms scale as 78 N.
    """
    return (2 * 78 * state_dim + 54 + 108 + 468 * n) * n


def our_multiplications(n: int, state_dim: int = 13) -> int:
    """78 N n + 468 n(n+1)/2 + 162 n: L_k once, F_kj for k >= j, D_k."""
    return 78 * state_dim * n + 468 * n * (n + 1) // 2 + 162 * n
