"""``vision check``: one sheet a person can read to trust (or distrust) the pose estimates of a folder of frames.

Top: a grid of frames (valid ones evenly spread over the folder, then every invalid one up to half the cells),
each zoomed on its markers, with the detected marker centres (cyan rings), the layout placed at the estimated
pose and projected back through the calibrated camera (magenta triangle and crosses: where the markers should be
if the pose is right, so a misfit shows as a cross off its ring), the object's x / y axes at the pose (red /
green, 30 mm), and a caption ``x, y, theta, residual``; an invalid frame gets a red frame, the markers that were
found (orange rings) and its reason.
Bottom: the histogram of the fit residuals (RMS over the three markers of |R p_i + t − q_i|, mm) of every valid
frame, the ``max_residual_m`` threshold marked, and the valid count.
"""

from __future__ import annotations

import io
import textwrap
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.plate_check import CYAN, GREEN, RED, WHITE, text
from ilcframe.vision.pose import PoseEstimate
from ilcframe.vision.scene import MarkerLayout, transform_points

MAGENTA, ORANGE = (220, 60, 220), (0, 150, 255)


@dataclass(frozen=True)
class FrameResult:
    """One frame of a folder: its name, its estimate (None when the file could not be used) and why not."""

    name: str
    estimate: PoseEstimate | None
    error: str = ""

    @property
    def valid(self) -> bool:
        return self.estimate is not None and self.estimate.valid

    @property
    def reason(self) -> str:
        return self.error if self.estimate is None else self.estimate.reason


