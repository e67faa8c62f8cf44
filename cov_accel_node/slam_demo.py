"""A monocular EKF SLAM client of the ``cov_accel`` node, in the manner of Civera's
inverse-depth EKF (EKF_monoSLAM_1pRANSAC), on a simulated camera.

The camera (Civera's model, ``camera.Camera``) moves along a smooth trajectory through
a field of random 3D points. Each frame the filter

1. predicts the camera with the constant-velocity model (linear and angular
   acceleration noise, Civera's ``fv``), P_vv <- F P_vv F' + G Q G', P_vy <- F P_vy;
2. updates with up to ``--update-features`` re-observed map features (distorted pixel
   measurements with 1 px noise, chi-square gated), a standard EKF update of the whole
   state, then normalises the quaternion (with its Jacobian on P);
3. deletes map features (unseen longest first) so that the state after this frame's
   initialisation stays within ``--max-state`` (613), as Civera's ``delete_features``;
4. picks new image points, distorts them through the camera model, initialises them with
   ``inverse_depth.inverse_depth_features`` and asks the service to grow the covariance
   with its current P; it adopts the answer as its new P.

Every answer is checked against the client's own numpy J P J' (one BLAS product of the
whole augmentation Jacobian; no code shared with the node) and, bit for bit, against
``fpga_sim.block_augment`` when the node reports the rtl or golden backend.

    cov_accel_slam_demo                     # connect to a running node, or start one (rtl)
    cov_accel_slam_demo --node launch --backend golden --frames 20
    cov_accel_slam_demo --direct --backend golden --json

The measurement model's Jacobians in steps 1 and 2 are central differences (the
feature initialisation, the subject of the service, uses the analytic Jacobians).
"""

from __future__ import annotations

import argparse
import array
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cov_accel_node.camera import Camera
from cov_accel_node.inverse_depth import direction, inverse_depth_features, q2r

SERVICE = "/cov_accel/compute_covariance"
MAX_FEATURES = 64
CAMERA_STATE = 13
REL_TOL = 1e-12  # the client's own J P J' against the answer, relative to max |P|
BIT_EXACT_BACKENDS = ("rtl", "golden")


# -- small numerics ----------------------------------------------------------------------

def quat_mult(a, b) -> np.ndarray:
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    return np.array([a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
                     a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
                     a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
                     a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0])


def quat_from_rotvec(w) -> np.ndarray:
    angle = float(np.linalg.norm(w))
    if angle < 1e-15:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * np.asarray(w) / angle])


def numeric_jacobian(fun, x, step=1e-7) -> np.ndarray:
    """Central differences of fun at x: shape (len(fun(x)), len(x))."""
    x = np.asarray(x, dtype=np.float64)
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        h = step * max(1.0, abs(x[i]))
        e[i] = h
        cols.append((np.asarray(fun(x + e)) - np.asarray(fun(x - e))) / (2 * h))
    return np.stack(cols, axis=1)


def to_float64_array(values) -> array.array:
    """``array.array('d')`` of values in C order (what rclpy's float64[] setter takes as is)."""
    out = array.array("d")
    out.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return out


def own_jpj(P, dydxv, dydhd, padd) -> np.ndarray:
    """The client's own augmentation: J blkdiag(P, Padd_1..Padd_n) J' in one BLAS product,
    J = [[I_N, 0], [dv (6n x 13) 0, blkdiag(dd_k)]]."""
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
    return J @ big @ J.T


# -- the simulated world -----------------------------------------------------------------

