"""One SLAM run against a caller of the service (``cov_accel_node.client``): per frame
the EKF asks for its covariance augmentation, and every answer is checked against the
client's own numpy J P J' (BLAS products of the augmentation Jacobian, no code shared
with the node) and, bit for bit, against ``fpga_sim.block_augment`` when the backend is
rtl or golden.
"""

from __future__ import annotations

import contextlib
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from cov_accel_node.conversions import as_numpy, fill_request, new_message, response_matrix
from cov_accel_node.slam.ekf import MonoSlam, SlamConfig, prediction_buffer
from cov_accel_node.slam.world import World
from fpga_sim.shapes import CAMERA_STATE

REL_TOL = 1e-12  # the client's own J P J' against the answer, relative to max |P|
BIT_EXACT_BACKENDS = ("rtl", "golden")


def own_jpj(P, dydxv, dydhd, padd) -> np.ndarray:
    """The client's own augmentation: J blkdiag(P, Padd_1..Padd_n) J' with BLAS products,
    J = [[I_N, 0], [R]], R = [dv (6n x 13) 0, blkdiag(dd_k)] the new rows.

    Block by block, so that the identity rows of J are not multiplied out (that product,
    O(N^3), was most of a full-map frame's host time): the top-left block I P I' is P,
    the new rows R big J' are (R big)[:, :N] and (R big) R', the top-right block
    big[:N] R' is computed, not mirrored (the answer's upper part is checked on its own).
    The products skip the columns of R that are zero in every new row (all but the dv
    columns that take part and the 3n dd columns: multiplying them out cost 10 ms at
    N = 613): the same sums without their zero terms."""
    N, n = P.shape[0], dydxv.shape[0]
    padd = np.broadcast_to(np.asarray(padd, dtype=np.float64).reshape(-1, 3, 3), (n, 3, 3))
    R = np.zeros((6 * n, N + 3 * n))
    R[:, :CAMERA_STATE] = dydxv.reshape(6 * n, CAMERA_STATE)
    big = np.zeros((N + 3 * n, N + 3 * n))
    big[:N, :N] = P
    for k in range(n):
        R[6 * k:6 * k + 6, N + 3 * k:N + 3 * k + 3] = dydhd[k]
        big[N + 3 * k:N + 3 * k + 3, N + 3 * k:N + 3 * k + 3] = padd[k]
    cols = np.flatnonzero(np.any(R != 0.0, axis=0))  # R's support
    Rs = R[:, cols]
    R_big = Rs @ big[cols]  # (6n, N + 3n)
    out = np.empty((N + 6 * n, N + 6 * n))
    out[:N, :N] = P
    out[:N, N:] = big[:N, cols] @ Rs.T
    out[N:, :N] = R_big[:, :N]
    out[N:, N:] = R_big[:, cols] @ Rs.T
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

    return fill_request(new_message(ComputeCovariance.Request), P, dydxv, dydhd, padd, frame_id)


def answer_of(response, latency_s: float) -> Answer:
    """The answer of a response; its covariance a read-only view of the response's buffer
    (no copy: the filter never writes into its prior, ``MonoSlam.predict`` makes a new
    one, and the checks read the same buffer while the next request is out)."""
    cov = None
    if response.success:
        cov = response_matrix(response)
        cov.flags.writeable = False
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


@dataclass
class Check:
    """One answer's checks: against the client's own J P J' and bit for bit against
    ``block_augment`` (``golden_same`` None when not compared)."""

    max_abs_error: float
    max_rel_error: float
    golden_same: bool | None
    cpu_s: float = 0.0  # CPU time of the checks (the thread that ran them)


def request_arrays(request):
    """(P, dydxv, dydhd, padd) of a ``ComputeCovariance.Request`` as numpy views of the
    buffers it carries: what was sent, whatever the filter does to its own arrays since."""
    N, n = int(request.state_dim), int(request.num_features)
    P = as_numpy(request.p).reshape(N, N)
    dydxv = as_numpy(request.dydxv).reshape(n, 6, CAMERA_STATE)
    dydhd = as_numpy(request.dydhd).reshape(n, 6, 3)
    padd = as_numpy(request.padd)
    padd = padd.reshape(3, 3) if padd.size == 9 else padd.reshape(n, 3, 3)
    return P, dydxv, dydhd, padd


