"""The whole-arm rig and object descriptions (SPEC §1 "Rig"), from config to validated layouts.

Two levels:

- *config schemas* (``RigConfig``, ``ObjectConfig`` and their parts): what ``conf/rig/*.yaml`` and
  ``conf/object/*.yaml`` hold, converted with :func:`ilcframe.experiment.typed_section`;
- *layouts* (``RigLayout``, ``FingerLayout``, ``ObjectLayout``): frozen, numpy, validated, what the mechanics
  (contacts, eq. 1, eqs. 2-3, eqs. 4-5), the Pymunk rig and the renderer use.

Frames and signs (``docs/wholearm_mechanics.md``): world frame in the plate, x right, y up; in-plane gravity
``(0, -g cos(tilt))``. Finger 0 is the *left* finger (joint at x < 0), finger 1 the *right* one. A finger's joint
angle ``theta`` is the absolute angle of its link axis from world +x, counter-clockwise positive; its link polygon
is given in the link frame (origin at the joint axis, +x along the link). Positive joint torque is counter-clockwise.
The object frame is the frame its vertices are given in; the object pose (x, y, theta) is that frame's pose.

Defaults are SPEC §1's "defaults where the paper is silent": 0.15 x 0.020 m links of 0.08 kg, joint inertia
5e-3 kg m^2, viscous joint friction 0.05 N m s/rad, joints at (-0.10, 0) and (0.10, 0), plate tilt 15°,
tau_limit 7 N m, a floor at y = 0 between the joints.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ilcframe.config.sections import check, typed_section
from ilcframe.errors import ConfigError, GeometryError
from ilcframe.wholearm.mechanics.geometry import (
    centroid,
    point_in_polygon,
    polar_moment_about_centroid,
    signed_area,
    validate_polygon,
)

#: the fingers by index, as configs, logs and plan files name them: finger 0 is the left one, finger 1 the right one
FINGERS = ("left", "right")
LP_BACKENDS = ("clarabel", "cvxpy")
CVXPY_SOLVERS = ("CLARABEL", "HIGHS")
#: SPEC §1 default palm: a floor (top face at y = 0) between the joints; a config replaces it under the name "floor"
DEFAULT_FLOOR_M = ((-0.09, -0.02), (0.09, -0.02), (0.09, 0.0), (-0.09, 0.0))


# --------------------------------------------------------------------------------------------- config schemas
@dataclass(frozen=True)
class RigFingerConfig:
    """One finger: a link polygon rotating about a base joint."""

    joint_m: list[float] = field(default_factory=lambda: [0.0, 0.0])
    length_m: float = 0.15
    width_m: float = 0.020
    #: custom link polygon in the link frame (CCW, m); null -> the rectangle [0, length] x [-width/2, width/2]
    polygon_m: Any = None
    mass_kg: float = 0.08
    #: link centre of mass in the link frame (m); null -> centroid of the link polygon
    com_m: Any = None
    #: rotor plus link inertia about the joint axis (kg m^2)
    inertia_kgm2: float = 5.0e-3
    viscous_Nms: float = 0.05
    coulomb_Nm: float = 0.0
    #: actual/nominal motor torque constant: the rig delivers this times the (saturated) commanded torque
    torque_constant_scale: float = 1.0
    #: mechanical stops [min, max] of the joint angle (deg, absolute link angle); null -> none
    limits_deg: Any = None

    def validate(self, prefix: str) -> None:
        """Raise ConfigError naming ``prefix + field`` for a bad value."""
        check(len(self.joint_m) == 2, prefix + "joint_m", f"needs 2 numbers, got {len(self.joint_m)}")
        check(self.length_m > 0, prefix + "length_m", f"must be > 0, got {self.length_m}")
        check(self.width_m > 0, prefix + "width_m", f"must be > 0, got {self.width_m}")
        check(self.mass_kg > 0, prefix + "mass_kg", f"must be > 0, got {self.mass_kg}")
        check(self.inertia_kgm2 > 0, prefix + "inertia_kgm2", f"must be > 0, got {self.inertia_kgm2}")
        check(self.viscous_Nms >= 0, prefix + "viscous_Nms", f"must be >= 0, got {self.viscous_Nms}")
        check(self.coulomb_Nm >= 0, prefix + "coulomb_Nm", f"must be >= 0, got {self.coulomb_Nm}")
        check(
            self.torque_constant_scale > 0,
            prefix + "torque_constant_scale",
            f"must be > 0, got {self.torque_constant_scale}",
        )
        if self.com_m is not None:
            _numbers(self.com_m, prefix + "com_m", (2,))
        if self.polygon_m is not None:
            _numbers(self.polygon_m, prefix + "polygon_m", (-1, 2))
        if self.limits_deg is not None:
            lim = list(_numbers(self.limits_deg, prefix + "limits_deg", (2,)))
            check(
                len(lim) == 2 and lim[0] < lim[1], prefix + "limits_deg", f"needs [min, max] with min < max, got {lim}"
            )


@dataclass(frozen=True)
class ServoConfig:
    """Velocity-controlled mode of the motor driver: PD on the joint angle plus feedforward (SPEC eq. 6)."""

    kP_Nm_per_rad: float = 100.0
    kD_Nms_per_rad: float = 1.0
    #: Coulomb friction is smoothed linearly below this joint speed (rad/s) to avoid chatter at rest
    coulomb_smoothing_radps: float = 1e-3

    def validate(self, prefix: str) -> None:
        """Raise ConfigError naming ``prefix + field`` for a bad value."""
        check(self.kP_Nm_per_rad >= 0, prefix + "kP_Nm_per_rad", f"must be >= 0, got {self.kP_Nm_per_rad}")
        check(self.kD_Nms_per_rad >= 0, prefix + "kD_Nms_per_rad", f"must be >= 0, got {self.kD_Nms_per_rad}")
        check(self.coulomb_smoothing_radps > 0, prefix + "coulomb_smoothing_radps", "must be > 0")


@dataclass(frozen=True)
class PhysicsConfig:
    """Pymunk settings."""

    #: physics step (s); rig.step(dt) runs dt / dt_s Pymunk steps
    dt_s: float = 1e-3
    iterations: int = 20
    #: allowed overlap before Pymunk pushes bodies apart (m); Pymunk's default (0.1) is for pixels
    collision_slop_m: float = 1e-4
    #: fraction of overlap left after 1 s of positional correction (Pymunk's default is 0.9^60)
    collision_bias: float = 0.0017970102999144342
    #: Coulomb friction coefficient of every contact; the paper's model (and the planner) assume 0
    friction: float = 0.0
    elasticity: float = 0.0

    def validate(self, prefix: str) -> None:
        """Raise ConfigError naming ``prefix + field`` for a bad value."""
        check(self.dt_s > 0, prefix + "dt_s", f"must be > 0, got {self.dt_s}")
        check(self.iterations >= 1, prefix + "iterations", f"must be >= 1, got {self.iterations}")
        check(self.collision_slop_m >= 0, prefix + "collision_slop_m", "must be >= 0")
        check(0 < self.collision_bias < 1, prefix + "collision_bias", "must be in (0, 1)")
        check(self.friction >= 0, prefix + "friction", "must be >= 0")
        check(0 <= self.elasticity <= 1, prefix + "elasticity", "must be in [0, 1]")


@dataclass(frozen=True)
class MechanicsConfig:
    """Settings of the quasi-static model (contacts, eq. 1, eqs. 2-3) used by the planner."""

    #: a vertex within this distance of an edge (either side) is in contact (m)
    contact_tol_m: float = 5e-4
    #: "f_n > 0" of eq. 2 is enforced as f_n >= this margin (N)
    force_margin_N: float = 0.01
    #: upper bound on each contact force in eq. 2 (N); keeps the LP bounded, far above any real force here
    force_cap_N: float = 1000.0
    #: LP backend for eqs. 2-3: "clarabel" (direct conic form, fast) or "cvxpy" (the reference)
    lp_backend: str = "clarabel"
    #: solver cvxpy uses (the "cvxpy" backend): CLARABEL or HIGHS
    cvxpy_solver: str = "CLARABEL"
    #: also require |tau_V| <= tau_limit for the velocity finger (not in the paper's eq. 2)
    limit_velocity_finger: bool = False
    #: eq. 1 is reported singular above this condition number of [G_n^T  -J_nT]
    max_condition: float = 1e6
    #: maximum number of contacts the parametrised LP of ``lp_backend: cvxpy`` is built for (clarabel: any number)
    max_contacts: int = 10

    def validate(self, prefix: str) -> None:
        """Raise ConfigError naming ``prefix + field`` for a bad value."""
        check(self.contact_tol_m > 0, prefix + "contact_tol_m", "must be > 0")
        check(self.force_margin_N >= 0, prefix + "force_margin_N", "must be >= 0")
        check(self.force_cap_N > self.force_margin_N, prefix + "force_cap_N", "must exceed force_margin_N")
        check(self.lp_backend in LP_BACKENDS, prefix + "lp_backend", repr(self.lp_backend), ", ".join(LP_BACKENDS))
        check(self.cvxpy_solver in CVXPY_SOLVERS, prefix + "cvxpy_solver", repr(self.cvxpy_solver), "CLARABEL, HIGHS")
        check(self.max_condition > 1, prefix + "max_condition", "must be > 1")
        check(self.max_contacts >= 1, prefix + "max_contacts", "must be >= 1")


def _default_left() -> RigFingerConfig:
    return RigFingerConfig(joint_m=[-0.10, 0.0])


def _default_right() -> RigFingerConfig:
    return RigFingerConfig(joint_m=[0.10, 0.0])


@dataclass(frozen=True)
class RigConfig:
    """The whole rig: palm/environment, two fingers, gravity, motors, physics, model settings."""

    name: str = "two_finger"
    tilt_deg: float = 15.0
    g_mps2: float = 9.81
    tau_limit_Nm: float = 7.0
    left: RigFingerConfig = field(default_factory=_default_left)
    right: RigFingerConfig = field(default_factory=_default_right)
    #: fixed polygons (world frame, CCW, m) by name; the palm/floor and e.g. walls
    environment: dict[str, Any] = field(default_factory=lambda: {"floor": [list(p) for p in DEFAULT_FLOOR_M]})
    servo: ServoConfig = field(default_factory=ServoConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    mechanics: MechanicsConfig = field(default_factory=MechanicsConfig)

    def __post_init__(self) -> None:
        for name in ("left", "right", "servo", "physics", "mechanics"):
            getattr(self, name).validate(name + ".")
        check(-90 < self.tilt_deg < 90, "tilt_deg", f"must be in (-90, 90) degrees from vertical, got {self.tilt_deg}")
        check(self.g_mps2 > 0, "g_mps2", "must be > 0")
        check(self.tau_limit_Nm > 0, "tau_limit_Nm", "must be > 0")
        check(len(self.environment) >= 1, "environment", "needs at least one fixed polygon (the palm/floor)")


@dataclass(frozen=True)
class ObjectConfig:
    """The manipulated polygon: vertices in the object frame, mass properties, markers, default rest."""

    name: str = "object"
    vertices_m: Any = None
    mass_kg: float = 0.353
    #: centre of mass in the object frame (m); null -> centroid (uniform density)
    com_m: Any = None
    #: inertia about the centre of mass (kg m^2); null -> uniform density, shifted to com_m if given
    inertia_kgm2: Any = None
    #: marker centres in the object frame (m) for the camera
    markers_m: Any = None
    marker_radius_m: float = 0.005
    #: default start: resting on this edge (edge i joins vertex i and i+1) on the floor at x = rest_x_m
    rest_edge: int = 0
    rest_x_m: float = 0.0

    def __post_init__(self) -> None:
        check(self.vertices_m is not None, "vertices_m", "is required: the object polygon, CCW, in metres")
        _numbers(self.vertices_m, "vertices_m", (-1, 2))
        check(self.mass_kg > 0, "mass_kg", f"must be > 0, got {self.mass_kg}")
        check(self.marker_radius_m > 0, "marker_radius_m", "must be > 0")
        if self.com_m is not None:
            _numbers(self.com_m, "com_m", (2,))
        if self.inertia_kgm2 is not None:
            check(isinstance(self.inertia_kgm2, (int, float)) and self.inertia_kgm2 > 0, "inertia_kgm2",
                  f"must be a number > 0 or null, got {self.inertia_kgm2!r}")


# -------------------------------------------------------------------------------------------------- layouts
@dataclass(frozen=True)
class FingerLayout:
    """A validated finger. Arrays: joint (2,), polygon (m, 2) link frame, com (2,) link frame."""

    name: str
    index: int
    joint: np.ndarray
    polygon: np.ndarray
    mass: float
    com: np.ndarray
    inertia_joint: float
    viscous: float
    coulomb: float
    torque_constant_scale: float
    length: float
    #: (2,) joint stops (rad) or None
    limits: np.ndarray | None = None

    @property
    def inertia_com(self) -> float:
        """Inertia about the link's centre of mass (kg m^2), what a rigid-body simulator needs."""
        return self.inertia_joint - self.mass * float(self.com @ self.com)


