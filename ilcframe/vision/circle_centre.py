"""Where a circular marker appears: the perspective bias of its centre and its expected size, from the camera.

Bias (conic projection). A circle of radius r centred at c = (c_x, c_y) on the plate-parallel plane z_p = h is,
in homogeneous plane coordinates X = (X, Y, 1)ᵀ, the conic Xᵀ C X = 0 with

    C = [[1, 0, −c_x], [0, 1, −c_y], [−c_x, −c_y, c_x² + c_y² − r²]].

The plane maps to undistorted normalized image coordinates x = (x', y', 1)ᵀ ~ H X by the homography
H = [r₁  r₂  h r₃ + t] (r_i the columns of the plate→camera rotation), so the circle's image is the conic

    Q = H⁻ᵀ C H⁻¹ = [[A, b], [bᵀ, q]],   an ellipse with centre  e = −A⁻¹ b.

The detector measures the centroid of the filled blob, which for an ellipse is e; but the circle's centre
projects to m = H (c_x, c_y, 1)ᵀ (dehomogenised), and e ≠ m unless the plane is fronto-parallel: the nearer half
of the disc looks bigger. The bias e − m grows like (r / Z)² times the off-axis angle (about 0.015 px for a 5 mm
marker at 0.45 m and f = 1150 px).

Lens distortion bends the ellipse, which moves the blob's centroid by a term of the same size (r_px² ∂²d/∂u²:
0.03–0.05 px at the edges of a k1 = −0.28 lens), so the estimator uses the exact centroid of the model instead:
the area centroid of the circle's outline (n = 64 points) projected through the full camera,

    δ_px = centroid(π(c + r (cos φ_k, sin φ_k), h)) − π(c, h),
    centroid of a polygon p_k = Σ (p_k + p_k+1)(p_k × p_k+1) / (6 A),   A = Σ (p_k × p_k+1) / 2,

which equals the conic's e − m (times f) for a lens without distortion (the tests check this). δ_px is evaluated at
the fitted pose, subtracted from the measured centroids, and the pose fitted again.

Size. The expected image area of the marker at plate point c is π r² |det J|, J = ∂(u, v)/∂(X, Y) the local
Jacobian of the full projection (distortion included), by central differences; it bounds the blob areas the
detector accepts at each position, instead of one size for the whole image.
"""

from __future__ import annotations

import numpy as np

from ilcframe.vision.camera_model import PinholeCamera


def centre_bias(camera: PinholeCamera, centres_xy: np.ndarray, radius: float, height: float) -> np.ndarray:
    """δ = e − m (n, 2), in normalized image coordinates, for circles of ``radius`` m centred at plate points
    ``centres_xy`` (n, 2) on the plane z = ``height``."""
    R, t = camera.R, camera.t
    H = np.column_stack([R[:, 0], R[:, 1], height * R[:, 2] + t])
    Hinv = np.linalg.inv(H)
    out = np.empty((len(centres_xy), 2))
    for i, (cx, cy) in enumerate(np.asarray(centres_xy, float)):
        C = np.array([[1.0, 0.0, -cx], [0.0, 1.0, -cy], [-cx, -cy, cx * cx + cy * cy - radius * radius]])
        Q = Hinv.T @ C @ Hinv
        e = -np.linalg.solve(Q[:2, :2], Q[:2, 2])
        m = H @ np.array([cx, cy, 1.0])
        out[i] = e - m[:2] / m[2]
    return out


def expected_area_px(camera: PinholeCamera, pixels: np.ndarray, radius: float, height: float) -> np.ndarray:
    """Expected blob areas (n,) px² of markers of ``radius`` m seen at ``pixels`` (n, 2) (see the module docstring)."""
    c = camera.backproject_to_plane(pixels, height)
    d = 1e-3  # m: the projection is smooth on this scale
    step = np.array([[d, 0.0], [-d, 0.0], [0.0, d], [0.0, -d]])
    pts = (c[None] + step[:, None]).reshape(-1, 2)
    uv = camera.project_at_height(pts, height).reshape(4, -1, 2)
    jx, jy = (uv[0] - uv[1]) / (2 * d), (uv[2] - uv[3]) / (2 * d)
    return np.pi * radius**2 * np.abs(jx[:, 0] * jy[:, 1] - jx[:, 1] * jy[:, 0])


def centroid_bias_px(
    camera: PinholeCamera, centres_xy: np.ndarray, radius: float, height: float, n: int = 64
) -> np.ndarray:
    """δ_px (m, 2): the area centroid of each circle's projected outline minus its projected centre, pixels,
    distortion included (see the module docstring); circles of ``radius`` m at plate points ``centres_xy`` (m, 2)."""
    c = np.asarray(centres_xy, float).reshape(-1, 2)
    a = np.arange(n) * (2 * np.pi / n)
    ring = c[:, None] + radius * np.c_[np.cos(a), np.sin(a)][None]
    uv = camera.project_at_height(np.concatenate([ring.reshape(-1, 2), c]), height)
    P, m = uv[: len(c) * n].reshape(len(c), n, 2), uv[len(c) * n :]
    x, y = P[..., 0] - m[:, :1], P[..., 1] - m[:, 1:]  # relative to the projected centre (round-off)
    x1, y1 = np.roll(x, -1, axis=1), np.roll(y, -1, axis=1)
    cr = x * y1 - x1 * y
    area = cr.sum(axis=1) / 2
    return np.stack([((x + x1) * cr).sum(axis=1), ((y + y1) * cr).sum(axis=1)], axis=1) / (6 * area[:, None])