def check_answer(request, response, golden: bool) -> Check:
    """Check a successful answer against the request it answers: every element against
    the client's own J P J' (``own_jpj``) and, with ``golden``, bit for bit against
    ``fpga_sim.block_augment``. Reads only the request's and the response's buffers."""
    from fpga_sim import block_augment

    cpu = time.thread_time()
    P, dydxv, dydhd, padd = request_arrays(request)
    answer = response_matrix(response)
    mine = own_jpj(P, dydxv, dydhd, padd)
    err = float(np.max(np.abs(answer - mine)))
    same = None
    if golden:
        same = np.array_equal(block_augment(P, dydxv, dydhd, padd).view(np.uint64),
                              answer.view(np.uint64))
    return Check(err, err / float(np.max(np.abs(mine))), same, time.thread_time() - cpu)


def service_out_of_process(caller) -> bool:
    """True when the caller's service computes outside this process's CPU work: a ROS
    service (another process), or a direct caller on the rtl backend (the simulator is a
    child process). Then the checks of one answer overlap the next request."""
    backend = getattr(caller, "backend", None)
    return backend is None or getattr(backend, "name", "") == "rtl"


class _Done:
    """A finished computation with the interface of a ``concurrent.futures.Future``."""

    def __init__(self, value):
        self._value = value

    def result(self):
        return self._value


class _InlineChecks:
    """Runs a check at once, in this thread (the service shares this process's CPU)."""

    def submit(self, fn, *args):
        return _Done(fn(*args))

    def shutdown(self, wait=True):
        pass


def _look_ahead(world: World, slam: MonoSlam, t: float, x: np.ndarray,
                point_ids: list[int] | None, rng_state: dict):
    """The next frame's observation (of the true pose at ``t``), the motion model's
    Jacobians at its camera state and (``point_ids`` given) the first batch of its
    update's measurement model, for the state ``x``, the map features' points
    ``point_ids`` and the random state ``rng_state`` the next frame starts from (copies:
    the filter's own are not read from this thread): none depends on the answer in
    flight."""
    seen = world.observe(world.pose(t), slam.cam)
    ahead = (None if point_ids is None
             else slam.measurements_ahead(x, point_ids, seen[0], rng_state))
    return seen, slam.motion_jacobians(x[:CAMERA_STATE]), ahead


