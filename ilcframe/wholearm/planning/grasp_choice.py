"""Grasps chosen for the object: where on the floor the two links can hold it (SPEC §1 "Planner", eqs. 2-3).

A *placement* is the object at a pose on the floor with both fingers rotated in from the vertical until they touch
it (the construction of :func:`~ilcframe.wholearm.mechanics.grasp.held_configuration`; with both fingers touching,
the joint angles are a function of the pose). It *holds* when

- both fingers reach the object within their sweep and their joint angles lie inside their limits,
- the links are apart (separating-axis value > 0) and every object vertex that rests on the floor lies on its top
  face,
- the torque range of eqs. 2-3 with every contact touching there is non-empty for a torque finger T: some torque
  of T holds the object while the other finger holds its angle (the paper's quasi-static condition; with three
  point contacts the range is the one torque of the unique equilibrium).

:func:`scan` tries the object's origin x along the floor in steps of ``step_m`` and keeps the placements that
hold, counting why the others fail; :meth:`Scan.nearest` takes the one nearest a preferred x. A task sets
``initial.grasp: auto`` (G_init: the object resting on ``initial.rest_edge``, held with the initial torque
finger, nearest the goal's x: the least sliding) or ``goal.grasp: auto`` (G_goal: the tilted pose of the goal,
held by either finger, nearest ``goal.x_m``). Finding none is an :class:`~ilcframe.errors.InfeasiblePlanError`
that says, by count, what failed: that no placement on the rig holds the object is shown by this scan, not
assumed.

Why a scan and not a fixed x: with 0.15 m links hinged 0.2 m apart, an object lower than about 0.08 m resting at
x = 0 is touched by both links above it, where they cross (the links overlap); and a tilted object is held only
where the links press toward the pivot hard enough to balance gravity's moment about it, at few places along the
floor for most shapes (docs/planner.md "Grasps chosen for the object").
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ilcframe.errors import GeometryError, InfeasiblePlanError
from ilcframe.wholearm.mechanics.geometry import rot
from ilcframe.wholearm.mechanics.grasp import touching_angle
from ilcframe.wholearm.planning.features import join
from ilcframe.wholearm.planning.mechanics import Mechanics

#: the default spacing (m) of the origin positions tried along the floor
SCAN_STEP_M = 1e-3
#: a vertex rests on the floor within this height (m) of its top face
ON_FLOOR_M = 1e-6

#: why a placement does not hold, in words (the counts of a failed scan)
REASONS = {
    "off_floor": "a resting vertex is off the floor's top face",
    "unreached": "a finger does not reach the object",
    "joint_limit": "a finger touches it only beyond its joint limit",
    "links_overlap": "the links overlap (both touch the object above it, where they cross)",
    "not_held": "no torque holds it (eqs. 2-3: empty torque range)",
}


class NoGraspError(InfeasiblePlanError):
    """No placement on the floor holds the object in the pose of ``task.<which>`` ("initial" / "goal")."""

    def __init__(self, which: str, message: str):
        self.which = which
        super().__init__(message)


@dataclass(frozen=True)
class Placement:
    """A placement that holds: origin x (m), configuration q (5,), the torque fingers that can hold it."""

    x: float
    q: np.ndarray
    torque_fingers: tuple[int, ...]


@dataclass
class Scan:
    """Placements that hold, and why the other positions tried do not (reason -> count)."""

    held: list[Placement] = field(default_factory=list)
    failures: Counter = field(default_factory=Counter)
    tried: int = 0

    def nearest(self, x: float) -> Placement | None:
        return min(self.held, key=lambda p: (abs(p.x - x), p.x), default=None)

    def summary(self) -> str:
        """The failures in words, most frequent first."""
        parts = [f"{REASONS.get(k, k)} x{v}" for k, v in self.failures.most_common()]
        return "; ".join(parts) or "nothing tried"


def placement_q(mech: Mechanics, pose: np.ndarray) -> tuple[np.ndarray | None, str]:
    """(q (5,), "") with both fingers rotated in from the vertical until they touch the object at ``pose``, or
    (None, reason) with a key of :data:`REASONS`."""
    rig = mech.rig
    world = mech.obj.vertices @ rot(pose[2]).T + pose[:2]
    try:
        theta = [
            touching_angle(rig, 0, world, np.pi / 2, -1.0, 0.0),
            touching_angle(rig, 1, world, np.pi / 2, 1.0, 0.0),
        ]
    except GeometryError:
        return None, "unreached"
    for f, th in enumerate(theta):
        lim = rig.fingers[f].limits
        if lim is not None and not lim[0] <= th <= lim[1]:
            return None, "joint_limit"
    q = join(np.array(theta), pose)
    if mech.geo.separations(q)["links"] <= 0.0:
        return None, "links_overlap"
    return q, ""


def _on_floor(mech: Mechanics, pose: np.ndarray, floor: np.ndarray) -> bool:
    world = mech.obj.vertices @ rot(pose[2]).T + pose[:2]
    top = float(np.max(floor[:, 1]))
    resting = world[np.abs(world[:, 1] - top) <= ON_FLOOR_M]
    lo, hi = float(np.min(floor[:, 0])), float(np.max(floor[:, 0]))
    return bool(np.all((resting[:, 0] >= lo) & (resting[:, 0] <= hi)))


def scan(
    mech: Mechanics,
    pose_at: Callable[[float], np.ndarray],
    torque_fingers: tuple[int, ...] = (0, 1),
    step_m: float = SCAN_STEP_M,
    floor: str = "floor",
) -> Scan:
    """Try the object's origin x along the floor (every ``step_m``, wherever a vertex can rest on the top face
    of the environment polygon ``floor``) with pose ``pose_at(x)`` (3,); keep the placements some finger of
    ``torque_fingers`` holds (module docstring)."""
    env = dict(mech.rig.environment)
    if floor not in env:
        raise GeometryError(f"the rig has no environment polygon named '{floor}' to rest the object on")
    poly = env[floor]
    reach = float(np.max(np.linalg.norm(mech.obj.vertices, axis=1)))
    xs = np.arange(np.min(poly[:, 0]) - reach, np.max(poly[:, 0]) + reach + step_m / 2, step_m)
    out = Scan()
    tol = mech.rig.mechanics.contact_tol_m
    for x in xs:
        pose = pose_at(float(x))
        if not _on_floor(mech, pose, poly):
            continue
        out.tried += 1
        q, why = placement_q(mech, pose)
        if q is None:
            out.failures[why] += 1
            continue
        touching = mech.geo.touching(q, tol)
        held = tuple(T for T in torque_fingers if mech.torque_range(touching, q, T).feasible)
        if not held:
            out.failures["not_held"] += 1
            continue
        out.held.append(Placement(float(x), q, held))
    return out
