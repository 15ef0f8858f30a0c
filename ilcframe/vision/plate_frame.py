"""The plate frame from reference views of a checkerboard lying on the plate, chosen by the user in image terms.

A user names the plate frame as they see it in the reference view, not through the board's printing:

- ``x_axis``, ``y_axis`` ∈ {right, left, up, down}: the image directions the plate's x and y axes run along
  (the board edges nearest those directions). The plate's z = x × y must point toward the camera (the marker
  face is at z = +h), so only (right, up), (up, left), (left, down), (down, right) are allowed.
- ``origin_corner`` ∈ {bottom-left, bottom-right, top-left, top-right}: the board's outer *inner* corner nearest
  that corner of the image, and ``origin_xy``: its plate coordinates (m).

Default (the rig's convention of ``docs/vision.md``): x right, y up, the corner at the image's bottom-left.

Ordering the detected corners. OpenCV returns the grid g[j, i] (rows × cols, row-major) in an order that may be
turned or mirrored. With the mean image steps d_i = ⟨g[j, i+1] − g[j, i]⟩ and d_j = ⟨g[j+1, i] − g[j, i]⟩, the
board axis ±d whose direction has the largest cosine with the named image direction becomes plate x (then the
other axis, with its sign, plate y); the grid is transposed / flipped into G[b, a] with a along plate x and b
along plate y, so corner (a, b) lies at plate point

    X_p(a, b) = o' + s (a, b, 0),   o' = origin_xy − s (a₀, b₀)

where (a₀, b₀) are the indices of the named corner. A board turned by about 45° in the image has no nearest
direction and is refused.

Pose. One view: ``cv2.solvePnP`` (IPPE, planar) on the board frame, then t = t_b − R o'. Several views of the
fixed plate (the board moved between them, each with its own origin, or the same placement photographed again)
share one plate→camera pose: all their corners in plate coordinates are stacked and
``cv2.solvePnP`` (iterative Levenberg–Marquardt from the first view's IPPE pose) minimises

    Σ_views Σ_i | x_i − π(K, d, R, t; X_p,i) |².

Uncertainty: with the Jacobian J (2n × 6) of the reprojections with respect to (rvec, t) and the residual
variance σ² = SSR / (2n − 6), cov(rvec, t) ≈ σ² (JᵀJ)⁻¹. It is reported as the plate's tilt uncertainty (RMS
angle of the normal over 500 seeded draws) and the RMS displacement of the back-projected board corners (mm).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from ilcframe.errors import IlcError
from ilcframe.vision.checkerboard import board_corners

#: image direction (du, dv) of each name (v grows downward)
DIRECTIONS = {"right": (1.0, 0.0), "left": (-1.0, 0.0), "up": (0.0, -1.0), "down": (0.0, 1.0)}
CORNERS = {"bottom-left": (-1.0, 1.0), "bottom-right": (1.0, 1.0), "top-left": (-1.0, -1.0), "top-right": (1.0, -1.0)}
DEFAULT_X, DEFAULT_Y, DEFAULT_CORNER = "right", "up", "bottom-left"


class PlateFrameError(IlcError, ValueError):
    """The plate frame cannot be fixed from the reference view(s) as named."""


@dataclass(frozen=True)
class PlateFrameSpec:
    """How the reference board sits in the plate frame: origin_xy (2,) m of the ``origin_corner`` inner corner,
    plate x / y along the image directions ``x_axis`` / ``y_axis``."""

    origin_xy: tuple[float, float] = (0.0, 0.0)
    origin_corner: str = DEFAULT_CORNER
    x_axis: str = DEFAULT_X
    y_axis: str = DEFAULT_Y

    def __post_init__(self) -> None:
        if self.x_axis not in DIRECTIONS or self.y_axis not in DIRECTIONS:
            raise PlateFrameError(
                f"plate axes x={self.x_axis!r}, y={self.y_axis!r}: each must be one of {', '.join(DIRECTIONS)}"
            )
        if self.origin_corner not in CORNERS:
            raise PlateFrameError(f"origin corner {self.origin_corner!r}: one of {', '.join(CORNERS)}")
        (xu, xv), (yu, yv) = DIRECTIONS[self.x_axis], DIRECTIONS[self.y_axis]
        z = xu * (-yv) - (-xv) * yu  # (x × y)·(toward the viewer), image up = −v
        if z != 1.0:
            raise PlateFrameError(
                f"plate x {self.x_axis}, y {self.y_axis}: the plate's z = x × y would point "
                + ("into the plate, away from the camera" if z == -1.0 else "nowhere (the axes are parallel)")
                + "; allowed pairs (x, y): (right, up), (up, left), (left, down), (down, right)"
            )
        o = np.asarray(self.origin_xy, float).reshape(-1)
        if o.shape != (2,) or not np.all(np.isfinite(o)):
            raise PlateFrameError(f"origin must be two finite plate coordinates X,Y in metres, got {self.origin_xy}")
        object.__setattr__(self, "origin_xy", (float(o[0]), float(o[1])))


@dataclass(frozen=True)
class BoardInPlate:
    """One reference view's corners put into the plate frame.

    image_px (n, 2) detected corners; plate_m (n, 3) their plate points (z = 0); board_m (n, 3) the same in the
    board frame (corner (0, 0) at the origin, axes along the plate's); offset_m (3,) o' (X_p = X_b + o');
    grid (na, nb) corners along plate x and y; anchor index of the named origin corner in the flattened arrays.
    """

    image_px: np.ndarray
    plate_m: np.ndarray
    board_m: np.ndarray
    offset_m: np.ndarray
    grid: tuple[int, int]
    anchor: int


def order_board(corners: np.ndarray, pattern: tuple[int, int], square: float, spec: PlateFrameSpec) -> BoardInPlate:
    """Put detected corners (cols · rows, 2) px (OpenCV order) of a ``pattern`` board with ``square`` m into the
    plate frame of ``spec`` (see the module docstring)."""
    cols, rows = pattern
    g = np.asarray(corners, float).reshape(rows, cols, 2)
    d_i = np.mean(g[:, 1:] - g[:, :-1], axis=(0, 1))
    d_j = np.mean(g[1:] - g[:-1], axis=(0, 1))
    unit = [d / np.linalg.norm(d) for d in (d_i, d_j)]
    want_x, want_y = np.array(DIRECTIONS[spec.x_axis]), np.array(DIRECTIONS[spec.y_axis])
    cos_x = [float(u @ want_x) for u in unit]
    ax = int(np.argmax(np.abs(cos_x)))  # 0: plate x along the board's i (cols), 1: along j (rows)
    if abs(cos_x[ax]) < np.cos(np.deg2rad(40)):
        raise PlateFrameError(
            f"reference view: no board edge runs {spec.x_axis} in the image (the board is turned about 45°); "
            "turn the board so its edges run along the image's, or name other axes"
        )
    sx = np.sign(cos_x[ax])
    sy = np.sign(float(unit[1 - ax] @ want_y))
    G = g if ax == 0 else g.transpose(1, 0, 2)  # G[b, a]: a along plate x
    if sx < 0:
        G = G[:, ::-1]
    if sy < 0:
        G = G[::-1]
    nb, na = G.shape[:2]
    want = np.array(CORNERS[spec.origin_corner])
    ends = [(0, 0), (na - 1, 0), (0, nb - 1), (na - 1, nb - 1)]
    a0, b0 = max(ends, key=lambda ab: float(G[ab[1], ab[0]] @ want))
    X_b = board_corners((na, nb), square)
    offset = np.array([spec.origin_xy[0] - square * a0, spec.origin_xy[1] - square * b0, 0.0])
    x = np.ascontiguousarray(G.reshape(-1, 2))
    return BoardInPlate(x, X_b + offset, X_b, offset, (na, nb), b0 * na + a0)


@dataclass(frozen=True)
class PlatePose:
    """Plate→camera R (3, 3), t (3,); reprojection RMS (px) overall and per view; the pose's uncertainty
    (tilt_sigma_deg, corner_sigma_mm; NaN when it cannot be estimated); the views' boards in the plate frame."""

    R: np.ndarray
    t: np.ndarray
    rms_px: float
    per_view_rms_px: tuple[float, ...]
    tilt_sigma_deg: float
    corner_sigma_mm: float
    boards: tuple[BoardInPlate, ...]


def _rms(X: np.ndarray, x: np.ndarray, rvec: np.ndarray, tvec: np.ndarray, K: np.ndarray, dist: np.ndarray) -> float:
    uv = cv2.projectPoints(X, rvec, tvec, K, dist)[0].reshape(-1, 2)
    return float(np.sqrt(np.mean(np.sum((uv - x) ** 2, axis=1))))


def solve_plate_pose(boards: Sequence[BoardInPlate], K: np.ndarray, dist: np.ndarray) -> PlatePose:
    """The plate pose shared by the reference views' ``boards`` (see the module docstring)."""
    if not boards:
        raise PlateFrameError("no reference view given")
    first = boards[0]
    ok, rvec, tvec = cv2.solvePnP(first.board_m, first.image_px, K, dist, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise PlateFrameError("reference view: cv2.solvePnP found no board pose")
    R = cv2.Rodrigues(rvec)[0]
    t = tvec.reshape(3) - R @ first.offset_m
    X = np.concatenate([b.plate_m for b in boards])
    x = np.concatenate([b.image_px for b in boards])
    rvec = cv2.Rodrigues(R)[0]
    if len(boards) > 1:
        ok, rvec, tv = cv2.solvePnP(X, x, K, dist, rvec.copy(), t.reshape(3, 1).copy(), True, cv2.SOLVEPNP_ITERATIVE)
        R, t = cv2.Rodrigues(rvec)[0], tv.reshape(3)
    centre = R @ X.mean(axis=0) + t
    if R[:, 2] @ centre >= 0:
        raise PlateFrameError(
            "reference view: the plate's z axis points away from the camera; is the board face-up on the plate?"
        )
    per_view = tuple(_rms(b.plate_m, b.image_px, rvec, t, K, dist) for b in boards)
    tilt, corner = _uncertainty(X, x, rvec, t, K, dist)
    return PlatePose(R, t, _rms(X, x, rvec, t, K, dist), per_view, tilt, corner, tuple(boards))


def _uncertainty(
    X: np.ndarray, x: np.ndarray, rvec: np.ndarray, t: np.ndarray, K: np.ndarray, dist: np.ndarray
) -> tuple[float, float]:
    uv, jac = cv2.projectPoints(X, rvec, t, K, dist)
    J = jac[:, :6]
    n = len(X)
    ssr = float(np.sum((uv.reshape(-1, 2) - x) ** 2))
    if 2 * n <= 6:
        return np.nan, np.nan
    try:
        cov = ssr / (2 * n - 6) * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        return np.nan, np.nan
    rng = np.random.default_rng(0)
    draws = rng.multivariate_normal(np.zeros(6), cov, size=500, method="cholesky")
    R0 = cv2.Rodrigues(rvec)[0]
    n0 = R0[:, 2]
    ang, disp = [], []
    for d in draws:
        R1 = cv2.Rodrigues(np.asarray(rvec, float).reshape(3) + d[:3])[0]
        t1 = t + d[3:]
        ang.append(np.arccos(np.clip(R1[:, 2] @ n0, -1.0, 1.0)))
        # a point seen where plate point X is seen under the nominal pose, located with the drawn pose
        Xc = X @ R0.T + t
        nrm = R1[:, 2]
        s = (nrm @ t1) / (Xc @ nrm)
        Xp = (s[:, None] * Xc - t1) @ R1
        disp.append(np.mean(np.sum((Xp - X) ** 2, axis=1)))
    return float(np.rad2deg(np.sqrt(np.mean(np.square(ang))))), float(1e3 * np.sqrt(np.mean(disp)))
