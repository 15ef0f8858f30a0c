"""Rendered checkerboards for calibrating the emulated camera, drawn like every other scene (SPEC §1 camera).

Board frame: x along the ``cols`` inner corners, y along the ``rows``, z = x × y out of the printed face;
inner corner (i, j) at (i s, j s, 0), i < cols, j < rows. Square (a, b), a = 0..cols, b = 0..rows, covers
[(a−1) s, a s] × [(b−1) s, b s] and is black when a + b is even, so the square diagonally before corner (0, 0)
is black (a 180° turn swaps the colours there when cols + 1 and rows + 1 differ in parity; the plate frame is
not read from the printing but named in the image, :mod:`ilcframe.vision.plate_frame`). A white margin of one
square surrounds the pattern.

A board pose is (R_cb, t_cb): X_c = R_cb X_b + t_cb. Views for calibration are drawn by
:func:`sample_board_poses`: the board centre on a ray through a random pixel of the central image area at a
random depth, facing the camera and tilted by 10°–40° about a random in-plane axis, turned by up to ±30°.
"""

from __future__ import annotations

import cv2
import numpy as np

from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.config import RenderConfig
from ilcframe.vision.raster import Layer, Sensor, bbox, paint, subdivide

#: edges are split into pieces this long (px) so lens distortion bends them
STEP_PX = 4.0


def board_corners(pattern: tuple[int, int], square: float) -> np.ndarray:
    """Inner corners in the board frame, (cols · rows, 3), row by row (OpenCV's order)."""
    cols, rows = pattern
    j, i = np.mgrid[0:rows, 0:cols]
    return np.c_[i.ravel() * square, j.ravel() * square, np.zeros(cols * rows)]


def _board_polygons(pattern: tuple[int, int], square: float, step: float) -> tuple[np.ndarray, list[np.ndarray]]:
    cols, rows = pattern
    s = square
    white = np.array(
        [[-2 * s, -2 * s], [(cols + 1) * s, -2 * s], [(cols + 1) * s, (rows + 1) * s], [-2 * s, (rows + 1) * s]]
    )
    black = []
    for a in range(cols + 1):
        for b in range(rows + 1):
            if (a + b) % 2 == 0:
                x0, y0 = (a - 1) * s, (b - 1) * s
                black.append(subdivide(np.array([[x0, y0], [x0 + s, y0], [x0 + s, y0 + s], [x0, y0 + s]]), step))
    return subdivide(white, step), black


def render_board(
    camera: PinholeCamera,
    render_cfg: RenderConfig,
    R_cb: np.ndarray,
    t_cb: np.ndarray,
    pattern: tuple[int, int],
    square: float,
    rng: np.random.Generator,
    sensor: Sensor | None = None,
    supersample: int = 8,
) -> np.ndarray:
    """An (H, W) uint8 frame of the board at pose (R_cb, t_cb) in front of the plate, its region drawn
    ``supersample``× (8: corners within ~0.08 px; at 4 the fill's sub-pixel rounding biases them by ~0.1 px)
    and the whole frame exposed by the sensor model of ``render_cfg``."""
    W, H = camera.size
    if sensor is None:
        sensor = Sensor(
            W,
            H,
            render_cfg.blur_sigma_px,
            render_cfg.vignetting,
            render_cfg.gradient,
            render_cfg.read_noise_dn,
            render_cfg.shot_noise_gain,
            int(rng.integers(2**31)),
        )
    view = camera.with_pose(R_cb, t_cb)
    white, black = _board_polygons(pattern, square, STEP_PX / camera.pixels_per_metre())
    proj = [view.project_at_height(p, 0.0) for p in [white, *black]]
    layers = [
        Layer([proj[0]], round(255 * render_cfg.object_level)),
        Layer(proj[1:], round(255 * render_cfg.marker_level)),
    ]
    radiance = np.full((H, W), round(255 * render_cfg.plate_level), np.uint8)
    region = bbox(proj[0], 2.0, W, H)
    if region is not None:
        x0, y0, w, h = region
        radiance[y0 : y0 + h, x0 : x0 + w] = paint(radiance[y0 : y0 + h, x0 : x0 + w], (x0, y0), layers, supersample)
    return sensor.expose(radiance, (0, 0, W, H), rng)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    return cv2.Rodrigues((axis / np.linalg.norm(axis) * angle).reshape(3, 1))[0]


def sample_board_poses(
    camera: PinholeCamera,
    pattern: tuple[int, int],
    square: float,
    n: int,
    rng: np.random.Generator,
    depth: tuple[float, float] = (0.35, 0.70),
    margin_px: float = 12.0,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` board poses (R_cb (3, 3), t_cb (3,)) fully inside the image, for calibration."""
    W, H = camera.size
    cols, rows = pattern
    centre_b = np.array([(cols - 1) * square / 2, (rows - 1) * square / 2, 0.0])
    outline = np.array([[-2, -2], [cols + 1, -2], [cols + 1, rows + 1], [-2, rows + 1]], float) * square
    outline = np.c_[outline, np.zeros(4)]
    front = np.diag([1.0, -1.0, -1.0])  # board x → image right, y → image up, z → toward the camera
    K_inv = np.linalg.inv(camera.K)
    poses: list[tuple[np.ndarray, np.ndarray]] = []
    for _ in range(200 * n):
        if len(poses) == n:
            break
        px = np.array([rng.uniform(0.2, 0.8) * W, rng.uniform(0.2, 0.8) * H, 1.0])
        centre_c = K_inv @ px * rng.uniform(*depth)
        phi = rng.uniform(0, 2 * np.pi)
        tilt = _rotation(np.array([np.cos(phi), np.sin(phi), 0.0]), np.deg2rad(rng.uniform(10, 40)))
        turn = _rotation(np.array([0.0, 0.0, 1.0]), np.deg2rad(rng.uniform(-30, 30)))
        R = tilt @ front @ turn
        t = centre_c - R @ centre_b
        corners_c = outline @ R.T + t
        if np.any(corners_c[:, 2] <= 0.05):
            continue
        uv = camera.with_pose(R, t).project(outline)
        if np.all(
            (uv[:, 0] > margin_px) & (uv[:, 0] < W - margin_px) & (uv[:, 1] > margin_px) & (uv[:, 1] < H - margin_px)
        ):
            poses.append((R, t))
    if len(poses) < n:
        raise ValueError(
            f"could place only {len(poses)} of {n} calibration boards in view; use a smaller "
            "calibration.square_m or pattern"
        )
    return poses


def reference_board_pose(camera: PinholeCamera, origin_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose (R_cb, t_cb) of a board lying on the plate, axes along the plate's, inner corner (0, 0) at
    plate point ``origin_xy`` (2,): X_p = X_b + (ox, oy, 0)."""
    o = np.r_[np.asarray(origin_xy, float), 0.0]
    return camera.R.copy(), camera.R @ o + camera.t
