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

from cov_accel_node.conversions import float64_matrix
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


def kept_block(P: np.ndarray, runs: list[tuple[int, int]]) -> np.ndarray:
    """P's rows and columns of the index runs ``runs`` ((start, stop), in order), in a
    new matrix whose buffer a ROS float64[] field takes as it is (``float64_matrix``:
    the next request sends it without a copy). One slice copy per pair of runs: the
    fancy-indexed gather ``P[np.ix_(keep, keep)]`` took 1-2 ms at N = 613."""
    offsets = np.cumsum([0] + [b - a for a, b in runs]).tolist()
    out = float64_matrix(offsets[-1], offsets[-1])
    for (a, b), o in zip(runs, offsets, strict=False):
        rows, dst = P[a:b], out[o:o + b - a]
        for (c, d), q in zip(runs, offsets, strict=False):
            dst[:, q:q + d - c] = rows[:, c:d]
    return out


SYMMETRIZE_PANEL = 128  # rows per step of MonoSlam._symmetrize (128 x 613 doubles: in L2)


def _prior_of(answer: np.ndarray, prior: np.ndarray, buffer: np.ndarray) -> bool:
    """True when ``buffer`` (a ``prediction_buffer`` of ``prior``) fits ``answer`` and the
    answer's top-left block is ``prior`` bit for bit."""
    N = prior.shape[0]
    return (buffer.shape == answer.shape
            and np.array_equal(answer[:N, :N].view(np.uint64), prior.view(np.uint64)))


def seen_features(points: np.ndarray, seen_ids: np.ndarray) -> tuple[list[int], dict[int, int]]:
    """(indices of the map features seen, in map order; their point id -> index in
    ``seen_ids``), for map features with world point ids ``points``. By a search in the
    sorted ids: a dict of every id seen cost 0.5-0.8 ms a frame (about 5,000 points are
    in view)."""
    if not (seen_ids.size and points.size):
        return [], {}
    order = np.argsort(seen_ids, kind="stable")
    at = order[np.searchsorted(seen_ids, points, sorter=order).clip(max=seen_ids.size - 1)]
    found = seen_ids[at] == points
    return (np.flatnonzero(found).tolist(),
            dict(zip(points[found].tolist(), at[found].tolist(), strict=True)))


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


def prediction_buffer(P: np.ndarray, new_features: int) -> tuple[np.ndarray, np.ndarray]:
    """(P, buffer) for the ``predict`` after the answer to a request with prior P: a new
    (N + 6 new_features)^2 matrix with P symmetrised in its top-left block. A function of
    P alone: ``run_slam`` makes it while the request is out, and ``MonoSlam.adopt``
    hands it to ``predict``, which then writes only the answer's new rows and columns
    (the top-left block of a right answer is P, bit for bit; predict compares)."""
    N, D = P.shape[0], P.shape[0] + FEATURE_DIM * new_features
    buffer = np.empty((D, D))
    np.add(P, P.T, out=buffer[:N, :N])
    buffer[:N, :N] *= 0.5
    return P, buffer


