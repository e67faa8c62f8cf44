"""The SLAM frame loop's shortcuts (issue 14, item 4: the host side of a full-map frame)
give bit for bit what the plain computations give, without a ROS graph:

* the update's batched gating against the per-candidate loop it replaces (written out
  here): the same P, x and random generator state after every frame of a run;
* the in-place symmetrisation against ``(P + P.T) * 0.5``; the deletion's slice copies
  against ``P[np.ix_(keep, keep)]``, in a buffer a float64[] field takes as it is;
* ``predict`` with the prior's ``prediction_buffer`` against ``predict`` without, and its
  fallback when the answer's top-left block is not the prior;
* the update with the measurement model computed ahead against the update without,
  and the model ahead ignored when the state or the shuffle differ;
* the whole run with the overlapped worker (prediction buffer, measurements ahead)
  against the run without: the same filter, frame by frame;
* the client's own J P J' against the dense J blkdiag(P, Padd) J';
* ``new_message``: the float64[] fields keep the array they are given;
* ``keep_freed_memory``: a freed 3 MB array comes back without page faults.
"""

from __future__ import annotations

import array
import copy
import subprocess
import sys

import numpy as np
import pytest

from cov_accel_node.client import DirectCaller
from cov_accel_node.conversions import backing_array, new_message, to_float64_array
from cov_accel_node.slam import ekf
from cov_accel_node.slam.camera import Camera
from cov_accel_node.slam.ekf import MonoSlam, SlamConfig, kept_block, prediction_buffer
from cov_accel_node.slam.run import own_jpj, run_slam
from cov_accel_node.slam.world import World
from fpga_sim.shapes import CAMERA_STATE


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.uint64)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.array_equal(_bits(a), _bits(b))


def _loop_update(slam: MonoSlam, seen_ids, seen_uv) -> int:
    """The update with the per-candidate gating loop the batched ``_gate`` replaced."""
    where = dict(zip(np.asarray(seen_ids).tolist(), range(len(seen_ids)), strict=True))
    candidates = [i for i, f in enumerate(slam.features) if f.point_id in where]
    for i in candidates:
        slam.features[i].last_seen = slam.frame
    if slam.cfg.update_features <= 0 or not candidates:
        return 0
    slam.rng.shuffle(candidates)
    xv = slam.x[:CAMERA_STATE]
    R_pix = slam.cam.std_pxl ** 2
    used = []
    for chunk, starts, hs, jacs in slam._measured(xv, candidates):
        stop = False
        for i, s, h, Hs in zip(chunk.tolist(), starts.tolist(), hs, jacs, strict=True):
            if len(used) >= slam.cfg.update_features:
                stop = True
                break
            if not (np.isfinite(h).all() and np.isfinite(Hs).all()):
                continue
            if not slam.cam.in_image(h[None])[0]:
                continue
            z = seen_uv[where[slam.features[i].point_id]] + slam.rng.normal(
                0, slam.cam.std_pxl, 2)
            idx = np.r_[0:CAMERA_STATE, s:s + 6]
            nu = z - h
            S = Hs @ slam.P[np.ix_(idx, idx)] @ Hs.T + np.eye(2) * R_pix
            if nu @ np.linalg.solve(S, nu) > 13.8:
                continue
            used.append((idx, Hs, nu))
        if stop:
            break
    if not used:
        return 0
    PHt = np.hstack([slam.P[:, idx] @ Hs.T for idx, Hs, _ in used])
    S = np.vstack([Hs @ PHt[idx, :] for idx, Hs, _ in used])
    S = (S + S.T) / 2 + np.eye(S.shape[0]) * R_pix
    nu = np.concatenate([u for _, _, u in used])
    K = np.linalg.solve(S, PHt.T).T
    slam.x = slam.x + K @ nu
    slam.P -= K @ PHt.T
    slam._normalise_quaternion()
    P = slam.P + slam.P.T
    P *= 0.5
    slam.P = P
    return len(used)


def _states(config: SlamConfig, frames: int):
    """(filter before its update, observation) of each frame of a golden run."""
    out = []
    original = MonoSlam.update

    def update(self, seen_ids, seen_uv, ahead=None):
        out.append((copy.deepcopy(self), seen_ids.copy(), seen_uv.copy()))
        return original(self, seen_ids, seen_uv, ahead)

    caller = DirectCaller("golden", lanes=6)
    try:
        MonoSlam.update = update
        stats = run_slam(SlamConfig(**{**config.__dict__, "frames": frames}), caller, 0.0,
                         True, overlap_checks=False)
    finally:
        MonoSlam.update = original
        caller.close()
    assert stats["ok"]
    return out


