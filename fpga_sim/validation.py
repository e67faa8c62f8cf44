"""The one validation used by every entry point (node, bridge, replay).

Sizes and limits are checked from the declared dimensions and the field lengths
*before* any array is converted or allocated, so a request that claims N = 10^6
costs nothing. Each failure raises ``ValidationError`` with one sentence that
says what is wrong and what was expected.

A state dimension N need not be of the form 13 + 6m: the block form only needs
the 13 camera rows first, and a map may also hold 3-value (XYZ) features, so any
N >= 13 up to the limit is accepted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fpga_sim.shapes import CAMERA_STATE, FEATURE_DIM, MEASUREMENT_DIM, Limits

DV_WORDS = FEATURE_DIM * CAMERA_STATE  # 78 values per dydxv block
DD_WORDS = FEATURE_DIM * MEASUREMENT_DIM  # 18 values per dydhd block
PADD_WORDS = MEASUREMENT_DIM * MEASUREMENT_DIM  # 9 values per Padd


DEFAULT_LIMITS = Limits()


class ValidationError(ValueError):
    """A request that cannot be computed; the message is meant for the caller."""


@dataclass(frozen=True)
class Job:
    """A validated job: float64 arrays in the shapes of docs/design.md §1."""

    P: np.ndarray  # (N, N)
    dydxv: np.ndarray  # (n, 6, 13)
    dydhd: np.ndarray  # (n, 6, 3)
    padd: np.ndarray  # (3, 3) shared or (n, 3, 3) per feature

    @property
    def state_dim(self) -> int:
        return self.P.shape[0]

    @property
    def num_features(self) -> int:
        return self.dydxv.shape[0]

    @property
    def padd_shared(self) -> bool:
        return self.padd.ndim == 2

    @property
    def output_dim(self) -> int:
        return self.state_dim + FEATURE_DIM * self.num_features


def _check_dimensions(state_dim, num_features, limits: Limits) -> tuple[int, int]:
    for name, value in (("state_dim", state_dim), ("num_features", num_features)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ValidationError(f"{name} must be an integer, got {type(value).__name__}.")
    N, n = int(state_dim), int(num_features)
    if n < 1 or n > limits.max_n:
        raise ValidationError(
            f"num_features is {n}; it must be between 1 and {limits.max_n}.")
    if N < CAMERA_STATE or N > limits.max_state:
        raise ValidationError(
            f"state_dim is {N}; it must be between {CAMERA_STATE} (the camera state) "
            f"and {limits.max_state}.")
    return N, n


def _check_length(name: str, actual: int, expected: tuple[int, ...], meaning: str) -> None:
    if actual not in expected:
        wanted = " or ".join(str(e) for e in expected)
        raise ValidationError(f"{name} has {actual} values; expected {wanted} ({meaning}).")


def _as_float_array(name: str, values) -> np.ndarray:
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name} must hold numbers: {exc}.") from None
    return array


def _finite_error(name: str, array: np.ndarray) -> ValidationError | None:
    """The error for the first non-finite value of ``array`` (None if all are finite)."""
    if np.isfinite(array).all():
        return None
    flat = array.reshape(-1)
    bad = int(np.flatnonzero(~np.isfinite(flat))[0])
    return ValidationError(f"{name} holds a non-finite value ({float(flat[bad])!r} at flat "
                           f"index {bad}); all values must be finite.")


def _check_finite(name: str, array: np.ndarray) -> None:
    # max and min propagate NaN and reach +-inf: both finite means every value is (two
    # reductions, no boolean array the size of P)
    if array.size and np.isfinite(array.max()) and np.isfinite(array.min()):
        return
    error = _finite_error(name, array)
    if error is not None:
        raise error


SYMMETRY_BLOCK = 128  # rows per step of _covariance_stats (128 x 613 doubles: in L2)


def _covariance_stats(matrix: np.ndarray) -> tuple[float, float, float]:
    """(max, min, max |matrix - matrix'|) of a square matrix: the extremes in one
    contiguous reduction each, the asymmetry in one sweep of row blocks, each block's
    part of the upper triangle against the mirrored column block: first compared (a
    covariance is usually exactly symmetric, and then its block adds nothing), the
    difference only where they differ, into one buffer (the whole-matrix
    ``matrix - matrix.T`` and its separate reductions made six passes over memory, P of
    a full map is 3 MB; a new temporary per block cost its page faults). max / min are
    NaN or inf when a value is not finite (the asymmetry then means nothing)."""
    size = matrix.shape[0]
    asymmetry = 0.0
    rows_per_block = min(SYMMETRY_BLOCK, size)
    buffer = np.empty((rows_per_block, size))
    same = np.empty((rows_per_block, size), dtype=bool)
    with np.errstate(invalid="ignore", over="ignore"):  # inf - inf: reported as non-finite
        high, low = float(matrix.max()), float(matrix.min())
        for i in range(0, size, SYMMETRY_BLOCK):
            rows = matrix[i:i + SYMMETRY_BLOCK, i:]
            mirrored = matrix[i:, i:i + SYMMETRY_BLOCK].T
            equal = same[:rows.shape[0], :rows.shape[1]]
            if np.equal(rows, mirrored, out=equal).all():
                continue  # x - x is 0 (and +0 - -0 too)
            difference = buffer[:rows.shape[0], :rows.shape[1]]
            np.subtract(rows, mirrored, out=difference)
            asymmetry = max(asymmetry, float(difference.max()), -float(difference.min()))
    return high, low, asymmetry


def _check_covariance(name: str, matrix: np.ndarray, rtol: float,
                      stats: tuple[float, float, float] | None = None) -> None:
    # the values are finite here; ``stats``: _covariance_stats of matrix, if made already
    if matrix.size:
        high, low, asymmetry = _covariance_stats(matrix) if stats is None else stats
        scale = max(high, -low)
    else:
        scale = asymmetry = 0.0
    if asymmetry > rtol * scale:
        raise ValidationError(
            f"{name} is not symmetric: max |{name} - {name}'| is {asymmetry:.3g}, "
            f"more than {rtol:g} times max |{name}| ({scale:.3g}).")
    diagonal = np.diagonal(matrix)
    if (diagonal < 0).any():
        i = int(np.flatnonzero(diagonal < 0)[0])
        raise ValidationError(
            f"{name} has a negative variance on its diagonal ({diagonal[i]:.3g} at index {i}).")


def _check_values(job: Job, limits: Limits) -> Job:
    # P's extremes and asymmetry in one sweep (the finiteness of P follows from them);
    # the errors keep their order: non-finite p, dydxv, dydhd, padd, then P's shape
    p_stats = _covariance_stats(job.P) if job.P.size else None
    if p_stats is not None and not (np.isfinite(p_stats[0]) and np.isfinite(p_stats[1])):
        error = _finite_error("p", job.P)
        if error is not None:
            raise error
    for name, array in (("dydxv", job.dydxv), ("dydhd", job.dydhd), ("padd", job.padd)):
        _check_finite(name, array)
    _check_covariance("P", job.P, limits.symmetry_rtol, p_stats)
    for k, padd in enumerate(job.padd.reshape(-1, MEASUREMENT_DIM, MEASUREMENT_DIM)):
        _check_covariance("Padd" if job.padd_shared else f"Padd[{k}]", padd, limits.symmetry_rtol)
    return job


def validate_request(state_dim, p, num_features, dydxv, dydhd, padd,
                     limits: Limits = DEFAULT_LIMITS) -> Job:
    """Validate the flat fields of a ComputeCovariance request (any sequences of
    numbers: array.array, numpy arrays, lists) and return the shaped job."""
    N, n = _check_dimensions(state_dim, num_features, limits)
    _check_length("p", len(p), (N * N,), f"state_dim^2 for state_dim {N}")
    _check_length("dydxv", len(dydxv), (n * DV_WORDS,), f"num_features x 6 x 13 for {n} features")
    _check_length("dydhd", len(dydhd), (n * DD_WORDS,), f"num_features x 6 x 3 for {n} features")
    _check_length("padd", len(padd), tuple(sorted({PADD_WORDS, n * PADD_WORDS})),
                  "one shared 3x3 or one 3x3 per feature")
    padd_array = _as_float_array("padd", padd)
    padd_shape = (3, 3) if len(padd) == PADD_WORDS else (n, 3, 3)
    job = Job(P=_as_float_array("p", p).reshape(N, N),
              dydxv=_as_float_array("dydxv", dydxv).reshape(n, FEATURE_DIM, CAMERA_STATE),
              dydhd=_as_float_array("dydhd", dydhd).reshape(n, FEATURE_DIM, MEASUREMENT_DIM),
              padd=padd_array.reshape(padd_shape))
    return _check_values(job, limits)


def validate_job(P, dydxv, dydhd, padd, limits: Limits = DEFAULT_LIMITS) -> Job:
    """Validate arrays in the shapes of ``block_augment`` (P (N, N), dydxv (n, 6, 13),
    dydhd (n, 6, 3), padd (3, 3) / (n, 3, 3) or 9 / 9n flat values)."""
    p_shape, dv_shape, dd_shape = np.shape(P), np.shape(dydxv), np.shape(dydhd)
    if len(p_shape) != 2 or p_shape[0] != p_shape[1]:
        raise ValidationError(f"P must be a square matrix, got shape {p_shape}.")
    if len(dv_shape) != 3 or dv_shape[1:] != (FEATURE_DIM, CAMERA_STATE):
        raise ValidationError(f"dydxv must have shape (n, 6, 13), got {dv_shape}.")
    N, n = _check_dimensions(p_shape[0], dv_shape[0], limits)
    if dd_shape != (n, FEATURE_DIM, MEASUREMENT_DIM):
        raise ValidationError(f"dydhd must have shape ({n}, 6, 3), got {dd_shape}.")
    padd_size = int(np.size(padd))
    _check_length("padd", padd_size, tuple(sorted({PADD_WORDS, n * PADD_WORDS})),
                  "one shared 3x3 or one 3x3 per feature")
    padd_shape = (3, 3) if padd_size == PADD_WORDS else (n, 3, 3)
    job = Job(P=_as_float_array("P", P),
              dydxv=_as_float_array("dydxv", dydxv),
              dydhd=_as_float_array("dydhd", dydhd),
              padd=_as_float_array("padd", padd).reshape(padd_shape))
    return _check_values(job, limits)