def pick(results: list[FrameResult], cells: int) -> list[int]:
    """Indices of the frames to show: invalid ones (at most half the cells), then valid ones evenly spread."""
    bad = [i for i, r in enumerate(results) if not r.valid][: cells // 2]
    good = [i for i, r in enumerate(results) if r.valid]
    n_good = min(len(good), cells - len(bad))
    chosen = [good[round(k)] for k in np.linspace(0, len(good) - 1, n_good)] if n_good else []
    return sorted(set(chosen) | set(bad))


def draw_frame(
    image: np.ndarray | None,
    res: FrameResult,
    camera: PinholeCamera,
    layout: MarkerLayout,
    width: int,
    zoom: float = 0.45,
) -> np.ndarray:
    """One cell (BGR, ``width`` wide, the frame's aspect) for frame ``res``: the part of the frame ``zoom`` times
    its size around the detected markers (the whole frame when none was found)."""
    W, H = camera.size
    est = res.estimate
    x0, y0, w, h = 0, 0, W, H  # the part of the frame shown: around the markers when there are any
    seen = np.zeros((0, 2))
    if est is not None:
        seen = est.markers_px[np.all(np.isfinite(est.markers_px), axis=1)] if est.valid else est.blobs_px
    if len(seen):
        w, h = round(W * zoom), round(H * zoom)
        c = seen.mean(axis=0)
        x0 = int(np.clip(round(c[0] - w / 2), 0, W - w))
        y0 = int(np.clip(round(c[1] - h / 2), 0, H - h))
    f = width / w
    if image is None:
        cell = np.full((round(h * f), width, 3), 40, np.uint8)
    else:
        crop = image[y0 : y0 + h, x0 : x0 + w]
        interp = cv2.INTER_AREA if f < 1 else cv2.INTER_LINEAR
        cell = cv2.cvtColor(cv2.resize(crop, (width, round(h * f)), interpolation=interp), cv2.COLOR_GRAY2BGR)

    def px(p: np.ndarray) -> tuple[int, int]:
        return round((p[0] - x0 + 0.5) * f - 0.5), round((p[1] - y0 + 0.5) * f - 0.5)

    s = width / 900
    r_px = layout.radius * camera.pixels_per_metre(layout.face_height) * f
    if est is not None:
        for m in est.markers_px:
            if np.all(np.isfinite(m)):
                cv2.circle(cell, px(m), max(3, round(r_px * 1.6)), CYAN, max(1, round(2 * s)), cv2.LINE_AA)
    if est is not None and est.valid:
        h = layout.face_height
        pred = camera.project_at_height(transform_points(layout.positions_obj, est.pose), h)
        pts = np.array([px(p) for p in pred], np.int32)
        cv2.polylines(cell, [pts], True, MAGENTA, max(1, round(1.5 * s)), cv2.LINE_AA)
        for p in pts:
            cv2.drawMarker(cell, tuple(int(v) for v in p), MAGENTA, cv2.MARKER_CROSS, max(6, round(r_px)), 1)
        c, sn = np.cos(est.pose[2]), np.sin(est.pose[2])
        o = est.pose[:2]
        axes = camera.project_at_height(np.array([o, o + 0.03 * np.array([c, sn]), o + 0.03 * np.array([-sn, c])]), h)
        for end, colour in ((axes[1], RED), (axes[2], GREEN)):
            cv2.arrowedLine(cell, px(axes[0]), px(end), colour, max(2, round(2 * s)), cv2.LINE_AA, tipLength=0.2)
        cap = (
            f"{res.name}: x {est.pose[0] * 1e3:+.2f} mm, y {est.pose[1] * 1e3:+.2f} mm, "
            f"theta {np.rad2deg(est.pose[2]):+.2f} deg, residual {est.residual * 1e3:.3f} mm"
        )
        text(cell, cap, (round(6 * s), cell.shape[0] - round(10 * s)), 0.7 * s, WHITE)
    else:
        for m in seen:  # the markers that were found, in orange
            cv2.circle(cell, px(m), max(3, round(r_px * 1.6)), ORANGE, max(1, round(2 * s)), cv2.LINE_AA)
        cv2.rectangle(cell, (0, 0), (cell.shape[1] - 1, cell.shape[0] - 1), RED, max(3, round(6 * s)))
        lines = textwrap.wrap(f"{res.name}: INVALID - {res.reason}", 70)[:4]
        for i, line in enumerate(lines):
            y = cell.shape[0] - round((10 + 30 * (len(lines) - 1 - i)) * s)
            text(cell, line, (round(10 * s), y), 0.7 * s, (80, 80, 255))
    return cell


def residual_histogram(results: list[FrameResult], max_residual_m: float, width: int, height: int) -> np.ndarray:
    """The residual histogram (BGR, width × height) drawn by matplotlib (Agg)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    res = np.array([r.estimate.residual for r in results if r.valid and r.estimate is not None]) * 1e3
    n_valid, n = len(res), len(results)
    dpi = 100
    fig, ax = plt.subplots(figsize=(width / dpi, height / dpi), dpi=dpi)
    if n_valid:
        ax.hist(res, bins=min(40, max(5, n_valid // 3)), color="#3080c0", edgecolor="white")
    top = float(res.max()) * 1.3 if n_valid else max_residual_m * 1e3
    thr = max_residual_m * 1e3
    if thr <= top * 1.5:
        ax.axvline(thr, color="#c03030", ls="--", label=f"max_residual {thr:.2f} mm (frames above: invalid)")
        top = max(top, thr * 1.1)
    else:
        ax.plot([], [], " ", label=f"max_residual {thr:.2f} mm (off the scale)")
    med = f", median {np.median(res):.3f} mm, max {res.max():.3f} mm" if n_valid else ""
    ax.set_title(f"fit residual of the {n_valid} valid frames of {n} ({100 * n_valid / max(n, 1):.1f} %){med}")
    ax.set_xlabel("RMS marker residual after the rigid fit, mm")
    ax.set_ylabel("frames")
    ax.set_xlim(0, top)
    ax.legend(loc="upper right")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    img = cv2.imdecode(np.frombuffer(buf.getvalue(), np.uint8), cv2.IMREAD_COLOR)
    return cv2.resize(img, (width, height), interpolation=cv2.INTER_AREA)


def write_check_sheet(
    path: str | Path,
    results: list[FrameResult],
    images: dict[int, np.ndarray | None],
    camera: PinholeCamera,
    layout: MarkerLayout,
    max_residual_m: float,
    columns: int = 3,
    cell_width: int = 600,
) -> Path:
    """Lay the cells of ``images`` (index → frame, those chosen by :func:`pick`) in a grid over the histogram and
    write a PNG; returns its path."""
    cells = [draw_frame(images[i], results[i], camera, layout, cell_width) for i in sorted(images)]
    H = max(c.shape[0] for c in cells) if cells else 0
    rows = []
    for k in range(0, len(cells), columns):
        row = [np.pad(c, ((0, H - c.shape[0]), (0, 0), (0, 0))) for c in cells[k : k + columns]]
        row += [np.zeros((H, cell_width, 3), np.uint8)] * (columns - len(row))
        rows.append(np.concatenate(row, axis=1))
    width = columns * cell_width
    hist = residual_histogram(results, max_residual_m, width, round(width * 0.28))
    sheet = np.concatenate([*rows, hist], axis=0)
    path = Path(path)
    if not cv2.imwrite(str(path), sheet):
        raise OSError(f"could not write {path}")
    return path