class World:
    """Random points in a box ahead of a camera that moves forward with a gentle sway.
    Camera frame as Civera's: z forward, x right, y down; world y is down too."""

    def __init__(self, seed: int = 0, points: int = 6000, speed: float = 1.0):
        rng = np.random.default_rng(seed)
        self.speed = speed
        self.points = np.column_stack([rng.uniform(-4, 4, points), rng.uniform(-3, 3, points),
                                       rng.uniform(1.0, 25.0, points)])

    def pose(self, t: float):
        """True camera state x_v (13) at time t: position, quaternion, v_w, w_c."""
        def position(s):
            return np.array([0.6 * math.sin(0.5 * s), 0.15 * math.sin(0.9 * s), self.speed * s])

        def yaw(s):
            return 0.12 * math.sin(0.4 * s)

        def roll(s):
            return 0.05 * math.sin(0.7 * s)

        def quat(s):
            qy = np.array([math.cos(yaw(s) / 2), 0.0, math.sin(yaw(s) / 2), 0.0])
            qz = np.array([math.cos(roll(s) / 2), 0.0, 0.0, math.sin(roll(s) / 2)])
            return quat_mult(qy, qz)

        h = 1e-5
        v = (position(t + h) - position(t - h)) / (2 * h)
        q = quat(t)
        dq = (quat(t + h) - quat(t - h)) / (2 * h)
        # q_dot = 1/2 q (x) (0, w_c)  =>  w_c = 2 vec(conj(q) (x) q_dot)
        conj = q * np.array([1.0, -1.0, -1.0, -1.0])
        w = 2 * quat_mult(conj, dq)[1:]
        return np.concatenate([position(t), q, v, w])

    def observe(self, x_v: np.ndarray, camera: Camera, margin: float = 8.0,
                min_depth: float = 0.5):
        """Distorted pixels of the visible points from the true pose: (ids, uvd)."""
        R = q2r(x_v[3:7])
        p_c = (self.points - x_v[0:3]) @ R  # R' (p - r), row by row
        ahead = p_c[:, 2] > min_depth
        ids = np.flatnonzero(ahead)
        uvu = camera.project(p_c[ids])
        # keep away from where the distortion model folds over: the undistorted point must
        # stay within a generous box before distorting
        sane = ((np.abs(uvu[:, 0] - camera.cx) < 2 * camera.n_cols)
                & (np.abs(uvu[:, 1] - camera.cy) < 2 * camera.n_rows))
        ids, uvu = ids[sane], uvu[sane]
        uvd = camera.distort(uvu)
        inside = camera.in_image(uvd, margin)
        return ids[inside], uvd[inside]


# -- the filter --------------------------------------------------------------------------

@dataclass
class SlamConfig:
    frames: int = 50
    features_per_frame: int = 8  # n new features per frame (<= 64)
    first_frame_features: int | None = None  # n on the first frame (default: as the others)
    schedule: tuple[int, ...] = ()  # n of the first frames, one by one (overrides the above)
    max_state: int = 613  # state dimension after initialisation never exceeds this
    update_features: int = 12  # re-observed features per EKF update (0: no update)
    dt: float = 1.0 / 30.0  # frame period of the motion model (s)
    # Civera's std_a = std_alpha = 0.007 and std 0.025 of the initial v and w are in units of
    # one frame (dt = 1); at 30 frames/s that is 0.007 * 30^2 m/s^2 and 0.025 * 30 m/s.
    sigma_a: float = 0.007 * 30 ** 2  # linear acceleration noise (m/s^2)
    sigma_alpha: float = 0.007 * 30 ** 2  # angular acceleration noise (rad/s^2)
    sigma_v0: float = 0.025 * 30  # initial velocity std (m/s, rad/s)
    seed: int = 0
    camera: Camera = field(default_factory=Camera)


@dataclass
class MapFeature:
    point_id: int
    born: int
    last_seen: int