@dataclass(frozen=True)
class MeasurementsAhead:
    """The first batch of the next update's measurement model, evaluated while the
    request is out (``MonoSlam.measurements_ahead``): at state ``x`` (the state after the
    adoption, camera predicted), the update's candidates in the order its shuffle gives
    (``candidates``), h (b, 2) and the 2 x 19 Jacobians ``H`` (b, 2, 19) of the first b."""

    x: np.ndarray
    candidates: list[int]
    h: np.ndarray
    H: np.ndarray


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
        self._prepared = None  # (prior, buffer) of prediction_buffer, for predict
        self._product = None  # update's K (P H')' buffer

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
        ((b + b) * 0.5 == b for the mirrored P_vy). The copy is the ``prediction_buffer``
        ``adopt`` was given when the answer's top-left block is that buffer's prior bit
        for bit: its symmetrised copy is there already, and only the answer's new rows
        are symmetrised into it (the whole matrix otherwise)."""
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
        prepared, self._prepared = self._prepared, None
        if prepared is not None and _prior_of(P, *prepared):
            prior, out = prepared
            N = prior.shape[0]
            rows = out[N:]
            np.add(P[N:], P[:, N:].T, out=rows)
            rows *= 0.5
            out[:N, N:] = rows[:, :N].T
        else:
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

    def measurements_ahead(self, x: np.ndarray, point_ids: list[int], seen_ids: np.ndarray,
                           rng_state: dict) -> MeasurementsAhead:
        """The next update's first batch of the measurement model, computed ahead: ``x``
        the state the next frame starts from (after the adoption of the answer in
        flight), ``point_ids`` its map features' world points, ``seen_ids`` the next
        observation's, ``rng_state`` the filter's random generator state now (nothing
        draws from it before that update). The camera is predicted as ``predict`` will
        (``_fv``), the candidates shuffled as the update will (a copy of the generator),
        and the update's first batch evaluated: the same call on the same values. Reads
        nothing of the filter that the frame loop changes meanwhile."""
        x = np.array(x, dtype=np.float64)
        x[:CAMERA_STATE] = self._fv(x[:CAMERA_STATE])
        candidates, _ = seen_features(np.asarray(point_ids, dtype=np.int64),
                                      np.asarray(seen_ids))
        generator = np.random.Generator(type(self.rng.bit_generator)())
        generator.bit_generator.state = rng_state
        generator.shuffle(candidates)
        chunk = np.asarray(candidates[:self._batch()], dtype=np.int64)
        starts = CAMERA_STATE + FEATURE_DIM * chunk
        h, H = self._h_and_jacobians(x[:CAMERA_STATE], x[starts[:, None] + np.arange(6)])
        return MeasurementsAhead(x, candidates, h, H)

    def _batch(self) -> int:
        return max(2 * self.cfg.update_features, 1)

    def _measured(self, xv, candidates, ahead: MeasurementsAhead | None = None):
        """Per batch of candidates, in their order: (feature indices, state indices, h,
        2 x 19 Jacobians), the measurement model evaluated a batch at a time (a call per
        candidate cost most of the update; one batch of all of them, many more than the
        gating uses, cost as much): a batch of twice the observations an update takes, the
        next only if the gating asks for more. ``ahead``: the first batch evaluated
        already (``measurements_ahead``, of this state and these candidates)."""
        batch = self._batch()
        for first in range(0, len(candidates), batch):
            chunk = np.asarray(candidates[first:first + batch])
            starts = CAMERA_STATE + FEATURE_DIM * chunk
            if first == 0 and ahead is not None:
                hs, jacs = ahead.h, ahead.H
            else:
                hs, jacs = self._h_and_jacobians(xv, self.x[starts[:, None] + np.arange(6)])
            yield chunk, starts, hs, jacs

    def _gate(self, xv, candidates, seen_uv, where, ahead=None) -> list:
        """The observations the update uses: the candidates in their order whose
        prediction is finite and in the image and whose noisy measurement passes the
        chi-square gate, at most ``update_features`` of them; (state indices, 2 x 19
        Jacobian, innovation) each.

        A batch at a time (a loop of small numpy calls per candidate cost a millisecond
        a frame), with the random stream of that loop: one measurement noise draw per
        candidate that is finite and in the image, up to the last one used. The batch
        draws for all its eligible candidates, then the generator is set back and
        advanced by the draws the loop would have made (one draw of k pairs is k draws
        of one pair, bit for bit)."""
        wanted = self.cfg.update_features
        R_pix = self.cam.std_pxl ** 2
        camera = np.arange(CAMERA_STATE)
        used = []
        for chunk, starts, hs, jacs in self._measured(xv, candidates, ahead):
            ok = np.isfinite(hs).all(axis=1) & np.isfinite(jacs).all(axis=(1, 2))
            ok[ok] = self.cam.in_image(hs[ok])
            eligible = np.flatnonzero(ok)
            if not eligible.size:
                continue
            ids = [self.features[i].point_id for i in chunk[eligible].tolist()]
            state = self.rng.bit_generator.state
            noise = self.rng.normal(0, self.cam.std_pxl, (eligible.size, 2))
            nu = seen_uv[[where[pid] for pid in ids]] + noise - hs[eligible]
            idx = np.concatenate([np.broadcast_to(camera, (eligible.size, CAMERA_STATE)),
                                  starts[eligible, None] + np.arange(FEATURE_DIM)], axis=1)
            H = jacs[eligible]
            S = H @ self.P[idx[:, :, None], idx[:, None, :]] @ np.swapaxes(H, 1, 2)
            S += np.eye(2) * R_pix
            chi2 = np.einsum("bi,bi->b", nu, np.linalg.solve(S, nu[:, :, None])[:, :, 0])
            # chi-square 2 dof, 99.9 % (as the loop's test: a NaN passes)
            passed = np.flatnonzero(~(chi2 > 13.8))[:wanted - len(used)]
            # the loop stops drawing after the last observation it needs
            drawn = eligible.size if len(used) + passed.size < wanted else int(passed[-1]) + 1
            if drawn < eligible.size:
                self.rng.bit_generator.state = state
                self.rng.normal(0, self.cam.std_pxl, (drawn, 2))
            used.extend((idx[j], H[j], nu[j]) for j in passed.tolist())
            if len(used) >= wanted:
                break
        return used

    def _seen_features(self, seen_ids: np.ndarray) -> tuple[list[int], dict[int, int]]:
        """``seen_features`` of this map's features."""
        return seen_features(np.fromiter((f.point_id for f in self.features), dtype=np.int64,
                                         count=len(self.features)), seen_ids)

    def update(self, seen_ids: np.ndarray, seen_uv: np.ndarray,
               ahead: MeasurementsAhead | None = None) -> int:
        """EKF update with re-observed map features; returns how many were used.
        ``ahead``: the measurement model evaluated while the request was out
        (``measurements_ahead``), used when it is of this state and these candidates."""
        candidates, where = self._seen_features(np.asarray(seen_ids))
        for i in candidates:
            self.features[i].last_seen = self.frame
        if self.cfg.update_features <= 0 or not candidates:
            return 0
        self.rng.shuffle(candidates)
        if ahead is not None and not (
                ahead.candidates == candidates
                and np.array_equal(ahead.x.view(np.uint64), self.x.view(np.uint64))):
            ahead = None
        R_pix = self.cam.std_pxl ** 2
        used = self._gate(self.x[:CAMERA_STATE], candidates, seen_uv, where, ahead)
        if not used:
            return 0
        # P H' column block by column block, using the sparsity of H (19 non-zero columns)
        PHt = np.hstack([self.P[:, idx] @ Hs.T for idx, Hs, _ in used])  # (N, 2k)
        S = np.vstack([Hs @ PHt[idx, :] for idx, Hs, _ in used])
        S = (S + S.T) / 2 + np.eye(S.shape[0]) * R_pix
        nu = np.concatenate([u for _, _, u in used])
        K = np.linalg.solve(S, PHt.T).T  # P H' S^-1
        self.x = self.x + K @ nu
        # in place, as predict() updates it; the product into a buffer kept from frame to
        # frame (a new 3 MB array a frame costs its page faults)
        if self._product is None or self._product.shape != self.P.shape:
            self._product = np.empty(self.P.shape)
        self.P -= np.matmul(K, PHt.T, out=self._product)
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
        """P <- (P + P') * 0.5 in place, a panel of rows and its column panel at a time:
        each pair (a + b) * 0.5 written to both places, bit for bit the new matrix
        ``(P + P.T) * 0.5`` (a + b == b + a) without allocating one: a new 3 MB array
        that malloc maps afresh costs 2-3 ms of page faults at N = 613, four times the
        arithmetic (``cov_accel_node.heap``)."""
        P = self.P
        size = P.shape[0]
        panel = np.empty((min(SYMMETRIZE_PANEL, size), size))
        for i in range(0, size, SYMMETRIZE_PANEL):
            rows = P[i:i + SYMMETRIZE_PANEL, i:]
            mean = panel[:rows.shape[0], :rows.shape[1]]
            np.add(rows, P[i:, i:i + SYMMETRIZE_PANEL].T, out=mean)
            mean *= 0.5
            rows[...] = mean
            P[i:, i:i + SYMMETRIZE_PANEL] = mean.T

    def delete_features(self, count: int) -> int:
        """Delete ``count`` features, least recently seen (then oldest) first."""
        order = sorted(range(len(self.features)),
                       key=lambda i: (self.features[i].last_seen, self.features[i].born))
        doomed = sorted(order[:count])
        if not doomed:
            return 0
        # the state indices kept: runs between the doomed features' blocks
        runs, start = [], 0
        for i in doomed:
            s = CAMERA_STATE + FEATURE_DIM * i
            if s > start:
                runs.append((start, s))
            start = s + FEATURE_DIM
        if start < self.state_dim:
            runs.append((start, self.state_dim))
        self.x = np.concatenate([self.x[a:b] for a, b in runs])
        self.P = kept_block(self.P, runs)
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

    def adopt(self, ids, y, P_new, prepared=None) -> None:
        """Take the answer ``P_new`` for the new features ``ids`` (states ``y``);
        ``prepared``: the ``prediction_buffer`` of the request's prior, for ``predict``."""
        self.x = np.concatenate([self.x, y.reshape(-1)])
        self.P = P_new
        self._prepared = prepared
        self.features.extend(MapFeature(int(pid), self.frame, self.frame) for pid in ids)
