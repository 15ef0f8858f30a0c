"""``plate_check.png``: the reference view(s) with the plate frame drawn, so a person sees the chosen frame at a glance.

Drawn on each reference view (colour): the detected inner corners (cyan dots), the named origin corner (yellow
ring, labelled with its plate coordinates), the plate's x (red) and y (green) axes as arrows of three squares
from the plate origin, or from the origin corner when the plate origin is outside the image (the projection
is π(K, d, R, t; X_p) of the calibrated camera), and a line saying how the frame was named and how well the pose
is known. Several views are laid side by side, scaled to a common height.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.detect import as_gray
from ilcframe.vision.plate_frame import PlateFrameSpec, PlatePose

RED, GREEN, YELLOW, CYAN, WHITE = (40, 40, 230), (40, 200, 40), (0, 220, 255), (230, 200, 0), (255, 255, 255)


def text(img: np.ndarray, s: str, org: tuple[int, int], scale: float, colour: tuple[int, int, int]) -> None:
    """``s`` at ``org`` (bottom-left of the text, px) on a dark box, so it reads over any background."""
    th = max(1, round(1.6 * scale))
    (w, h), base = cv2.getTextSize(s, cv2.FONT_HERSHEY_SIMPLEX, scale, th)
    x, y = org
    x = int(np.clip(x, 0, max(0, img.shape[1] - w - 4)))
    y = int(np.clip(y, h + 4, img.shape[0] - base - 2))
    box = img[y - h - 3 : y + base + 1, max(0, x - 3) : x + w + 3]
    box[:] = (box * 0.35).astype(img.dtype)
    cv2.putText(img, s, (x, y), cv2.FONT_HERSHEY_SIMPLEX, scale, colour, th, cv2.LINE_AA)


def upscaled(gray: np.ndarray, min_width: int = 1100) -> tuple[np.ndarray, float]:
    """A BGR copy of ``gray`` enlarged by an integer factor to at least ``min_width`` (for legible drawings), and
    the factor f: an image point (u, v) is at ((u + 0.5) f − 0.5, (v + 0.5) f − 0.5) in the copy."""
    f = max(1, int(np.ceil(min_width / gray.shape[1])))
    big = gray if f == 1 else cv2.resize(gray, None, fx=f, fy=f, interpolation=cv2.INTER_LINEAR)
    return cv2.cvtColor(big, cv2.COLOR_GRAY2BGR), float(f)


def draw_view(
    image: np.ndarray, camera: PinholeCamera, pose: PlatePose, view: int, spec: PlateFrameSpec, square: float
) -> np.ndarray:
    """One reference view (H, W) uint8 → BGR with the plate frame drawn (enlarged to >= 1100 px wide)."""
    gray = as_gray(image, name="reference view")
    H, W = gray.shape
    out, f = upscaled(gray)
    s = out.shape[1] / 1500  # text scale

    def px(p: np.ndarray) -> tuple[int, int]:
        return round((p[0] + 0.5) * f - 0.5), round((p[1] + 0.5) * f - 0.5)

    b = pose.boards[view]
    r = max(2, round(out.shape[1] / 500))
    for p in b.image_px:
        cv2.circle(out, px(p), r, CYAN, -1, cv2.LINE_AA)
    anchor = b.plate_m[b.anchor]
    a_px = px(b.image_px[b.anchor])
    cv2.circle(out, a_px, 4 * r, YELLOW, max(2, r), cv2.LINE_AA)
    text(
        out,
        f"{spec.origin_corner} corner ({anchor[0]:+.3f}, {anchor[1]:+.3f}) m",
        (a_px[0] - 8 * r, a_px[1] + 16 * r),
        0.9 * s,
        YELLOW,
    )
    base = np.zeros(3)
    o_px = camera.project(base[None])[0]
    if not (0 <= o_px[0] < W and 0 <= o_px[1] < H):
        base = anchor.copy()
    L = 3 * square
    ends = camera.project(base + np.array([[0, 0, 0], [L, 0, 0], [0, L, 0]]))
    p0 = px(ends[0])
    for e, colour, name in ((ends[1], RED, "x"), (ends[2], GREEN, "y")):
        p1 = px(e)
        cv2.arrowedLine(out, p0, p1, colour, max(3, r), cv2.LINE_AA, tipLength=0.12)
        d = np.array(p1, float) - p0
        d = d / max(np.linalg.norm(d), 1e-9)
        text(out, name, (round(p1[0] + 25 * s * d[0] - 8 * s), round(p1[1] + 25 * s * d[1] + 10 * s)), 1.3 * s, colour)
    label = "plate origin (0, 0)" if not np.any(base) else "axes at the origin corner (plate origin not in view)"
    cv2.circle(out, p0, 2 * r, WHITE, -1, cv2.LINE_AA)
    text(out, label, (p0[0] + 4 * r, p0[1] - 4 * r), 0.8 * s, WHITE)
    lines = [
        f"plate frame: x {spec.x_axis}, y {spec.y_axis}, z toward the camera; "
        f"{spec.origin_corner} inner corner at ({spec.origin_xy[0]:+.3f}, {spec.origin_xy[1]:+.3f}) m",
        f"view {view + 1} of {len(pose.boards)}: reprojection {pose.per_view_rms_px[view]:.3f} px;  plate pose "
        f"+-{pose.tilt_sigma_deg:.3f} deg tilt, +-{pose.corner_sigma_mm:.3f} mm over the board (1 sigma)",
    ]
    for i, line in enumerate(lines):
        text(out, line, (round(10 * s), round((34 + 34 * i) * s)), 0.75 * s, WHITE)
    return out


def write_plate_check(
    path: str | Path,
    images: list[np.ndarray],
    camera: PinholeCamera,
    pose: PlatePose,
    specs: list[PlateFrameSpec],
    square: float,
    max_width: int = 1600,
) -> Path:
    """Draw every reference view (:func:`draw_view`), lay them side by side and write a PNG; returns its path."""
    views = [draw_view(im, camera, pose, i, sp, square) for i, (im, sp) in enumerate(zip(images, specs))]
    h = min(v.shape[0] for v in views)
    views = [cv2.resize(v, (round(v.shape[1] * h / v.shape[0]), h), interpolation=cv2.INTER_AREA) for v in views]
    strip = np.concatenate(views, axis=1)
    if strip.shape[1] > max_width:
        f = max_width / strip.shape[1]
        strip = cv2.resize(strip, (max_width, round(strip.shape[0] * f)), interpolation=cv2.INTER_AREA)
    path = Path(path)
    if not cv2.imwrite(str(path), strip):
        raise OSError(f"could not write {path}")
    return path
