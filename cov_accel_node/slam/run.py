"""One SLAM run against a caller of the service (``cov_accel_node.client``): per frame
the EKF asks for its covariance augmentation, and every answer is checked against the
client's own numpy J P J' (BLAS products of the augmentation Jacobian, no code shared
with the node) and, bit for bit, against ``fpga_sim.block_augment`` when the backend is
rtl or golden.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass

import numpy as np

from cov_accel_node.conversions import fill_request, response_matrix
from cov_accel_node.slam.ekf import MonoSlam, SlamConfig
from cov_accel_node.slam.world import World
from fpga_sim.shapes import CAMERA_STATE

REL_TOL = 1e-12  # the client's own J P J' against the answer, relative to max |P|
BIT_EXACT_BACKENDS = ("rtl", "golden")


def own_jpj(P, dydxv, dydhd, padd) -> np.ndarray:
    """The client's own augmentation: J blkdiag(P, Padd_1..Padd_n) J' with BLAS products,
    J = [[I_N, 0], [dv (6n x 13) 0, blkdiag(dd_k)]].

    Block by block, so that the identity rows of J are not multiplied out (that product,
    O(N^3), was most of a full-map frame's host time): the top-left block I P I' is P;
    the new rows J[N:] big J' and the top-right block big[:N] J[N:]' are two BLAS
    products each (the top-right is computed, not mirrored: the answer's upper part is
    checked on its own)."""
    N, n = P.shape[0], dydxv.shape[0]
    padd = np.broadcast_to(np.asarray(padd, dtype=np.float64).reshape(-1, 3, 3), (n, 3, 3))
    J = np.zeros((N + 6 * n, N + 3 * n))
    J[:N, :N] = np.eye(N)
    J[N:, :CAMERA_STATE] = dydxv.reshape(6 * n, CAMERA_STATE)
    big = np.zeros((N + 3 * n, N + 3 * n))
    big[:N, :N] = P
    for k in range(n):
        J[N + 6 * k:N + 6 * k + 6, N + 3 * k:N + 3 * k + 3] = dydhd[k]
        big[N + 3 * k:N + 3 * k + 3, N + 3 * k:N + 3 * k + 3] = padd[k]
    new_rows = J[N:]  # (6n, N + 3n)
    out = np.empty((N + 6 * n, N + 6 * n))
    out[:N, :N] = P
    out[:N, N:] = big[:N] @ new_rows.T
    out[N:] = (new_rows @ big) @ J.T
    return out


@dataclass
class Answer:
    success: bool
    message: str
    covariance: np.ndarray | None
    backend: str
    latency_s: float
    compute_cycles: int = 0
    total_cycles: int = 0
    fpga_time_s: float = 0.0


def make_request(P, dydxv, dydhd, padd, frame_id: str = ""):
    from cov_accel_msgs.srv import ComputeCovariance

    return fill_request(ComputeCovariance.Request(), P, dydxv, dydhd, padd, frame_id)


def answer_of(response, latency_s: float) -> Answer:
    cov = response_matrix(response).copy() if response.success else None
    t = response.timing
    return Answer(bool(response.success), str(response.message), cov, str(t.backend), latency_s,
                  int(t.compute_cycles), int(t.total_cycles), float(t.fpga_time_s))


class ClientBlas:
    """BLAS threads of the client's own numpy work (the EKF, its own J P J', the checks).

    Its products are skinny (N x 2k with k <= 12 re-observed features, 6n x N), where a
    second OpenBLAS thread costs more in hand-offs than it gains, and on a loaded machine
    far more (its J P J' at N = 613: 16 ms on one thread, about 200 ms on two at load
    average 13): ``own()`` runs the client on one thread; ``service()`` gives the
    library's own setting back while the service computes (the golden and conventional
    backends of a direct caller run in this process). Without threadpoolctl both leave
    the library as it is."""

    def __init__(self):
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:
            self._controller = None
            return
        self._controller = ThreadpoolController()
        pools = self._controller.select(user_api="blas").info()
        self._threads = max((p["num_threads"] for p in pools), default=1)

    def own(self):
        if self._controller is None:
            return contextlib.nullcontext()
        return self._controller.limit(limits=1, user_api="blas")

    def service(self):
        if self._controller is None:
            return contextlib.nullcontext()
        return self._controller.limit(limits=self._threads, user_api="blas")


def percentile(values, q) -> float:
    return float(np.percentile(values, q)) if len(values) else float("nan")


def run_slam(config: SlamConfig, caller, rate_hz: float = 0.0, check_golden: bool = True,
             progress=None, on_answer=None, on_frame=None) -> dict:
    """Run the sequence; returns the summary dict. ``on_answer(frame, request, response)``
    is called after each service answer (used by the bag maker), ``on_frame(frame,
    slam, answer)`` at the end of each frame that completed (``answer`` None when the
    frame asked nothing; used for the map output)."""
    from fpga_sim import block_augment

    world = World(config.seed)
    slam = MonoSlam(config, world)
    period = 1.0 / rate_hz if rate_hz and rate_hz > 0 else 0.0
    stats = {"frames": 0, "requests": 0, "failed": 0, "features_initialised": 0,
             "features_deleted": 0, "max_state_dim": slam.state_dim, "max_new_features": 0,
             "max_abs_error": 0.0, "max_rel_error": 0.0, "golden_compared": 0,
             "golden_mismatches": 0, "backends": set(), "updates_used": 0,
             "compute_cycles": 0, "total_cycles": 0, "fpga_time_s": 0.0}
    latencies = []
    failures = []
    blas = ClientBlas()
    with blas.own():  # the client's numpy work on one BLAS thread (ClientBlas)
        next_frame = time.monotonic()
        for frame in range(config.frames):
            slam.frame = frame
            t = frame * config.dt
            truth = world.pose(t)
            if frame > 0:
                slam.predict()
            seen_ids, seen_uv = world.observe(truth, slam.cam)
            stats["updates_used"] += slam.update(seen_ids, seen_uv)
            wanted = config.features_per_frame
            if frame == 0 and config.first_frame_features:
                wanted = config.first_frame_features
            if frame < len(config.schedule):
                wanted = config.schedule[frame]
            before = len(slam.features)
            ids, uv = slam.plan_new_features(seen_ids, seen_uv, wanted)
            stats["features_deleted"] += before - len(slam.features)
            stats["frames"] += 1
            answer = None
            if len(ids):
                y, dydxv, dydhd, padd = slam.initialise(uv)
                P = slam.P
                request = make_request(P, dydxv, dydhd, padd, frame_id=f"frame {frame}")
                stats["requests"] += 1
                try:
                    with blas.service():
                        response, latency = caller.call_request(request)
                except Exception as exc:  # timeout, transport error
                    stats["failed"] += 1
                    failures.append(f"frame {frame}: {exc}")
                    break
                answer = answer_of(response, latency)
                if on_answer is not None:
                    on_answer(frame, request, response)
                latencies.append(latency)
                if not answer.success:
                    stats["failed"] += 1
                    failures.append(f"frame {frame}: {answer.message}")
                    break
                stats["backends"].add(answer.backend)
                stats["compute_cycles"] += answer.compute_cycles
                stats["total_cycles"] += answer.total_cycles
                stats["fpga_time_s"] += answer.fpga_time_s
                mine = own_jpj(P, dydxv, dydhd, padd)
                err = float(np.max(np.abs(answer.covariance - mine)))
                stats["max_abs_error"] = max(stats["max_abs_error"], err)
                stats["max_rel_error"] = max(stats["max_rel_error"],
                                             err / float(np.max(np.abs(mine))))
                if check_golden and answer.backend in BIT_EXACT_BACKENDS:
                    golden = block_augment(P, dydxv, dydhd, padd)
                    stats["golden_compared"] += 1
                    same = np.array_equal(golden.view(np.uint64),
                                          answer.covariance.view(np.uint64))
                    stats["golden_mismatches"] += not same
                slam.adopt(ids, y, answer.covariance)
                stats["features_initialised"] += len(ids)
                stats["max_new_features"] = max(stats["max_new_features"], len(ids))
                stats["max_state_dim"] = max(stats["max_state_dim"], slam.state_dim)
                if progress:
                    progress(f"frame {frame:4d}: N {P.shape[0]:4d} + n {len(ids):2d} -> "
                             f"{slam.state_dim:4d}, {latency * 1e3:8.1f} ms, "
                             f"|answer - own J P J'| {err:.2e}")
            if on_frame is not None:
                on_frame(frame, slam, answer)
            if period:
                next_frame += period
                delay = next_frame - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                else:
                    next_frame = time.monotonic()
    stats["backends"] = sorted(stats["backends"])
    stats["map_features"] = len(slam.features)
    stats["final_state_dim"] = slam.state_dim
    stats["latency_p50_s"] = percentile(latencies, 50)
    stats["latency_p95_s"] = percentile(latencies, 95)
    stats["latency_max_s"] = max(latencies) if latencies else float("nan")
    stats["failures"] = failures
    stats["ok"] = bool(stats["failed"] == 0 and stats["golden_mismatches"] == 0
                       and stats["max_rel_error"] <= REL_TOL and stats["requests"] > 0)
    return stats
