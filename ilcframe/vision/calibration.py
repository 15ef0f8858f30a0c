"""Camera calibration and the plate's pose, from checkerboard images (rendered or from a real camera).

Intrinsics: Zhang's method as implemented by ``cv2.calibrateCamera``: for views v with board corners X_i
(board frame, z = 0) and detected corners x_vi, minimise the reprojection error

    Σ_v Σ_i | x_vi − π(K, d, R_v, t_v; X_i) |²

over K (fx, fy, cx, cy), the distortion d = (k1, k2, p1, p2, k3) (k3 fixed at 0 by default) and the view poses.
Corners are found by ``cv2.findChessboardCorners`` (``findChessboardCornersSB`` as the fallback) and refined by
``cv2.cornerSubPix`` (on rendered boards about 0.1 px RMS; the SB detector's own sub-pixel corners were ~0.3 px).
Views whose RMS error exceeds 3× the median are dropped and the fit redone.

Plate pose: reference views of a board lying on the plate, the plate frame named in image terms (the origin
corner and the image directions of x and y, default: bottom-left, right, up), solved by ``cv2.solvePnP``:
:mod:`ilcframe.vision.plate_frame`.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from omegaconf import OmegaConf

from ilcframe.errors import IlcError
from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.checkerboard import board_corners
from ilcframe.vision.detect import as_gray
from ilcframe.vision.plate_frame import (
    DEFAULT_CORNER,
    DEFAULT_X,
    DEFAULT_Y,
    PlateFrameError,
    PlateFrameSpec,
    PlatePose,
    order_board,
    solve_plate_pose,
)

log = logging.getLogger(__name__)


class CalibrationError(IlcError, ValueError):
    """Calibration or plate-pose estimation could not be done from the given images."""


@dataclass(frozen=True)
class CalibrationResult:
    """K (3, 3), dist (5,), image size (width, height), overall and per-view RMS reprojection error (px)."""

    K: np.ndarray
    dist: np.ndarray
    size: tuple[int, int]
    rms_px: float
    per_view_rms_px: np.ndarray
    views_used: list[str] = field(default_factory=list)
    views_rejected: list[str] = field(default_factory=list)


def find_corners(image: np.ndarray, pattern: tuple[int, int]) -> np.ndarray | None:
    """Inner corners (cols · rows, 2) px in OpenCV's order, or None when the board is not found."""
    gray = as_gray(image, name="checkerboard image")
    ok, corners = cv2.findChessboardCorners(
        gray, tuple(pattern), flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    )
    if not ok:  # the sector-based detector finds boards the classic one misses (blur, low contrast)
        ok, corners = cv2.findChessboardCornersSB(
            gray, tuple(pattern), flags=cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE
        )
        if not ok:
            return None
    # refine in a window a little smaller than a square
    side = np.median(np.linalg.norm(np.diff(corners.reshape(-1, 2), axis=0), axis=1))
    half = int(np.clip(0.35 * side, 3, 10))
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-5)
    corners = cv2.cornerSubPix(gray, corners.astype(np.float32), (half, half), (-1, -1), crit)
    return corners.reshape(-1, 2).astype(np.float64)


def calibrate(
    images: Sequence[np.ndarray],
    pattern: tuple[int, int],
    square: float,
    names: Sequence[str] | None = None,
    fix_k3: bool = True,
) -> CalibrationResult:
    """Calibrate from checkerboard views (each (H, W) or (H, W, 3) uint8) with ``pattern`` inner corners
    (cols, rows) of ``square`` m. Raises CalibrationError naming the views when fewer than 5 are usable."""
    pattern = (int(pattern[0]), int(pattern[1]))
    if pattern[0] == pattern[1] or min(pattern) < 3:
        raise CalibrationError(f"pattern {pattern}: needs different cols and rows, both >= 3")
    names = list(names) if names is not None else [f"view {i}" for i in range(len(images))]
    if not images:
        raise CalibrationError("no calibration images given")
    size = None
    obj, img, used, missing = [], [], [], []
    X = board_corners(pattern, square).astype(np.float32)
    for name, im in zip(names, images):
        g = as_gray(im, name=name)
        if size is None:
            size = (g.shape[1], g.shape[0])
        elif (g.shape[1], g.shape[0]) != size:
            raise CalibrationError(f"{name}: size {g.shape[1]}x{g.shape[0]} differs from the first view's {size}")
        c = find_corners(g, pattern)
        if c is None:
            missing.append(name)
            continue
        obj.append(X)
        img.append(c.astype(np.float32).reshape(-1, 1, 2))
        used.append(name)
    if missing:
        log.warning("checkerboard %s not found in %d view(s): %s", pattern, len(missing), ", ".join(missing))
    if len(obj) < 5:
        raise CalibrationError(
            f"only {len(obj)} of {len(images)} views show the {pattern[0]}x{pattern[1]} checkerboard (need 5); "
            f"not found in: {', '.join(missing) or '-'}. Check --pattern (inner corners, cols x rows)"
        )
    flags = cv2.CALIB_FIX_K3 if fix_k3 else 0
    rejected = list(missing)
    for _ in range(2):
        rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(obj, img, size, None, None, flags=flags)
        per_view = np.array(
            [
                np.sqrt(np.mean(np.sum((cv2.projectPoints(o, r, t, K, dist)[0] - i).reshape(-1, 2) ** 2, axis=1)))
                for o, i, r, t in zip(obj, img, rvecs, tvecs)
            ]
        )
        bad = per_view > 3 * np.median(per_view)
        if not bad.any() or len(obj) - bad.sum() < 5:
            break
        rejected += [n for n, b in zip(used, bad) if b]
        obj = [o for o, b in zip(obj, bad) if not b]
        img = [i for i, b in zip(img, bad) if not b]
        used = [n for n, b in zip(used, bad) if not b]
    return CalibrationResult(K, dist.reshape(-1)[:5], size, float(rms), per_view, used, rejected)