@dataclass(frozen=True)
class ObjectLayout:
    """A validated object. Arrays in the object frame: vertices (n, 2), com (2,), markers (k, 2)."""

    name: str
    vertices: np.ndarray
    mass: float
    com: np.ndarray
    inertia_com: float
    markers: np.ndarray
    marker_radius: float
    rest_edge: int
    rest_x: float


@dataclass(frozen=True)
class RigLayout:
    """A validated rig. ``environment`` holds (name, (k, 2) world polygon) pairs; ``gravity`` is (2,) m/s^2."""

    name: str
    fingers: tuple[FingerLayout, FingerLayout]
    environment: tuple[tuple[str, np.ndarray], ...]
    gravity: np.ndarray
    tau_limit: float
    servo: ServoConfig
    physics: PhysicsConfig
    mechanics: MechanicsConfig

    @property
    def joints(self) -> np.ndarray:
        """(2, 2): row f is finger f's joint position."""
        return np.stack([f.joint for f in self.fingers])

    def with_changes(self, **changes: Any) -> RigLayout:
        """A copy with some fields replaced (e.g. a mismatched plant for the rig)."""
        return dataclasses.replace(self, **changes)


def _numbers(value: Any, key: str, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a finite float array of ``shape`` (-1: any length), or ConfigError naming ``key``."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(key, f"needs numbers of shape {shape}, got {value!r:.60}") from None
    if a.ndim != len(shape) or any(n not in (-1, m) for n, m in zip(shape, a.shape)) or not np.all(np.isfinite(a)):
        raise ConfigError(key, f"needs finite numbers of shape {shape}, got {value!r:.60}")
    return a


def _finger_layout(cfg: RigFingerConfig, name: str, index: int, key: str) -> FingerLayout:
    if cfg.polygon_m is None:
        L, w = cfg.length_m, cfg.width_m
        poly = np.array([[0.0, -w / 2], [L, -w / 2], [L, w / 2], [0.0, w / 2]])
    else:
        poly = cfg.polygon_m
    poly = validate_polygon(poly, f"finger {name}")
    com = centroid(poly) if cfg.com_m is None else _numbers(cfg.com_m, f"{key}.{name}.com_m", (2,))
    if cfg.inertia_kgm2 <= cfg.mass_kg * float(com @ com):
        raise ConfigError(
            f"{key}.{name}.inertia_kgm2",
            f"{cfg.inertia_kgm2} kg m^2 about the joint is not more than mass * |com|^2 = "
            f"{cfg.mass_kg * float(com @ com):.3g}; a rigid link needs more",
        )
    return FingerLayout(
        name=name,
        index=index,
        joint=np.asarray(cfg.joint_m, dtype=float),
        polygon=poly,
        mass=cfg.mass_kg,
        com=com,
        inertia_joint=cfg.inertia_kgm2,
        viscous=cfg.viscous_Nms,
        coulomb=cfg.coulomb_Nm,
        torque_constant_scale=cfg.torque_constant_scale,
        length=float(np.max(poly[:, 0])),
        limits=None if cfg.limits_deg is None else np.deg2rad(_numbers(cfg.limits_deg, f"{key}.{name}.limits_deg",
                                                                       (2,))),
    )


def rig_layout(cfg: RigConfig | Any, key: str = "rig") -> RigLayout:
    """Validated :class:`RigLayout` from a :class:`RigConfig` or a config section (dict/DictConfig)."""
    if not isinstance(cfg, RigConfig):
        cfg = typed_section(cfg, RigConfig, key)
    left = _finger_layout(cfg.left, "left", 0, key)
    right = _finger_layout(cfg.right, "right", 1, key)
    if left.joint[0] >= right.joint[0]:
        raise ConfigError(f"{key}.left.joint_m", "the left finger's joint must be left of the right one's (x smaller)")
    for n in cfg.environment:
        if n in FINGERS:
            raise ConfigError(f"{key}.environment.{n}", "an environment polygon cannot be named like a finger")
    env = tuple((str(n), validate_polygon(p, f"environment {n}")) for n, p in cfg.environment.items())
    tilt = np.deg2rad(cfg.tilt_deg)
    return RigLayout(
        name=cfg.name,
        fingers=(left, right),
        environment=env,
        gravity=np.array([0.0, -cfg.g_mps2 * np.cos(tilt)]),
        tau_limit=cfg.tau_limit_Nm,
        servo=cfg.servo,
        physics=cfg.physics,
        mechanics=cfg.mechanics,
    )


def object_layout(cfg: ObjectConfig | Any, key: str = "object") -> ObjectLayout:
    """Validated :class:`ObjectLayout` from an :class:`ObjectConfig` or a config section."""
    if not isinstance(cfg, ObjectConfig):
        cfg = typed_section(cfg, ObjectConfig, key)
    body = f"object {cfg.name}"
    v = validate_polygon(cfg.vertices_m, body)
    area = signed_area(v)
    c0 = centroid(v)
    com = c0 if cfg.com_m is None else _numbers(cfg.com_m, f"{key}.com_m", (2,))
    if not point_in_polygon(com, v):
        raise GeometryError(f"body '{body}': the centre of mass {com.tolist()} lies outside the polygon")
    if cfg.inertia_kgm2 is None:
        # uniform density about the centroid, moved to the configured centre of mass (parallel axes)
        inertia = cfg.mass_kg / area * polar_moment_about_centroid(v) + cfg.mass_kg * float((com - c0) @ (com - c0))
    else:
        inertia = float(cfg.inertia_kgm2)
        check(inertia > 0, f"{key}.inertia_kgm2", f"must be > 0, got {inertia}")
    markers = np.zeros((0, 2)) if cfg.markers_m is None else _numbers(cfg.markers_m, f"{key}.markers_m", (-1, 2))
    for i, m in enumerate(markers):
        if not point_in_polygon(m, v, margin=cfg.marker_radius_m):
            raise GeometryError(
                f"body '{body}': marker {i} at {m.tolist()} (radius {cfg.marker_radius_m} m) is not inside the face"
            )
    if not 0 <= cfg.rest_edge < len(v):
        raise ConfigError(f"{key}.rest_edge", f"{cfg.rest_edge} is not an edge index", f"0..{len(v) - 1}")
    return ObjectLayout(
        name=cfg.name,
        vertices=v,
        mass=cfg.mass_kg,
        com=com,
        inertia_com=inertia,
        markers=markers,
        marker_radius=cfg.marker_radius_m,
        rest_edge=cfg.rest_edge,
        rest_x=cfg.rest_x_m,
    )