def run_slam(config: SlamConfig, caller, rate_hz: float = 0.0, check_golden: bool = True,
             progress=None, on_answer=None, on_frame=None,
             overlap_checks: bool | None = None) -> dict:
    """Run the sequence; returns the summary dict. ``on_answer(frame, request, response)``
    is called after each service answer (used by the bag maker), ``on_frame(frame,
    slam, answer)`` at the end of each frame that completed (``answer`` None when the
    frame asked nothing; used for the map output).

    ``overlap_checks`` (None: when ``service_out_of_process``): the checks of frame k's
    answer run in a worker thread while frame k + 1's request is out (the service in
    another process uses the other core); the filter adopts an answer before its checks
    end, and a failed check still fails the run (``ok``), one frame later. Every answer
    is checked either way; the summary waits for the last check. With the overlap the
    worker also makes what the next frame needs that does not depend on the answer: the
    prior's ``prediction_buffer`` and the look-ahead (observation, motion Jacobians and
    the first batch of the update's measurement model); the filter is bit for bit the
    one without."""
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
    # CPU time of this thread per frame (the filter, the request's host side in a direct
    # caller) and of each answer's checks, wherever they ran
    stats["frame_cpu_s"], stats["check_cpu_s"] = [], []
    blas = ClientBlas()
    overlap = service_out_of_process(caller) if overlap_checks is None else bool(overlap_checks)
    stats["checks_overlapped"] = overlap
    checks = (ThreadPoolExecutor(1, thread_name_prefix="slam-checks") if overlap
              else _InlineChecks())
    pending = None  # (future of the Check, progress line of its frame)
    unchecked = None  # (request, response, golden, progress line): the last answer's checks
    lookahead = None  # future of the next frame's (observation, motion Jacobians)
    # the service's own BLAS setting while it computes, when it computes in this process
    # (golden, conventional direct); an out-of-process service leaves this process's BLAS
    # to the checks that overlap it
    service_blas = contextlib.nullcontext if overlap else blas.service

    def submit_checks():
        nonlocal pending, unchecked
        if unchecked is not None:
            request, response, golden, line = unchecked
            pending = (checks.submit(check_answer, request, response, golden), line)
            unchecked = None

    def settle():
        nonlocal pending
        submit_checks()
        if pending is None:
            return
        future, line = pending
        pending = None
        check = future.result()
        stats["max_abs_error"] = max(stats["max_abs_error"], check.max_abs_error)
        stats["max_rel_error"] = max(stats["max_rel_error"], check.max_rel_error)
        stats["check_cpu_s"].append(check.cpu_s)
        if check.golden_same is not None:
            stats["golden_compared"] += 1
            stats["golden_mismatches"] += not check.golden_same
        if progress:
            progress(f"{line}, |answer - own J P J'| {check.max_abs_error:.2e}")

    try:
        with blas.own():  # the client's numpy work on one BLAS thread (ClientBlas)
            next_frame = time.monotonic()
            for frame in range(config.frames):
                slam.frame = frame
                frame_cpu = time.thread_time()
                t = frame * config.dt
                ahead = lookahead.result() if lookahead is not None else None
                lookahead = None
                if frame > 0:
                    slam.predict(ahead[1] if ahead else None)
                seen_ids, seen_uv = ahead[0] if ahead else world.observe(world.pose(t),
                                                                          slam.cam)
                stats["updates_used"] += slam.update(seen_ids, seen_uv,
                                                     ahead[2] if ahead else None)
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
                    N = slam.state_dim
                    request = make_request(slam.P, dydxv, dydhd, padd, frame_id=f"frame {frame}")
                    stats["requests"] += 1
                    # while the request is out: the copy of the prior the next prediction
                    # writes into, the previous answer's checks, and what the next frame
                    # needs that does not depend on this answer
                    prepared = (checks.submit(prediction_buffer, slam.P, len(ids)) if overlap
                                else None)
                    submit_checks()
                    if frame + 1 < config.frames:
                        # the state and map the next frame starts from, once adopted
                        x_next = np.concatenate([slam.x, y.reshape(-1)])
                        mapped = ([f.point_id for f in slam.features] + ids.tolist()
                                  if overlap else None)
                        lookahead = checks.submit(_look_ahead, world, slam,
                                                  (frame + 1) * config.dt, x_next, mapped,
                                                  slam.rng.bit_generator.state)
                    try:
                        with service_blas():
                            response, latency = caller.call_request(request)
                    except Exception as exc:  # timeout, transport error
                        stats["failed"] += 1
                        failures.append(f"frame {frame}: {exc}")
                        break
                    settle()  # the previous answer's checks, run while this request was out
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
                    golden = check_golden and answer.backend in BIT_EXACT_BACKENDS
                    unchecked = (request, response, golden,
                                 f"frame {frame:4d}: N {N:4d} + n {len(ids):2d} -> "
                                 f"{N + 6 * len(ids):4d}, {latency * 1e3:8.1f} ms")
                    slam.adopt(ids, y, answer.covariance,
                               prepared.result() if prepared is not None else None)
                    stats["features_initialised"] += len(ids)
                    stats["max_new_features"] = max(stats["max_new_features"], len(ids))
                    stats["max_state_dim"] = max(stats["max_state_dim"], slam.state_dim)
                if on_frame is not None:
                    on_frame(frame, slam, answer)
                stats["frame_cpu_s"].append(time.thread_time() - frame_cpu)
                if period:
                    next_frame += period
                    delay = next_frame - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
                    else:
                        next_frame = time.monotonic()
            settle()  # the last answer's checks
    finally:
        checks.shutdown(wait=True)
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