def plate_pose_from_view(
    image: np.ndarray,
    K: np.ndarray,
    dist: np.ndarray,
    pattern: tuple[int, int],
    square: float,
    origin_xy: Sequence[float],
    origin_corner: str = DEFAULT_CORNER,
    x_axis: str = DEFAULT_X,
    y_axis: str = DEFAULT_Y,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Plate→camera (R (3, 3), t (3,)) and the RMS reprojection error (px) from one reference view of a board
    lying on the plate, its ``origin_corner`` inner corner (default: nearest the image's bottom-left) at plate
    point ``origin_xy``, plate x / y along the image directions ``x_axis`` / ``y_axis`` (default right / up)."""
    spec = PlateFrameSpec(tuple(origin_xy), origin_corner, x_axis, y_axis)  # type: ignore[arg-type]
    p = plate_pose_from_views([image], K, dist, pattern, square, [spec])
    return p.R, p.t, p.rms_px


def plate_pose_from_views(
    images: Sequence[np.ndarray],
    K: np.ndarray,
    dist: np.ndarray,
    pattern: tuple[int, int],
    square: float,
    specs: Sequence[PlateFrameSpec],
    names: Sequence[str] | None = None,
) -> PlatePose:
    """The plate pose shared by several reference views (each with its own :class:`PlateFrameSpec`; see
    :mod:`ilcframe.vision.plate_frame`), with its uncertainty."""
    if len(specs) != len(images):
        raise CalibrationError(f"{len(images)} reference view(s) but {len(specs)} origin(s): give one per view")
    names = list(names) if names is not None else [f"reference view {i}" for i in range(len(images))]
    boards = []
    for name, im, spec in zip(names, images, specs):
        corners = find_corners(as_gray(im, name=name), pattern)
        if corners is None:
            raise CalibrationError(
                f"{name}: the {pattern[0]}x{pattern[1]} checkerboard was not found (check the reference "
                "pattern: inner corners, cols x rows)"
            )
        try:
            boards.append(order_board(corners, pattern, square, spec))
        except PlateFrameError as e:
            raise CalibrationError(f"{name}: {e}") from None
    try:
        return solve_plate_pose(boards, K, dist)
    except PlateFrameError as e:
        raise CalibrationError(str(e)) from None


# -- camera files ------------------------------------------------------------------------------------------
def save_camera_file(
    path: str | Path,
    result: CalibrationResult,
    plate_pose: tuple[np.ndarray, np.ndarray] | None,
    info: dict | None = None,
) -> None:
    """Write a camera file: resolution, intrinsics (the ``camera.intrinsics`` keys), optional plate pose."""
    K, d = result.K, result.dist
    doc: dict = {
        "resolution": [int(result.size[0]), int(result.size[1])],
        "intrinsics": {
            "fx": float(K[0, 0]),
            "fy": float(K[1, 1]),
            "cx": float(K[0, 2]),
            "cy": float(K[1, 2]),
            "distortion": [float(v) for v in d],
        },
        "calibration_info": {
            "rms_px": result.rms_px,
            "views_used": len(result.views_used),
            "views_rejected": list(result.views_rejected),
            **(info or {}),
        },
    }
    if plate_pose is not None:
        rvec = cv2.Rodrigues(np.asarray(plate_pose[0], float))[0].reshape(3)
        doc["plate_pose"] = {"rvec": [float(v) for v in rvec], "tvec_m": [float(v) for v in plate_pose[1]]}
    Path(path).write_text(
        "# camera file written by `python -m ilcframe.vision calibrate`\n" + OmegaConf.to_yaml(OmegaConf.create(doc))
    )


def load_camera_file(path: str | Path) -> tuple[PinholeCamera | None, np.ndarray, np.ndarray, tuple[int, int]]:
    """Read a camera file → (camera with plate pose or None if the file has none, K (3, 3), dist (5,), size)."""
    p = Path(path)
    if not p.is_file():
        raise CalibrationError(f"camera file {p} does not exist; write one with `python -m ilcframe.vision calibrate`")
    try:
        doc = OmegaConf.to_container(OmegaConf.load(p))
        i = doc["intrinsics"]
        K = np.array([[i["fx"], 0.0, i["cx"]], [0.0, i["fy"], i["cy"]], [0.0, 0.0, 1.0]], float)
        dist = np.array(i["distortion"], float).reshape(-1)
        size = (int(doc["resolution"][0]), int(doc["resolution"][1]))
        cam = None
        if "plate_pose" in doc:
            R = cv2.Rodrigues(np.array(doc["plate_pose"]["rvec"], float).reshape(3, 1))[0]
            cam = PinholeCamera(K, dist, size, R, np.array(doc["plate_pose"]["tvec_m"], float).reshape(3))
        if not (np.all(np.isfinite(K)) and np.all(np.isfinite(dist)) and dist.size == 5 and min(size) > 0):
            raise ValueError("intrinsics must be finite numbers (5 distortion coefficients), resolution positive")
    except Exception as e:  # any parse or structure problem is the same error for the user
        raise CalibrationError(
            f"camera file {p}: not a camera file ({type(e).__name__}: {e}); it needs "
            "resolution and intrinsics {fx, fy, cx, cy, distortion}"
        ) from None
    return cam, K, dist, size
