"""Pinhole camera with Brown–Conrady distortion, posed over the plate (SPEC §1: the object pose comes from a camera).

A plate point X_p (3,) (x right, y up, z out of the plate toward the camera, m) maps to the camera frame
(OpenCV: x right in the image, y down, z along the optical axis) as ``X_c = R X_p + t``, then

    x' = X_c / Z_c,  r² = x'² + y'²
    x'' = x' (1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x' y' + p2 (r² + 2 x'²)
    y'' = y' (1 + k1 r² + k2 r⁴ + k3 r⁶) + p1 (r² + 2 y'²) + 2 p2 x' y'
    u = fx x'' + cx,   v = fy y'' + cy          (pixel centres at integer u, v)

which is ``cv2.projectPoints``. Back-projection inverts the distortion (``cv2.undistortPoints``, iterated to
convergence) and intersects the ray ``X_c = s (x', y', 1)`` with the plate-parallel plane ``z_p = h``:

    s = (h + n·t) / (n·d),   n = R[:, 2] (the plate normal in camera coordinates), d = (x', y', 1)
    X_p = Rᵀ (s d - t)
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ilcframe.vision.config import CameraConfig

_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-9)  # eps in px


def look_at(position: np.ndarray, target: np.ndarray, roll: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Plate→camera (R (3, 3), t (3,)) for a camera at ``position`` looking at ``target`` (plate frame, m).

    Image "up" (−y_c) is the plate's +y projected orthogonally to the optical axis, then rolled by ``roll`` rad.
    """
    c = np.asarray(position, float)
    z = np.asarray(target, float) - c
    z /= np.linalg.norm(z)
    up = np.array([0.0, 1.0, 0.0])
    y = -(up - up.dot(z) * z)
    if np.linalg.norm(y) < 1e-9:
        raise ValueError("look_at: the optical axis is parallel to the plate's y axis; image up is undefined")
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    cr, sr = np.cos(roll), np.sin(roll)
    x, y = cr * x + sr * y, -sr * x + cr * y
    R = np.vstack([x, y, z])
    return R, -R @ c


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics K (3, 3), distortion (5,), image size (width, height) px, plate→camera pose R (3, 3), t (3,)."""

    K: np.ndarray
    dist: np.ndarray
    size: tuple[int, int]
    R: np.ndarray
    t: np.ndarray

    def __post_init__(self) -> None:
        for name, shape in (("K", (3, 3)), ("dist", (5,)), ("R", (3, 3)), ("t", (3,))):
            a = np.asarray(getattr(self, name), dtype=float)
            if name == "dist":
                a = a.reshape(-1)[:5] if a.size >= 5 else np.r_[a.reshape(-1), np.zeros(5 - a.size)]
            if a.shape != shape or not np.all(np.isfinite(a)):
                raise ValueError(f"PinholeCamera.{name} must be finite with shape {shape}, got {a.shape}")
            object.__setattr__(self, name, a)
        if abs(np.linalg.det(self.R) - 1.0) > 1e-6:
            raise ValueError("PinholeCamera.R must be a rotation matrix (det +1)")
        object.__setattr__(self, "size", (int(self.size[0]), int(self.size[1])))
        object.__setattr__(self, "_rvec", cv2.Rodrigues(self.R)[0].reshape(3))

    @classmethod
    def from_config(cls, cfg: CameraConfig) -> PinholeCamera:
        """The ground-truth camera of a config (what the renderer uses)."""
        i = cfg.intrinsics
        K = np.array([[i.fx, 0.0, i.cx], [0.0, i.fy, i.cy], [0.0, 0.0, 1.0]])
        R, t = look_at(np.array(cfg.pose.position_m), np.array(cfg.pose.look_at_m), np.deg2rad(cfg.pose.roll_deg))
        return cls(K, np.array(i.distortion, float), (cfg.resolution[0], cfg.resolution[1]), R, t)

    def with_intrinsics(self, K: np.ndarray, dist: np.ndarray) -> PinholeCamera:
        return PinholeCamera(K, dist, self.size, self.R, self.t)

    def with_pose(self, R: np.ndarray, t: np.ndarray) -> PinholeCamera:
        return PinholeCamera(self.K, self.dist, self.size, R, t)

    @property
    def rvec(self) -> np.ndarray:
        return self._rvec  # type: ignore[attr-defined]

    @property
    def centre_plate(self) -> np.ndarray:
        """Optical centre in the plate frame, (3,)."""
        return -self.R.T @ self.t

    def project(self, points_plate: np.ndarray) -> np.ndarray:
        """Plate points (n, 3) → distorted pixel coordinates (n, 2)."""
        p = np.ascontiguousarray(points_plate, dtype=np.float64).reshape(-1, 1, 3)
        if p.shape[0] == 0:
            return np.zeros((0, 2))
        uv, _ = cv2.projectPoints(p, self.rvec, self.t, self.K, self.dist)
        return uv.reshape(-1, 2)

    def project_at_height(self, points_xy: np.ndarray, height: float) -> np.ndarray:
        """Plate points (n, 2) on the plane z = height → pixels (n, 2)."""
        xy = np.asarray(points_xy, float).reshape(-1, 2)
        return self.project(np.column_stack([xy, np.full(len(xy), height)]))

    def normalized_rays(self, pixels: np.ndarray) -> np.ndarray:
        """Pixels (n, 2) → undistorted normalized image coordinates (n, 2) (x' = X_c/Z_c, y' = Y_c/Z_c)."""
        px = np.ascontiguousarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
        if px.shape[0] == 0:
            return np.zeros((0, 2))
        return cv2.undistortPoints(px, self.K, self.dist, None, None, None, _UNDISTORT_CRITERIA).reshape(-1, 2)

    def backproject_to_plane(self, pixels: np.ndarray, height: float = 0.0) -> np.ndarray:
        """Pixels (n, 2) → plate points (n, 2) on the plane z = height (m)."""
        return self.backproject_normalized(self.normalized_rays(pixels), height)

    def backproject_normalized(self, xn: np.ndarray, height: float = 0.0) -> np.ndarray:
        """Undistorted normalized image points (n, 2) → plate points (n, 2) on the plane z = height (m)."""
        d = np.column_stack([xn, np.ones(len(xn))])
        nrm = self.R[:, 2]
        s = (height + nrm @ self.t) / (d @ nrm)
        xp = (s[:, None] * d - self.t) @ self.R  # Rᵀ (s d − t), row-wise
        return xp[:, :2]

    def depth_of_plane(self, height: float = 0.0) -> float:
        """Distance along the optical axis from the camera to the plane z = height at the image centre, m."""
        xn = self.normalized_rays(np.array([[self.K[0, 2], self.K[1, 2]]]))[0]
        d = np.r_[xn, 1.0]
        nrm = self.R[:, 2]
        return float((height + nrm @ self.t) / (d @ nrm))

    def pixels_per_metre(self, height: float = 0.0) -> float:
        """Image scale on the plane z = height near the image centre, px/m."""
        return float(np.sqrt(self.K[0, 0] * self.K[1, 1])) / self.depth_of_plane(height)
