"""One ComputeCovariance request, end to end, without any ROS plumbing:
validate, compute on the backend, check the result, fill the response and the
``AccelTiming`` record. Nothing raised inside escapes: every failure becomes
``success = false`` with a sentence for the caller.
"""

from __future__ import annotations

import math
import time

import numpy as np
from cov_accel_msgs.msg import AccelTiming

from cov_accel_node.backends import Backend, BackendError
from cov_accel_node.conversions import as_numpy, to_float64_array
from fpga_sim import Limits, ValidationError, conventional_augment, validate_request
from fpga_sim.engine_format import ALL_COLS


def _first_non_finite(matrix: np.ndarray) -> str:
    flat = int(np.flatnonzero(~np.isfinite(matrix.reshape(-1)))[0])
    row, col = divmod(flat, matrix.shape[1])
    return f"{float(matrix.reshape(-1)[flat])!r} at row {row}, column {col}"


def _all_finite(matrix: np.ndarray) -> bool:
    """True when every value is finite: one read-only pass (NaN and inf reach the sum),
    the exact test only when the sum is not finite (a value is not, or it overflowed)."""
    with np.errstate(over="ignore", invalid="ignore"):
        if np.isfinite(np.sum(matrix)):
            return True
    return bool(np.isfinite(matrix).all())


class RequestHandler:
    """Turns requests into responses on one backend. Thread-safe if the backend is."""

    def __init__(self, backend: Backend, limits: Limits, validate: bool = False):
        self.backend = backend
        self.limits = limits
        self.validate = validate

    def handle(self, request, response, request_id: int) -> AccelTiming:
        """Fill ``response`` for ``request``; return the timing record (header
        stamp left for the caller)."""
        start = time.perf_counter()
        timing = self._new_timing(request, request_id)
        try:
            message = self._compute(request, response, timing)
        except Exception as exc:  # never let a bug take the callback down
            message = f"internal error in the {self.backend.name} backend: {exc!r}"
        if message:
            self._fail(response, message)
        else:
            response.success = True
            response.message = ""
        timing.success = response.success
        timing.service_wall_s = time.perf_counter() - start
        return timing

    def refuse(self, request, response, request_id: int, message: str) -> AccelTiming:
        """Fill ``response`` as a refusal with ``message`` without looking at the request's
        data (the node's queue is full, or it is stopping); the timing record."""
        timing = self._new_timing(request, request_id)
        self._fail(response, message)
        timing.success = False
        timing.service_wall_s = 0.0
        return timing

    def _new_timing(self, request, request_id: int) -> AccelTiming:
        timing = AccelTiming()
        timing.header.frame_id = request.header.frame_id
        timing.request_id = int(request_id)
        timing.backend = self.backend.name
        timing.num_features = int(request.num_features)
        timing.state_dim_in = int(request.state_dim)
        timing.lanes = self.backend.lanes
        timing.clock_hz = self.backend.clock_hz
        timing.clock_source = self.backend.clock_source
        timing.max_abs_error = math.nan
        return timing

    @staticmethod
    def _fail(response, message: str) -> None:
        response.success = False
        response.message = message
        response.state_dim = 0
        response.p = to_float64_array(())

    def _compute(self, request, response, timing: AccelTiming) -> str:
        """Returns the failure sentence, or "" on success."""
        try:
            job = validate_request(int(request.state_dim), as_numpy(request.p),
                                   int(request.num_features), as_numpy(request.dydxv),
                                   as_numpy(request.dydhd), as_numpy(request.padd),
                                   limits=self.limits)
        except ValidationError as exc:
            return str(exc)
        try:
            result = self.backend.compute(job)
        except ValidationError as exc:
            return str(exc)
        except BackendError as exc:
            return f"the {self.backend.name} backend failed: {exc}"
        timing.backend_wall_s = result.backend_wall_s
        timing.compute_cycles = result.compute_cycles
        timing.total_cycles = result.total_cycles
        timing.multiplications = result.multiplications
        timing.lanes = result.lanes
        timing.fpga_time_s = result.fpga_time_s
        timing.link_time_s = result.link_time_s
        timing.device_time_s = result.device_time_s
        timing.dv_cols = result.dv_cols & ALL_COLS  # the columns the engine computed
        timing.dv_cols_skipped = result.skipped_columns
        covariance = result.covariance
        if covariance.shape != (job.output_dim, job.output_dim):
            return (f"the {self.backend.name} backend returned a {covariance.shape} matrix; "
                    f"expected ({job.output_dim}, {job.output_dim}).")
        if not _all_finite(covariance):
            return ("the augmented covariance is not finite "
                    f"({_first_non_finite(covariance)}): the inputs overflow float64; "
                    "scale P, dydxv, dydhd or padd down.")
        if self.validate:
            reference = conventional_augment(job.P, job.dydxv, job.dydhd, job.padd)
            timing.max_abs_error = float(np.max(np.abs(covariance - reference)))
        response.state_dim = job.output_dim
        response.p = to_float64_array(covariance)
        return ""