class MonoSlam:
    """The EKF state x = (x_v, y_1 .. y_m) and its covariance P."""

    def __init__(self, config: SlamConfig, world: World):
        self.cfg = config
        self.world = world
        self.rng = np.random.default_rng(config.seed + 1)
        self.cam = config.camera
        self.x = world.pose(0.0)
        # Civera's initialize_x_and_p: tiny pose uncertainty, v and w with std 0.025 per frame
        P = np.zeros((CAMERA_STATE, CAMERA_STATE))
        P[0:7, 0:7] = np.eye(7) * 1e-12
        P[7:13, 7:13] = np.eye(6) * config.sigma_v0 ** 2
        self.P = P
        self.features: list[MapFeature] = []
        self.frame = 0

    @property
    def state_dim(self) -> int:
        return self.P.shape[0]

    # motion model (Civera's fv with the impulses V = a dt, W = alpha dt)
    def _fv(self, xv, impulses=None):
        dt = self.cfg.dt
        V = impulses[0:3] if impulses is not None else 0.0
        W = impulses[3:6] if impulses is not None else 0.0
        r, q, v, w = xv[0:3], xv[3:7], xv[7:10] + V, xv[10:13] + W
        return np.concatenate([r + v * dt, quat_mult(q, quat_from_rotvec(w * dt)), v, w])

    def predict(self) -> None:
        xv = self.x[:CAMERA_STATE]
        F = numeric_jacobian(self._fv, xv)
        G = numeric_jacobian(lambda imp: self._fv(xv, imp), np.zeros(6))
        dt = self.cfg.dt
        Q = np.diag([(self.cfg.sigma_a * dt) ** 2] * 3 + [(self.cfg.sigma_alpha * dt) ** 2] * 3)
        P = self.P
        P[:CAMERA_STATE, :CAMERA_STATE] = F @ P[:CAMERA_STATE, :CAMERA_STATE] @ F.T + G @ Q @ G.T
        P[:CAMERA_STATE, CAMERA_STATE:] = F @ P[:CAMERA_STATE, CAMERA_STATE:]
        P[CAMERA_STATE:, :CAMERA_STATE] = P[:CAMERA_STATE, CAMERA_STATE:].T
        self.x[:CAMERA_STATE] = self._fv(xv)
        self._symmetrize()

    def _h(self, xv, y):
        """Predicted distorted pixels of inverse-depth features from camera states, batched:
        xv (B, 13), y (B, 6) -> (B, 2); NaN where the point is not in front of the camera."""
        m = direction(y[:, 3], y[:, 4])
        h_w = y[:, 5:6] * (y[:, 0:3] - xv[:, 0:3]) + m
        q0, qx, qy, qz = xv[:, 3], xv[:, 4], xv[:, 5], xv[:, 6]
        R = np.stack([
            np.stack([q0 * q0 + qx * qx - qy * qy - qz * qz, 2 * (qx * qy - q0 * qz),
                      2 * (qz * qx + q0 * qy)], axis=-1),
            np.stack([2 * (qx * qy + q0 * qz), q0 * q0 - qx * qx + qy * qy - qz * qz,
                      2 * (qy * qz - q0 * qx)], axis=-1),
            np.stack([2 * (qz * qx - q0 * qy), 2 * (qy * qz + q0 * qx),
                      q0 * q0 - qx * qx - qy * qy + qz * qz], axis=-1)], axis=1)
        p_c = np.einsum("bji,bj->bi", R, h_w)  # R' h_w
        out = np.full((xv.shape[0], 2), np.nan)
        ok = p_c[:, 2] > 1e-6
        if ok.any():
            out[ok] = self.cam.distort(self.cam.project(p_c[ok]))
        return out

    def _h_and_jacobian(self, xv, y):
        """h and dh/d(x_v, y) (2 x 19) by central differences, all 38 points at once."""
        base = np.concatenate([xv, y])
        steps = 1e-7 * np.maximum(1.0, np.abs(base))
        pert = np.concatenate([base + np.diag(steps), base - np.diag(steps), base[None]])
        values = self._h(pert[:, :CAMERA_STATE], pert[:, CAMERA_STATE:])
        k = base.size
        jac = (values[:k] - values[k:2 * k]).T / (2 * steps)
        return values[-1], jac

    def update(self, seen_ids: np.ndarray, seen_uv: np.ndarray) -> int:
        """EKF update with re-observed map features; returns how many were used."""
        where = {int(pid): k for k, pid in enumerate(seen_ids)}
        candidates = [i for i, f in enumerate(self.features) if f.point_id in where]
        for i in candidates:
            self.features[i].last_seen = self.frame
        if self.cfg.update_features <= 0 or not candidates:
            return 0
        self.rng.shuffle(candidates)
        xv = self.x[:CAMERA_STATE]
        R_pix = self.cam.std_pxl ** 2
        used = []  # (state indices, 2 x 19 Jacobian, innovation)
        for i in candidates:
            if len(used) >= self.cfg.update_features:
                break
            s = CAMERA_STATE + 6 * i
            h, Hs = self._h_and_jacobian(xv, self.x[s:s + 6])
            if not (np.isfinite(h).all() and np.isfinite(Hs).all()):
                continue
            if not self.cam.in_image(h[None])[0]:
                continue
            z = seen_uv[where[self.features[i].point_id]] + self.rng.normal(0, self.cam.std_pxl, 2)
            idx = np.r_[0:CAMERA_STATE, s:s + 6]
            nu = z - h
            S = Hs @ self.P[np.ix_(idx, idx)] @ Hs.T + np.eye(2) * R_pix
            if nu @ np.linalg.solve(S, nu) > 13.8:  # chi-square 2 dof, 99.9 %
                continue
            used.append((idx, Hs, nu))
        if not used:
            return 0
        # P H' column block by column block, using the sparsity of H (19 non-zero columns)
        PHt = np.hstack([self.P[:, idx] @ Hs.T for idx, Hs, _ in used])  # (N, 2k)
        S = np.vstack([Hs @ PHt[idx, :] for idx, Hs, _ in used])
        S = (S + S.T) / 2 + np.eye(S.shape[0]) * R_pix
        nu = np.concatenate([u for _, _, u in used])
        K = np.linalg.solve(S, PHt.T).T  # P H' S^-1
        self.x = self.x + K @ nu
        self.P = self.P - K @ PHt.T
        self._normalise_quaternion()
        self._symmetrize()
        return len(used)

    def _normalise_quaternion(self) -> None:
        q = self.x[3:7]
        norm = float(np.linalg.norm(q))
        Jn = (np.eye(4) - np.outer(q, q) / norm ** 2) / norm
        self.x[3:7] = q / norm
        self.P[3:7, :] = Jn @ self.P[3:7, :]
        self.P[:, 3:7] = self.P[:, 3:7] @ Jn.T

    def _symmetrize(self) -> None:
        self.P = (self.P + self.P.T) / 2  # exactly symmetric: a + b == b + a

    def delete_features(self, count: int) -> int:
        """Delete ``count`` features, least recently seen (then oldest) first."""
        order = sorted(range(len(self.features)),
                       key=lambda i: (self.features[i].last_seen, self.features[i].born))
        doomed = sorted(order[:count])
        if not doomed:
            return 0
        keep = np.ones(self.state_dim, dtype=bool)
        for i in doomed:
            s = CAMERA_STATE + 6 * i
            keep[s:s + 6] = False
        self.x = self.x[keep]
        self.P = np.ascontiguousarray(self.P[np.ix_(keep, keep)])
        gone = set(doomed)
        self.features = [f for i, f in enumerate(self.features) if i not in gone]
        return len(doomed)

    def plan_new_features(self, seen_ids, seen_uv, wanted: int):
        """Choose up to ``wanted`` visible points not in the map; make room by deleting.
        Returns (ids, measured distorted pixels) of the chosen points."""
        mapped = {f.point_id for f in self.features}
        fresh = [k for k, pid in enumerate(seen_ids) if pid not in mapped]
        wanted = min(wanted, MAX_FEATURES, len(fresh),
                     (self.cfg.max_state - CAMERA_STATE) // 6)
        if wanted <= 0:
            return np.empty(0, dtype=int), np.empty((0, 2))
        excess = self.state_dim + 6 * wanted - self.cfg.max_state
        if excess > 0:
            self.delete_features(math.ceil(excess / 6))
        pick = self.rng.choice(len(fresh), size=wanted, replace=False)
        chosen = np.asarray(fresh)[np.sort(pick)]
        noise = self.rng.normal(0.0, self.cam.std_pxl, (wanted, 2))
        uv = seen_uv[chosen] + noise
        return seen_ids[chosen], uv

    def initialise(self, uv):
        """The job of this frame: (y, dydxv, dydhd, padd) for the measured pixels uv."""
        y, dydxv, dydhd = inverse_depth_features(uv, self.x[:CAMERA_STATE], self.cam,
                                                 self.cam.rho0)
        return y, dydxv, dydhd, self.cam.padd()

    def adopt(self, ids, y, P_new) -> None:
        self.x = np.concatenate([self.x, y.reshape(-1)])
        self.P = P_new
        self.features.extend(MapFeature(int(pid), self.frame, self.frame) for pid in ids)


# -- who computes the augmentation -------------------------------------------------------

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


class DirectCaller:
    """The node's request handler and backend in this process, no ROS transport."""

    def __init__(self, backend: str, lanes: int = 36, clock_hz: float = 125e6):
        from cov_accel_node.backends import make_backend
        from cov_accel_node.handler import RequestHandler
        from fpga_sim import Limits

        self.backend = make_backend(backend, lanes=lanes, clock_hz=clock_hz)
        self.backend.start()
        self.handler = RequestHandler(self.backend, Limits())
        self._ids = 0
        self.description = f"direct ({backend} backend in this process)"

    def call_request(self, request):
        from cov_accel_msgs.srv import ComputeCovariance

        self._ids += 1
        response = ComputeCovariance.Response()
        start = time.perf_counter()
        timing = self.handler.handle(request, response, self._ids)
        latency = time.perf_counter() - start
        response.timing = timing
        return response, latency

    def close(self):
        self.backend.close()


class ServiceCaller:
    """An rclpy client of the node's service (rclpy must be initialised)."""

    def __init__(self, service: str = SERVICE, node_name: str = "cov_accel_slam_demo",
                 timeout_s: float = 120.0):
        import rclpy
        from cov_accel_msgs.srv import ComputeCovariance
        from rclpy.executors import SingleThreadedExecutor

        self.node = rclpy.create_node(node_name)
        self.client = self.node.create_client(ComputeCovariance, service)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.timeout_s = timeout_s
        self.description = f"service {service}"

    def wait(self, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.client.wait_for_service(timeout_sec=0.5):
                return True
        return False

    def call_request(self, request):
        start = time.perf_counter()
        future = self.client.call_async(request)
        self.executor.spin_until_future_complete(future, timeout_sec=self.timeout_s)
        latency = time.perf_counter() - start
        if not future.done():
            self.client.remove_pending_request(future)
            raise TimeoutError(f"no answer from {self.client.srv_name} in {self.timeout_s:g} s")
        return future.result(), latency

    def spin_once(self, timeout_s: float = 0.0) -> None:
        self.executor.spin_once(timeout_sec=timeout_s)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()


def make_request(P, dydxv, dydhd, padd, frame_id: str = ""):
    from cov_accel_msgs.srv import ComputeCovariance

    request = ComputeCovariance.Request()
    request.header.frame_id = frame_id
    request.state_dim = int(P.shape[0])
    request.num_features = int(dydxv.shape[0])
    request.p = to_float64_array(P)
    request.dydxv = to_float64_array(dydxv)
    request.dydhd = to_float64_array(dydhd)
    request.padd = to_float64_array(padd)
    return request


def answer_of(response, latency_s: float) -> Answer:
    cov = None
    if response.success:
        side = int(response.state_dim)
        cov = np.frombuffer(response.p, dtype=np.float64).reshape(side, side).copy()
    t = response.timing
    return Answer(bool(response.success), str(response.message), cov, str(t.backend), latency_s,
                  int(t.compute_cycles), int(t.total_cycles), float(t.fpga_time_s))


# -- the run -----------------------------------------------------------------------------

def percentile(values, q) -> float:
    return float(np.percentile(values, q)) if len(values) else float("nan")


def run_slam(config: SlamConfig, caller, rate_hz: float = 0.0, check_golden: bool = True,
             progress=None, on_answer=None) -> dict:
    """Run the sequence; returns the summary dict. ``on_answer(frame, request, response)``
    is called after each service answer (used by the bag maker)."""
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
        if len(ids):
            y, dydxv, dydhd, padd = slam.initialise(uv)
            P = slam.P
            request = make_request(P, dydxv, dydhd, padd, frame_id=f"frame {frame}")
            stats["requests"] += 1
            try:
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
                if not np.array_equal(golden.view(np.uint64), answer.covariance.view(np.uint64)):
                    stats["golden_mismatches"] += 1
            slam.adopt(ids, y, answer.covariance)
            stats["features_initialised"] += len(ids)
            stats["max_new_features"] = max(stats["max_new_features"], len(ids))
            stats["max_state_dim"] = max(stats["max_state_dim"], slam.state_dim)
            if progress:
                progress(f"frame {frame:4d}: N {P.shape[0]:4d} + n {len(ids):2d} -> "
                         f"{slam.state_dim:4d}, {latency * 1e3:8.1f} ms, "
                         f"|answer - own J P J'| {err:.2e}")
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


# -- launching the node ------------------------------------------------------------------

class NodeProcess:
    """``cov_accel_node`` as a child process (its own process group), stopped with SIGINT."""

    def __init__(self, backend: str = "rtl", timing_log: str | os.PathLike | None = None,
                 extra_params: dict | None = None, log_path: str | os.PathLike | None = None):
        self.backend = backend
        self.workdir = Path(tempfile.mkdtemp(prefix="cov_accel_slam_"))
        self.timing_log = Path(timing_log) if timing_log else (
            self.workdir / "cov_accel_timing.mcap")
        self.log_path = Path(log_path) if log_path else self.workdir / "node.log"
        params = {"backend": backend, "timing_log": str(self.timing_log),
                  "introspection": "contents"}
        params.update(extra_params or {})
        self.argv = ["cov_accel_node", "--ros-args"]
        for key, value in params.items():
            self.argv += ["-p", f"{key}:={value}"]
        self.proc = None

    def start(self) -> None:
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(self.argv, stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True)

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout_s: float = 30.0) -> int | None:
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.terminate()
                try:
                    self.proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait()
        self._log.close()
        return self.proc.returncode

    def log_tail(self, lines: int = 30) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""


def connect(caller: ServiceCaller, node: NodeProcess | None, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if caller.wait(1.0):
            return
        if node is not None and not node.alive():
            raise RuntimeError(f"cov_accel_node exited ({node.proc.returncode}):\n"
                               f"{node.log_tail()}")
    raise TimeoutError(f"the service {SERVICE} did not appear within {timeout_s:g} s")


# -- command line ------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="cov_accel_slam_demo",
        description="Monocular EKF SLAM feature initialisation through the cov_accel node "
                    "(simulated camera, Civera's inverse-depth model).")
    p.add_argument("--frames", type=int, default=50, help="sequence length (default 50)")
    p.add_argument("--rate", type=float, default=30.0,
                   help="frame rate in Hz, at most (0: as fast as answers come; default 30)")
    p.add_argument("--features", type=int, default=8,
                   help="new features per frame, n <= 64 (default 8)")
    p.add_argument("--first-features", type=int, default=None,
                   help="new features on the first frame (default: --features)")
    p.add_argument("--max-state", type=int, default=613,
                   help="largest state dimension N after an initialisation (default 613)")
    p.add_argument("--update-features", type=int, default=12,
                   help="re-observed features per EKF update (0: no update; default 12)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--direct", action="store_true",
                   help="no ROS: run the node's handler and backend in this process")
    p.add_argument("--node", choices=("auto", "connect", "launch"), default="auto",
                   help="connect to a running node, launch one, or auto: connect if the "
                        "service appears within 3 s, else launch (default)")
    p.add_argument("--backend", choices=("auto", "rtl", "golden", "conventional"),
                   default="auto",
                   help="backend of a launched node or of --direct; auto (default): rtl, the "
                        "simulated FPGA, when fpga_sim.Coprocessor imports, else golden")
    p.add_argument("--timing-log", default=None,
                   help="timing log path of a launched node (default: in a temp folder)")
    p.add_argument("--service", default=SERVICE)
    p.add_argument("--timeout", type=float, default=300.0,
                   help="seconds to wait for the service (the rtl backend builds first)")
    p.add_argument("--no-golden-check", action="store_true",
                   help="skip the bit-for-bit comparison with fpga_sim.block_augment")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no per-frame lines")
    return p


def config_from_args(args) -> SlamConfig:
    if not 1 <= args.features <= MAX_FEATURES:
        raise SystemExit(f"--features must be between 1 and {MAX_FEATURES}")
    if args.max_state < CAMERA_STATE + 6:
        raise SystemExit("--max-state must leave room for at least one feature")
    return SlamConfig(frames=args.frames, features_per_frame=args.features,
                      first_frame_features=args.first_features, max_state=args.max_state,
                      update_features=args.update_features, seed=args.seed)


def print_summary(stats: dict, out=None) -> None:
    out = out or sys.stdout
    print(f"frames {stats['frames']}, requests {stats['requests']}, failed {stats['failed']}, "
          f"backend {','.join(stats['backends']) or '-'}", file=out)
    print(f"features initialised {stats['features_initialised']}, deleted "
          f"{stats['features_deleted']}, in the map {stats['map_features']}; max N "
          f"{stats['max_state_dim']} (final {stats['final_state_dim']}), max n "
          f"{stats['max_new_features']}; EKF updates used {stats['updates_used']} "
          f"observations", file=out)
    print(f"max |answer - own J P J'| {stats['max_abs_error']:.3e} (relative "
          f"{stats['max_rel_error']:.3e}, limit {REL_TOL:g}); bit-for-bit vs block_augment: "
          f"{stats['golden_compared'] - stats['golden_mismatches']}/"
          f"{stats['golden_compared']} identical", file=out)
    print(f"latency p50 {stats['latency_p50_s'] * 1e3:.1f} ms, p95 "
          f"{stats['latency_p95_s'] * 1e3:.1f} ms, max {stats['latency_max_s'] * 1e3:.1f} ms; "
          f"cycles {stats['total_cycles']} total ({stats['compute_cycles']} compute), "
          f"modeled FPGA time {stats['fpga_time_s'] * 1e3:.3f} ms", file=out)
    for failure in stats["failures"]:
        print(f"FAILED {failure}", file=out)
    print("OK" if stats["ok"] else "NOT OK", file=out)


def rtl_importable() -> bool:
    try:
        from fpga_sim import Coprocessor  # noqa: F401
    except ImportError:
        return False
    return True


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    config = config_from_args(args)
    log = (lambda text: None) if (args.quiet or args.json) else (
        lambda text: print(text, file=sys.stderr, flush=True))
    node = None
    stats = None
    if args.backend == "auto":
        args.backend = "rtl" if rtl_importable() else "golden"
        if args.backend != "rtl" and (args.direct or args.node != "connect"):
            print("note: fpga_sim.Coprocessor does not import, so the golden model "
                  "(bit-identical to the RTL) stands in for the simulated FPGA",
                  file=sys.stderr)
    if args.direct:
        caller = DirectCaller(args.backend)
        try:
            stats = run_slam(config, caller, args.rate, not args.no_golden_check, log)
        finally:
            caller.close()
        stats["transport"] = caller.description
    else:
        import rclpy

        rclpy.init()
        caller = None
        try:
            caller = ServiceCaller(args.service)
            if args.node == "launch" or (args.node == "auto" and not caller.wait(3.0)):
                node = NodeProcess(args.backend, args.timing_log)
                print(f"starting cov_accel_node (backend {args.backend}); its log: "
                      f"{node.log_path}", file=sys.stderr, flush=True)
                node.start()
            connect(caller, node, args.timeout)
            stats = run_slam(config, caller, args.rate, not args.no_golden_check, log)
            stats["transport"] = caller.description
        finally:
            if caller is not None:
                caller.close()
            if node is not None:
                node.stop()
            rclpy.try_shutdown()
        if node is not None:
            stats["timing_log"] = str(node.timing_log)
    if args.json:
        print(json.dumps(stats, indent=2, sort_keys=True))
    else:
        print_summary(stats)
        if node is not None:
            print(f"timing log of the node: {node.timing_log}")
        else:
            print("timing log: written by the running node (its timing_log parameter)"
                  if not args.direct else "timing log: none (--direct)")
    return 0 if stats["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
