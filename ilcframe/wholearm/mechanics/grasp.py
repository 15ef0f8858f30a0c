"""Building start configurations: an object resting on an edge, fingers rotated until they touch it.

Helpers for tests, benchmarks and the planner's G_init (SPEC §1 "Rig"). Purely geometric (no dynamics).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from ilcframe.errors import GeometryError
from ilcframe.wholearm.mechanics.geometry import outward_normals, rot, separation
from ilcframe.wholearm.mechanics.layout import ObjectLayout, RigLayout
from ilcframe.wholearm.mechanics.scene import finger_polygon


def resting_pose(obj: ObjectLayout, edge: int, x: float, floor_y: float = 0.0, lift: float = 0.0) -> np.ndarray:
    """Pose (3,) with object edge ``edge`` lying on the line y = floor_y + lift, object frame origin at x = ``x``."""
    n = outward_normals(obj.vertices)[edge]
    phi = -np.pi / 2 - np.arctan2(n[1], n[0])
    phi = float(np.arctan2(np.sin(phi), np.cos(phi)))
    v = obj.vertices @ rot(phi).T
    return np.array([x, floor_y + lift - float(v[edge, 1]), phi])


def floor_top(rig: RigLayout, name: str = "floor") -> float:
    """Highest y of the environment polygon ``name`` (the floor's top face)."""
    for n, p in rig.environment:
        if n == name:
            return float(np.max(p[:, 1]))
    raise GeometryError(f"the rig has no environment polygon named '{name}' (has: {[n for n, _ in rig.environment]})")


def touching_angle(
    rig: RigLayout,
    finger: int,
    polygon: np.ndarray,
    theta_start: float,
    direction: float,
    gap: float = 1e-5,
    max_sweep: float = np.pi,
    step: float = np.deg2rad(0.5),
) -> float:
    """Joint angle at which finger ``finger``, rotated from ``theta_start`` in ``direction`` (+1 CCW, -1 CW),
    comes within ``gap`` (m, separating-axis measure) of the world polygon ``polygon`` (n, 2)."""

    def sep(theta: float) -> float:
        return separation(finger_polygon(rig, finger, theta), polygon) - gap

    if sep(theta_start) <= 0:
        raise GeometryError(
            f"finger {rig.fingers[finger].name} already touches or overlaps the object at the start angle "
            f"{np.rad2deg(theta_start):.1f} deg; start the sweep further away"
        )
    a = theta_start
    for _ in range(int(max_sweep / step)):
        b = a + direction * step
        if sep(b) <= 0:
            return float(brentq(sep, a, b, xtol=1e-12))
        a = b
    raise GeometryError(
        f"finger {rig.fingers[finger].name} does not reach the object within {np.rad2deg(max_sweep):.0f} deg "
        f"of {np.rad2deg(theta_start):.1f} deg"
    )


def held_configuration(
    rig: RigLayout,
    obj: ObjectLayout,
    edge: int | None = None,
    x: float | None = None,
    gap: float = 1e-5,
) -> tuple[np.ndarray, np.ndarray]:
    """Object resting on ``edge`` on the floor at origin x = ``x``, both fingers rotated in from the vertical
    until they touch it. Returns (theta (2,), pose (3,)). Defaults: the object's ``rest_edge`` and ``rest_x``."""
    pose = resting_pose(obj, obj.rest_edge if edge is None else edge, obj.rest_x if x is None else x, floor_top(rig))
    world = obj.vertices @ rot(pose[2]).T + pose[:2]
    theta = np.array(
        [
            touching_angle(rig, 0, world, np.pi / 2, -1.0, gap),
            touching_angle(rig, 1, world, np.pi / 2, +1.0, gap),
        ]
    )
    return theta, pose