FULL_MAP = SlamConfig(features_per_frame=8, first_frame_features=64, max_state=613, seed=2014)


@pytest.fixture(scope="module")
def full_map_states():
    return _states(FULL_MAP, 16)


def test_batched_gating_is_the_candidate_loop(full_map_states):
    used_total = 0
    for slam, seen_ids, seen_uv in full_map_states:
        a, b = copy.deepcopy(slam), copy.deepcopy(slam)
        used = a.update(seen_ids, seen_uv)
        assert used == _loop_update(b, seen_ids, seen_uv)
        assert _same(a.P, b.P) and _same(a.x, b.x)
        assert a.rng.bit_generator.state == b.rng.bit_generator.state
        assert [f.last_seen for f in a.features] == [f.last_seen for f in b.features]
        used_total += used
    assert used_total > 12 * 8  # the updates took observations


def test_batched_gating_with_few_candidates_and_a_noisier_camera():
    # small maps (fewer candidates than a batch, updates that run out of candidates),
    # a camera noise that is not 1 px (the generator's draws are scaled)
    config = SlamConfig(features_per_frame=5, max_state=200, seed=7, update_features=9,
                        camera=Camera(std_pxl=1.7))
    for slam, seen_ids, seen_uv in _states(config, 12):
        a, b = copy.deepcopy(slam), copy.deepcopy(slam)
        assert a.update(seen_ids, seen_uv) == _loop_update(b, seen_ids, seen_uv)
        assert _same(a.P, b.P) and _same(a.x, b.x)
        assert a.rng.bit_generator.state == b.rng.bit_generator.state


@pytest.mark.parametrize("size", [13, 127, 128, 300, 613])
def test_symmetrize_in_place_is_the_mean_with_the_transpose(size):
    rng = np.random.default_rng(size)
    P = rng.standard_normal((size, size))
    P[0, 1], P[1, 0] = 0.0, -0.0  # signed zeros
    slam = MonoSlam.__new__(MonoSlam)
    slam.P = P.copy()
    slam._symmetrize()
    want = P + P.T
    want *= 0.5
    assert _same(slam.P, want)


def test_kept_block_is_the_fancy_indexed_block_in_a_message_buffer():
    rng = np.random.default_rng(3)
    P = rng.standard_normal((100, 100))
    runs = [(0, 13), (19, 25), (37, 100)]
    keep = np.zeros(100, dtype=bool)
    for a, b in runs:
        keep[a:b] = True
    got = kept_block(P, runs)
    assert _same(got, P[np.ix_(keep, keep)])
    assert backing_array(got) is not None  # a request takes it without a copy
    assert to_float64_array(got) is backing_array(got)


def test_delete_features_keeps_the_same_rows_and_columns(full_map_states):
    slam = copy.deepcopy(full_map_states[-1][0])
    P, x, n = slam.P.copy(), slam.x.copy(), len(slam.features)
    order = sorted(range(n), key=lambda i: (slam.features[i].last_seen, slam.features[i].born))
    doomed = sorted(order[:5])
    keep = np.ones(P.shape[0], dtype=bool)
    for i in doomed:
        keep[CAMERA_STATE + 6 * i:CAMERA_STATE + 6 * i + 6] = False
    assert slam.delete_features(5) == 5
    assert _same(slam.P, P[np.ix_(keep, keep)]) and _same(slam.x, x[keep])
    assert len(slam.features) == n - 5


def _answer(slam: MonoSlam, n: int, rng) -> np.ndarray:
    """An augmented covariance with slam.P in its top-left block (as a right answer)."""
    N = slam.state_dim
    A = rng.standard_normal((N + 6 * n, N + 6 * n)) * 1e-3
    A = A + A.T
    A[:N, :N] = slam.P
    return A


def _predict_plain_and_buffered(slam, y, answer, n):
    """The filter predicted from ``answer`` as it adopts it by itself and through a
    prediction buffer bound to its prior: (plain, buffered)."""
    plain, fast = copy.deepcopy(slam), copy.deepcopy(slam)
    plain.adopt([], y, answer)
    fast.adopt([], y, answer, prediction_buffer(fast.P, n))
    plain.predict()
    fast.predict()
    return plain, fast


def test_predict_into_the_prediction_buffer_is_predict(full_map_states):
    rng = np.random.default_rng(5)
    slam = full_map_states[-1][0]
    answer = _answer(slam, 4, rng)
    answer.flags.writeable = False  # predict never writes into an answer
    plain, fast = _predict_plain_and_buffered(slam, rng.standard_normal((4, 6)), answer, 4)
    assert _same(fast.P, plain.P) and _same(fast.x, plain.x)
    assert fast.P is not answer and fast._prepared is None


