"""The monocular EKF of the SLAM demo, in the manner of Civera's inverse-depth EKF
(EKF_monoSLAM_1pRANSAC): constant-velocity prediction, chi-square gated updates with
re-observed features, feature deletion, and the feature initialisation whose covariance
augmentation the service computes. No ROS here.

The measurement model's Jacobians are central differences (the feature initialisation,
the subject of the service, uses the analytic Jacobians of ``inverse_depth``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cov_accel_node.slam.camera import Camera
from cov_accel_node.slam.inverse_depth import direction, inverse_depth_features
from cov_accel_node.slam.quaternion import quat_from_rotvec, quat_mult
from cov_accel_node.slam.world import World
from fpga_sim.shapes import CAMERA_STATE, DEFAULT_MAX_N, DEFAULT_MAX_STATE, FEATURE_DIM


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


@dataclass
class SlamConfig:
    frames: int = 50
    features_per_frame: int = 8  # n new features per frame (<= 64)
    first_frame_features: int | None = None  # n on the first frame (default: as the others)
    schedule: tuple[int, ...] = ()  # n of the first frames, one by one (overrides the above)
    max_state: int = DEFAULT_MAX_STATE  # state dimension after initialisation never exceeds this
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

    def motion_jacobians(self, xv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_v, F, G) of the motion model at camera state x_v: F = dfv/dx_v, G = dfv/d(V, W).
        A function of x_v alone: ``run_slam`` computes it while a request is out."""
        xv = np.array(xv, dtype=np.float64)
        F = numeric_jacobian(self._fv, xv)
        G = numeric_jacobian(lambda imp: self._fv(xv, imp), np.zeros(6))
        return xv, F, G

    def predict(self, jacobians=None) -> None:
        """P_vv <- F P_vv F' + G Q G', P_vy <- F P_vy, x_v <- fv(x_v). ``jacobians``: a
        ``motion_jacobians`` result computed ahead (used only if it is of this x_v).

        Leaves the old P as it was (a new array; the prior may be the service's answer,
        still being checked): the symmetrised copy is made first and the camera rows
        written into it, bit for bit what updating P in place and symmetrising it gives
        ((b + b) * 0.5 == b for the mirrored P_vy)."""
        xv = self.x[:CAMERA_STATE]
        if jacobians is None or not np.array_equal(jacobians[0], xv):
            jacobians = self.motion_jacobians(xv)
        _, F, G = jacobians
        dt = self.cfg.dt
        Q = np.diag([(self.cfg.sigma_a * dt) ** 2] * 3 + [(self.cfg.sigma_alpha * dt) ** 2] * 3)
        P = self.P
        c = CAMERA_STATE
        P_vv = F @ P[:c, :c] @ F.T + G @ Q @ G.T
        P_vy = F @ P[:c, c:]
        out = P + P.T
        out *= 0.5
        out[:c, :c] = (P_vv + P_vv.T) * 0.5
        out[:c, c:] = P_vy
        out[c:, :c] = P_vy.T
        self.P = out
        self.x[:CAMERA_STATE] = self._fv(xv)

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

    def _h_and_jacobians(self, xv, ys):
        """h and dh/d(x_v, y_i) (2 x 19) by central differences for features ys (m, 6),
        all 38 m points in one batch: (m, 2) values and (m, 2, 19) Jacobians."""
        m, k = ys.shape[0], CAMERA_STATE + FEATURE_DIM
        base = np.concatenate([np.broadcast_to(xv, (m, CAMERA_STATE)), ys], axis=1)  # (m, 19)
        steps = 1e-7 * np.maximum(1.0, np.abs(base))
        eye = np.eye(k)
        plus = base[:, None, :] + eye * steps[:, :, None]  # (m, 19, 19): row j moves x_j
        minus = base[:, None, :] - eye * steps[:, :, None]
        pert = np.concatenate([plus, minus, base[:, None, :]], axis=1).reshape(-1, k)
        values = self._h(pert[:, :CAMERA_STATE], pert[:, CAMERA_STATE:]).reshape(m, 2 * k + 1, 2)
        jac = np.swapaxes(values[:, :k] - values[:, k:2 * k], 1, 2) / (2 * steps[:, None, :])
        return values[:, -1], jac

    def _measured(self, xv, candidates):
        """(feature index, state index, h, 2 x 19 Jacobian) of the candidates in their order,
        the measurement model evaluated a batch at a time (a call per candidate cost most of
        the update; one batch of all of them, many more than the gating uses, cost as
        much): a batch of twice the observations an update takes, the next only if the
        gating asks for more."""
        batch = max(2 * self.cfg.update_features, 1)
        for first in range(0, len(candidates), batch):
            chunk = candidates[first:first + batch]
            starts = CAMERA_STATE + FEATURE_DIM * np.asarray(chunk)
            hs, jacs = self._h_and_jacobians(xv, self.x[starts[:, None] + np.arange(6)])
            yield from zip(chunk, starts.tolist(), hs, jacs, strict=True)

    def update(self, seen_ids: np.ndarray, seen_uv: np.ndarray) -> int:
        """EKF update with re-observed map features; returns how many were used."""
        where = dict(zip(np.asarray(seen_ids).tolist(), range(len(seen_ids)), strict=True))
        candidates = [i for i, f in enumerate(self.features) if f.point_id in where]
        for i in candidates:
            self.features[i].last_seen = self.frame
        if self.cfg.update_features <= 0 or not candidates:
            return 0
        self.rng.shuffle(candidates)
        xv = self.x[:CAMERA_STATE]
        R_pix = self.cam.std_pxl ** 2
        used = []  # (state indices, 2 x 19 Jacobian, innovation)
        for i, s, h, Hs in self._measured(xv, candidates):
            if len(used) >= self.cfg.update_features:
                break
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
        self.P -= K @ PHt.T  # in place, as predict() updates it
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
        P = self.P + self.P.T  # exactly symmetric: a + b == b + a
        P *= 0.5  # (a + b) * 0.5 == (a + b) / 2, without a second temporary
        self.P = P

    def delete_features(self, count: int) -> int:
        """Delete ``count`` features, least recently seen (then oldest) first."""
        order = sorted(range(len(self.features)),
                       key=lambda i: (self.features[i].last_seen, self.features[i].born))
        doomed = sorted(order[:count])
        if not doomed:
            return 0
        keep = np.ones(self.state_dim, dtype=bool)
        for i in doomed:
            s = CAMERA_STATE + FEATURE_DIM * i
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
        # the indices of the seen points not in the map, in order (one vectorised test:
        # a Python loop over every visible point cost several ms a frame)
        fresh = np.flatnonzero(~np.isin(seen_ids, np.fromiter(mapped, dtype=np.int64,
                                                               count=len(mapped))))
        wanted = min(wanted, DEFAULT_MAX_N, len(fresh),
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
