"""What the camera looks at, per time step, as plain arrays in the plate frame (SPEC §1).

Plate (world) frame: origin on the floor midway between the finger joints, x right, y up (in the plate, which is
tilted 15° from vertical), z out of the plate toward the camera; metres and radians.

A rigid pose ``(x, y, theta)`` maps an object-frame point p to the plate point ``R(theta) p + (x, y)`` with
``R(theta) = [[cos, -sin], [sin, cos]]``. The twist ``(vx, vy, omega)`` is the time derivative of the pose;
over an exposure the object moves as ``pose(t + s) = pose(t) + s * twist`` (first order in s).

The whole-arm rig fills a :class:`SceneGeometry` every step; nothing here depends on the rig's code.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from ilcframe.errors import ConfigError, GeometryError
from ilcframe.vision.config import MARKER_POLARITIES, MarkerConfig

#: SPEC §1 default asymmetric hexagon (object frame, m), counter-clockwise.
ASYMMETRIC_HEXAGON = np.array(
    [[0.060, 0.0], [0.035, 0.045], [-0.025, 0.050], [-0.055, 0.010], [-0.040, -0.040], [0.020, -0.050]]
)
#: SPEC §1 regular hexagon, side 0.050 m, centred, a vertex on +x.
REGULAR_HEXAGON = 0.050 * np.c_[np.cos(np.arange(6) * np.pi / 3), np.sin(np.arange(6) * np.pi / 3)]

#: minimum RMS misfit (m) of any wrong marker assignment; below it the layout cannot fix the orientation.
MIN_IDENTITY_MARGIN_M = 0.002


def rotation_2d(theta: float) -> np.ndarray:
    """R(theta), shape (2, 2)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def transform_points(points_obj: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Object-frame points (n, 2) → plate frame (n, 2) under ``pose`` (3,)."""
    return points_obj @ rotation_2d(pose[2]).T + pose[:2]


def rigid_fit_residual(p: np.ndarray, q: np.ndarray) -> float:
    """RMS residual (m) of the best proper rigid map of points p (n, 2) onto q (n, 2)."""
    pc, qc = p - p.mean(0), q - q.mean(0)
    s = np.sum(pc[:, 0] * qc[:, 1] - pc[:, 1] * qc[:, 0])
    c = np.sum(pc[:, 0] * qc[:, 0] + pc[:, 1] * qc[:, 1])
    r = pc @ rotation_2d(np.arctan2(s, c)).T - qc
    return float(np.sqrt(np.mean(np.sum(r * r, axis=1))))


@dataclass(frozen=True)
class MarkerLayout:
    """Three circular markers on the object's face.

    positions_obj: (3, 2) marker centres in the object frame, m. radius: m. face_height: height of the marker
    face above the plate, m (the estimator back-projects onto the plane z = face_height). polarity: ``dark``
    (markers darker than the face), ``bright`` (white or retro-reflective dots) or ``auto`` (decided per frame).
    """

    positions_obj: np.ndarray
    radius: float = 0.005
    face_height: float = 0.0
    polarity: str = "auto"

    def __post_init__(self) -> None:
        p = np.asarray(self.positions_obj, dtype=float)
        if p.shape != (3, 2) or not np.all(np.isfinite(p)):
            raise ConfigError("markers.positions_obj_m", f"needs three finite [x, y] rows, got shape {p.shape}")
        if not (self.radius > 0 and self.face_height >= 0):
            raise ConfigError("markers.radius_m", f"radius must be > 0 and face height >= 0, got {self.radius}")
        if self.polarity not in MARKER_POLARITIES:
            raise ConfigError("markers.polarity", f"got {self.polarity!r}", ", ".join(MARKER_POLARITIES))
        object.__setattr__(self, "positions_obj", p)
        d = [np.linalg.norm(p[i] - p[j]) for i, j in ((0, 1), (0, 2), (1, 2))]
        if min(d) < 3 * self.radius:
            raise ConfigError(
                "markers.positions_obj_m",
                f"markers overlap or touch: distances {np.round(d, 4)} m",
                f"centres at least 3 radii ({3 * self.radius:g} m) apart",
            )
        margin = self.identity_margin()
        if margin < MIN_IDENTITY_MARGIN_M:
            raise ConfigError(
                "markers.positions_obj_m",
                f"layout too symmetric: a wrong marker assignment fits with only {margin * 1e3:.2f} mm RMS, so the "
                "orientation would be ambiguous",
                f"a scalene triangle whose wrong assignments misfit by >= {MIN_IDENTITY_MARGIN_M * 1e3:g} mm",
            )

    def identity_margin(self) -> float:
        """Smallest RMS rigid-fit residual (m) over the five wrong assignments of the markers."""
        p = self.positions_obj
        perms = [q for q in itertools.permutations(range(3)) if q != (0, 1, 2)]
        return min(rigid_fit_residual(p, p[list(q)]) for q in perms)

    @classmethod
    def from_config(cls, cfg: MarkerConfig) -> MarkerLayout:
        return cls(
            np.asarray(cfg.positions_obj_m, dtype=float), float(cfg.radius_m), float(cfg.face_height_m), cfg.polarity
        )

    def check_inside(self, vertices_obj: np.ndarray, key: str = "markers.positions_obj_m") -> None:
        """Raise ConfigError unless every marker disc lies inside the convex CCW polygon (m, 2) with margin."""
        v = np.asarray(vertices_obj, float)
        e = np.roll(v, -1, axis=0) - v
        nrm = np.c_[e[:, 1], -e[:, 0]] / np.linalg.norm(e, axis=1)[:, None]  # outward normals (CCW polygon)
        for i, c in enumerate(self.positions_obj):
            dist = np.min(np.sum((v - c) * nrm, axis=1))  # distance to the nearest edge (inside: > 0)
            if dist < 2 * self.radius:
                raise ConfigError(
                    key,
                    f"marker {i} at {c} is {dist * 1e3:.1f} mm from the object's edge",
                    f">= {2e3 * self.radius:.0f} mm (two radii) inside",
                )


@dataclass
class SceneGeometry:
    """One instant of the rig as the camera sees it (plate frame, m, rad).

    object_vertices_obj: (n, 2) object polygon in its own frame. object_pose: (3,) x, y, theta.
    object_twist: (3,) vx, vy, omega (for motion blur). finger_links: list of (m, 2) plate-frame polygons,
    drawn over the object (occluders). palm: list of (k, 2) plate-frame polygons (static environment).
    markers: the marker layout on the object.
    """

    object_vertices_obj: np.ndarray
    object_pose: np.ndarray
    markers: MarkerLayout
    object_twist: np.ndarray = field(default_factory=lambda: np.zeros(3))
    finger_links: list[np.ndarray] = field(default_factory=list)
    palm: list[np.ndarray] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.object_vertices_obj = _polygon(self.object_vertices_obj, "object_vertices_obj")
        self.object_pose = _vector3(self.object_pose, "object_pose")
        self.object_twist = _vector3(self.object_twist, "object_twist")
        self.finger_links = [_polygon(p, f"finger_links[{i}]") for i, p in enumerate(self.finger_links)]
        self.palm = [_polygon(p, f"palm[{i}]") for i, p in enumerate(self.palm)]
        if not isinstance(self.markers, MarkerLayout):
            raise TypeError(f"SceneGeometry.markers must be a MarkerLayout, got {type(self.markers).__name__}")

    def advanced(self, s: float) -> SceneGeometry:
        """The scene ``s`` seconds later with the object moved by its twist (fingers and palm unchanged)."""
        return SceneGeometry(
            self.object_vertices_obj,
            self.object_pose + s * self.object_twist,
            self.markers,
            self.object_twist,
            self.finger_links,
            self.palm,
        )

    def marker_centres(self) -> np.ndarray:
        """True marker centres in the plate frame, (3, 2)."""
        return transform_points(self.markers.positions_obj, self.object_pose)


def _polygon(p: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(p, dtype=float)
    if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] < 3:
        raise GeometryError(f"SceneGeometry.{name}: needs a polygon of shape (n >= 3, 2), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise GeometryError(f"SceneGeometry.{name}: has non-finite vertices")
    return a


def _vector3(v: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise GeometryError(f"SceneGeometry.{name}: needs 3 finite values (x, y, theta), got {np.asarray(v)!r}")
    return a


def polygons_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two convex polygons (n, 2), (m, 2) overlap (separating-axis test; touching counts as apart)."""
    for poly in (a, b):
        e = np.roll(poly, -1, axis=0) - poly
        normals = np.column_stack([-e[:, 1], e[:, 0]])
        pa, pb = a @ normals.T, b @ normals.T  # projections on every edge normal
        if np.any((pa.max(axis=0) <= pb.min(axis=0)) | (pb.max(axis=0) <= pa.min(axis=0))):
            return False
    return True


def link_polygon(joint_xy: np.ndarray, angle: float, length: float = 0.15, width: float = 0.02) -> np.ndarray:
    """A finger link: the (4, 2) rectangle from the joint along ``angle`` (rad from +x), CCW, plate frame."""
    d = np.array([np.cos(angle), np.sin(angle)])
    n = np.array([-d[1], d[0]]) * (width / 2)
    j = np.asarray(joint_xy, float)
    return np.array([j - n, j + length * d - n, j + length * d + n, j + n])


def default_palm(half_width: float = 0.10, depth: float = 0.03) -> list[np.ndarray]:
    """The floor between the joints (SPEC §1 default): a slab with its top edge on y = 0, plate frame."""
    return [np.array([[-half_width, -depth], [half_width, -depth], [half_width, 0.0], [-half_width, 0.0]])]


def rig_scene(
    pose: np.ndarray,
    markers: MarkerLayout,
    finger_angles: tuple[float, float] = (np.pi / 2, np.pi / 2),
    twist: np.ndarray | None = None,
    vertices_obj: np.ndarray = ASYMMETRIC_HEXAGON,
    joints: tuple[tuple[float, float], tuple[float, float]] = ((-0.10, 0.0), (0.10, 0.0)),
) -> SceneGeometry:
    """The SPEC §1 default rig (joints at ±0.10 m, 0.15 x 0.02 m links, floor at y = 0) around an object pose."""
    links = [link_polygon(np.array(j), a) for j, a in zip(joints, finger_angles)]
    return SceneGeometry(vertices_obj, pose, markers, np.zeros(3) if twist is None else twist, links, default_palm())