def test_predict_falls_back_when_the_answer_is_not_of_the_prior(full_map_states):
    rng = np.random.default_rng(6)
    slam = full_map_states[-1][0]
    answer = _answer(slam, 2, rng)
    answer[20, 30] += 1e-9  # the top-left block differs from the prior in one value
    answer[30, 20] += 2e-9
    plain, fast = _predict_plain_and_buffered(slam, rng.standard_normal((2, 6)), answer, 2)
    assert _same(fast.P, plain.P)  # the whole answer symmetrised, as without the buffer
    assert fast.P[20, 30] == fast.P[30, 20] == (answer[20, 30] + answer[30, 20]) * 0.5


def test_update_with_the_measurements_ahead_is_the_update(full_map_states, monkeypatch):
    checked = 0
    calls = []
    original = MonoSlam._h_and_jacobians

    def counted(self, xv, ys):
        calls.append(len(ys))
        return original(self, xv, ys)

    for slam, seen_ids, seen_uv in full_map_states[2:]:
        # the filter is given after its prediction: the model ahead at its own state
        ahead = _evaluated_at(slam, slam.measurements_ahead(
            slam.x, [f.point_id for f in slam.features], seen_ids,
            slam.rng.bit_generator.state))
        a, b = copy.deepcopy(slam), copy.deepcopy(slam)
        calls.clear()
        monkeypatch.setattr(MonoSlam, "_h_and_jacobians", counted)
        got = a.update(seen_ids, seen_uv, ahead)
        monkeypatch.setattr(MonoSlam, "_h_and_jacobians", original)
        assert got == b.update(seen_ids, seen_uv)
        assert _same(a.P, b.P) and _same(a.x, b.x)
        assert a.rng.bit_generator.state == b.rng.bit_generator.state
        if ahead.candidates:
            # the first batch came from the model ahead; later batches only if needed
            assert len(calls) < -(-len(ahead.candidates) // a._batch())
            checked += 1
    assert checked > 5


def _evaluated_at(slam: MonoSlam, ahead: ekf.MeasurementsAhead) -> ekf.MeasurementsAhead:
    """The model ahead evaluated at the filter's own state (the update's camera)."""
    chunk = np.asarray(ahead.candidates[:slam._batch()], dtype=np.int64)
    starts = CAMERA_STATE + 6 * chunk
    h, H = slam._h_and_jacobians(slam.x[:CAMERA_STATE], slam.x[starts[:, None] + np.arange(6)])
    return ekf.MeasurementsAhead(slam.x.copy(), ahead.candidates, h, H)


def test_measurements_ahead_predict_the_camera_and_shuffle_as_the_frame(full_map_states):
    slam = copy.deepcopy(full_map_states[8][0])
    world = World(FULL_MAP.seed)
    seen_ids, _ = world.observe(world.pose(9 * FULL_MAP.dt), slam.cam)
    ahead = slam.measurements_ahead(slam.x, [f.point_id for f in slam.features], seen_ids,
                                    slam.rng.bit_generator.state)
    x_pred = slam.x.copy()
    x_pred[:CAMERA_STATE] = slam._fv(slam.x[:CAMERA_STATE])
    assert _same(ahead.x, x_pred)
    candidates = [i for i, f in enumerate(slam.features) if f.point_id in set(seen_ids.tolist())]
    state = slam.rng.bit_generator.state
    slam.rng.shuffle(candidates)
    assert ahead.candidates == candidates
    slam.rng.bit_generator.state = state  # the filter's own generator was not drawn from
    assert ahead.h.shape == (min(len(candidates), slam._batch()), 2)


def test_measurements_ahead_of_another_state_or_order_are_not_used(full_map_states):
    slam, seen_ids, seen_uv = full_map_states[10]
    ahead = _evaluated_at(slam, slam.measurements_ahead(
        slam.x, [f.point_id for f in slam.features], seen_ids, slam.rng.bit_generator.state))
    moved = ahead.x.copy()
    moved[0] += 1e-12
    wrong_h = ekf.MeasurementsAhead(ahead.x, ahead.candidates, ahead.h + 50.0, ahead.H)
    for stale in (ekf.MeasurementsAhead(moved, ahead.candidates, wrong_h.h, ahead.H),
                  ekf.MeasurementsAhead(ahead.x, ahead.candidates[::-1], wrong_h.h, ahead.H)):
        a, b = copy.deepcopy(slam), copy.deepcopy(slam)
        assert a.update(seen_ids, seen_uv, stale) == b.update(seen_ids, seen_uv)
        assert _same(a.P, b.P)
    # and a model ahead that does fit is what the update uses (here: a wrong one)
    a, b = copy.deepcopy(slam), copy.deepcopy(slam)
    a.update(seen_ids, seen_uv, wrong_h)
    b.update(seen_ids, seen_uv)
    assert not _same(a.x, b.x)


def test_overlapped_run_is_the_plain_run():
    """run_slam with the worker (the prediction buffer, the measurements ahead, the checks
    one frame later) gives the filter of run_slam without it, frame by frame."""
    def trajectory(overlap: bool):
        out = []
        caller = DirectCaller("golden", lanes=6)
        try:
            stats = run_slam(SlamConfig(**{**FULL_MAP.__dict__, "frames": 20}), caller, 0.0,
                             True, on_frame=lambda f, s, a: out.append((s.P.copy(), s.x.copy())),
                             overlap_checks=overlap)
        finally:
            caller.close()
        assert stats["ok"] and stats["golden_compared"] == 20
        return out

    plain, overlapped = trajectory(False), trajectory(True)
    assert len(plain) == len(overlapped) == 20
    for (P1, x1), (P2, x2) in zip(plain, overlapped, strict=True):
        assert _same(P1, P2) and _same(x1, x2)


@pytest.mark.parametrize("N, n, cols", [(13, 1, 13), (40, 3, 7), (120, 8, 13), (25, 2, 1)])
def test_own_jpj_is_the_dense_product(N, n, cols):
    rng = np.random.default_rng(N + n)
    A = rng.standard_normal((N, N))
    P = A @ A.T
    dydxv = np.zeros((n, 6, CAMERA_STATE))
    dydxv[:, :, :cols] = rng.standard_normal((n, 6, cols))
    dydhd = rng.standard_normal((n, 6, 3))
    padd = rng.standard_normal((n, 3, 3))
    padd = padd @ np.swapaxes(padd, 1, 2)
    J = np.zeros((N + 6 * n, N + 3 * n))
    J[:N, :N] = np.eye(N)
    J[N:, :CAMERA_STATE] = dydxv.reshape(6 * n, CAMERA_STATE)
    big = np.zeros((N + 3 * n, N + 3 * n))
    big[:N, :N] = P
    for k in range(n):
        J[N + 6 * k:N + 6 * k + 6, N + 3 * k:N + 3 * k + 3] = dydhd[k]
        big[N + 3 * k:N + 3 * k + 3, N + 3 * k:N + 3 * k + 3] = padd[k]
    want = J @ big @ J.T
    got = own_jpj(P, dydxv, dydhd, padd)
    assert np.max(np.abs(got - want)) <= 1e-14 * np.max(np.abs(want))
    assert _same(got[:N, :N], P)


def test_new_message_keeps_the_float64_arrays_it_is_given():
    from cov_accel_msgs.srv import ComputeCovariance

    values = array.array("d", range(169))
    request = new_message(ComputeCovariance.Request)
    request.p = values
    assert request.p is values
    plain = ComputeCovariance.Request(check_fields=False)
    plain.p = values
    assert plain.p is not values and plain.p == values  # what the generated setter does
    response = new_message(ComputeCovariance.Response)
    response.p = values
    assert response.p is values


FAULTS = """
import resource, numpy as np
from cov_accel_node.heap import keep_freed_memory
if {keep}:
    assert keep_freed_memory()
def faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt
worst = 0
for _ in range(6):
    a = np.ones(400_000)  # 3.2 MB, the size of a full map's covariance
    del a
    before = faults()
    b = np.ones(400_000)
    worst = max(worst, faults() - before)
    del b
print(worst)
"""


def test_keep_freed_memory_reuses_freed_arrays():
    def worst_faults(keep: bool) -> int:
        out = subprocess.run([sys.executable, "-c", FAULTS.format(keep=keep)], check=True,
                             capture_output=True, text=True, timeout=60)
        return int(out.stdout)

    assert worst_faults(True) < 50  # a page is 4 KB: 3.2 MB of fresh pages is ~780 faults
    assert worst_faults(False) > 500  # glibc's default gave it fresh pages


def test_seen_features_are_the_dictionary_lookup(full_map_states):
    slam, seen_ids, _ = full_map_states[-1]
    rng = np.random.default_rng(9)
    for ids in (seen_ids, rng.permutation(seen_ids), seen_ids[::3], seen_ids[:0],
                np.array([slam.features[4].point_id, -5, slam.features[0].point_id])):
        where = dict(zip(ids.tolist(), range(len(ids)), strict=True))
        want = [i for i, f in enumerate(slam.features) if f.point_id in where]
        got, at = slam._seen_features(np.asarray(ids))
        assert got == want
        assert at == {slam.features[i].point_id: where[slam.features[i].point_id] for i in want}
