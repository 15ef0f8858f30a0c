"""World-frame geometry of one rig configuration (SPEC §1 "Rig"): what contacts, the camera and the renderer need.

A *configuration* is the two joint angles ``theta`` (2,) (left, right; rad, link axis from world +x, CCW) and the
object pose ``pose`` (3,) = (x, y, theta) of the object frame. :func:`scene_of` places every polygon in the world;
:func:`check_start` refuses a configuration in which the object overlaps a finger or the environment, or the two
finger links overlap each other, naming the bodies and the deepest vertex.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.errors import GeometryError
from ilcframe.wholearm.mechanics.geometry import overlap_report, rot, transform
from ilcframe.wholearm.mechanics.layout import FINGERS, ObjectLayout, RigLayout


@dataclass(frozen=True)
class Scene:
    """Plain world-frame arrays of one configuration.

    object (n, 2), fingers: two (m, 2) link polygons (left, right), environment: (k_i, 2) fixed polygons named in
    ``environment_names``; pose (3,) object pose; com (2,) object centre of mass; markers (j, 2) marker centres;
    theta (2,) joint angles; joints (2, 2) joint positions.
    """

    object: np.ndarray
    fingers: tuple[np.ndarray, np.ndarray]
    environment: tuple[np.ndarray, ...]
    environment_names: tuple[str, ...]
    pose: np.ndarray
    com: np.ndarray
    markers: np.ndarray
    theta: np.ndarray
    joints: np.ndarray


def finger_polygon(rig: RigLayout, finger: int, theta: float) -> np.ndarray:
    """World polygon (m, 2) of finger ``finger`` (0 left, 1 right) at joint angle ``theta``."""
    f = rig.fingers[finger]
    return f.polygon @ rot(theta).T + f.joint


def scene_of(rig: RigLayout, obj: ObjectLayout, theta: np.ndarray, pose: np.ndarray) -> Scene:
    """Place every body of the rig at joint angles ``theta`` (2,) and object pose ``pose`` (3,)."""
    theta = np.asarray(theta, dtype=float).reshape(2)
    pose = np.asarray(pose, dtype=float).reshape(3)
    return Scene(
        object=transform(obj.vertices, pose),
        fingers=(finger_polygon(rig, 0, theta[0]), finger_polygon(rig, 1, theta[1])),
        environment=tuple(p for _, p in rig.environment),
        environment_names=tuple(n for n, _ in rig.environment),
        pose=pose,
        com=transform(obj.com[None, :], pose)[0],
        markers=transform(obj.markers, pose) if len(obj.markers) else np.zeros((0, 2)),
        theta=theta,
        joints=rig.joints,
    )


def check_start(scene: Scene, object_name: str, tol: float) -> None:
    """Raise :class:`GeometryError` if any pair of bodies that can touch overlaps by more than ``tol`` (m)."""
    pairs = [
        (scene.object, f"object {object_name}", p, f"environment {n}")
        for n, p in zip(scene.environment_names, scene.environment)
    ]
    pairs += [
        (scene.object, f"object {object_name}", scene.fingers[i], f"finger {name}")
        for i, name in enumerate(FINGERS)
    ]
    pairs.append((scene.fingers[0], "finger left", scene.fingers[1], "finger right"))
    for a, na, b, nb in pairs:
        depth, what = overlap_report(a, b, na, nb)
        if depth > tol:
            raise GeometryError(
                f"'{na}' overlaps '{nb}' by {depth * 1e3:.2f} mm at the start ({what}); "
                "move the object or change the joint angles"
            )
