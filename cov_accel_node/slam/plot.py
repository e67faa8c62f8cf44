"""The SLAM demo's end-of-run PNG (matplotlib, Agg backend): a top view of the map (x-z
plane; the camera moves along +z) with each feature's 3-sigma ellipse (the x-z marginal
of its point covariance, i.e. the outline of the 3-sigma ellipsoid seen from above) and
the estimated and true camera paths; below, the service latency and the engine's cycles
per frame."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 - after the backend choice
import numpy as np  # noqa: E402
from matplotlib.patches import Ellipse  # noqa: E402

from cov_accel_node.slam.map_geometry import SIGMA, age_colour  # noqa: E402
from cov_accel_node.slam.map_output import MapHistory  # noqa: E402

XZ = [0, 2]


def top_view_ellipse(covariance: np.ndarray, sigma: float = SIGMA):
    """(width, height, angle in degrees) of the sigma ellipse of the x-z marginal of a 3x3
    covariance, as matplotlib's Ellipse takes them (x horizontal, z vertical)."""
    C2 = np.asarray(covariance)[np.ix_(XZ, XZ)]
    values, vectors = np.linalg.eigh(C2)
    values = np.clip(values, 0.0, None)
    major = vectors[:, 1]
    angle = float(np.degrees(np.arctan2(major[1], major[0])))
    return 2 * sigma * float(np.sqrt(values[1])), 2 * sigma * float(np.sqrt(values[0])), angle


def write_png(history: MapHistory, path: str | Path, title: str = "") -> Path:
    path = Path(path)
    fig, (top, per_frame) = plt.subplots(2, 1, figsize=(8, 10),
                                         gridspec_kw={"height_ratios": [3, 1.3]})
    est = np.array(history.estimated).reshape(-1, 3)
    truth = np.array(history.truth).reshape(-1, 3)
    for view in history.views:
        e = view.ellipsoid
        width, height, angle = top_view_ellipse(e.covariance)
        top.add_patch(Ellipse((e.center[0], e.center[2]), width, height, angle=angle,
                              facecolor=(*age_colour(view.age), 0.25),
                              edgecolor=(*age_colour(view.age), 0.9), linewidth=0.6))
        top.plot(e.center[0], e.center[2], ".", color="k", markersize=2)
    top.plot(truth[:, 0], truth[:, 2], "--", color="0.4", linewidth=1, label="true camera path")
    top.plot(est[:, 0], est[:, 2], "-", color="tab:green", linewidth=1.5,
             label="estimated camera path")
    if len(est):
        top.plot(est[-1, 0], est[-1, 2], "^", color="tab:red", markersize=8,
                 label="camera (last frame)")
    centers = np.array([v.ellipsoid.center for v in history.views]).reshape(-1, 3)
    pts = np.vstack([est, centers]) if len(centers) else est
    if len(pts):
        lo, hi = pts[:, [0, 2]].min(axis=0), pts[:, [0, 2]].max(axis=0)
        pad = 0.1 * max(float(np.max(hi - lo)), 1.0)
        top.set_xlim(lo[0] - pad, hi[0] + pad)
        top.set_ylim(lo[1] - pad, hi[1] + pad)
    top.set_aspect("equal", adjustable="box")
    top.set_xlabel("x (m)")
    top.set_ylabel("z, forward (m)")
    top.set_title(title or f"map after {len(history.frames)} frames: {len(history.views)} "
                  f"features, 3-sigma ellipses (colour: age, yellow new, blue old)",
                  fontsize=9)
    top.legend(loc="lower right", fontsize=8)
    top.grid(True, linewidth=0.3)

    frames = np.array([r.frame for r in history.frames])
    latency = np.array([r.latency_s * 1e3 for r in history.frames])
    cycles = np.array([r.total_cycles for r in history.frames], dtype=float)
    asked = ~np.isnan(latency)
    per_frame.plot(frames[asked], latency[asked], "o-", color="tab:blue", markersize=3,
                   label="service latency")
    per_frame.set_xlabel("frame")
    per_frame.set_ylabel("latency (ms)", color="tab:blue")
    per_frame.grid(True, linewidth=0.3)
    twin = per_frame.twinx()
    twin.plot(frames[asked], cycles[asked], "s-", color="tab:orange", markersize=3,
              label="engine cycles")
    twin.set_ylabel(f"cycles ({history.backend or '?'} backend)", color="tab:orange")
    per_frame.set_title("per frame: latency and cycles of the covariance augmentation",
                        fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
