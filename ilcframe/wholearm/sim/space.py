"""The Pymunk space of the whole-arm rig, and the contacts read back from it (SPEC §1 "Rig").

Bodies: the environment polygons on Pymunk's static body; each finger a dynamic body whose origin is its joint axis
(``body.position`` = joint, ``body.angle`` = joint angle theta). The finger is a *pinned rotor*: its centre of
gravity is on the joint axis, its moment is the inertia about the joint, and its translational mass is
``PIN_MASS_KG`` (1e6 kg), so a contact impulse barely moves it; before every physics step the rig puts it back on
its axis at zero linear velocity, cancels gravity's force on it, and applies the link's gravity torque
``-g(theta)`` itself. (Pymunk's ``PivotJoint``/``RotaryLimitJoint`` are avoided on purpose: Pymunk does not pickle
a constraint's accumulated impulse, so a restored space would not continue bit-identically.) The joint stops are
applied by the rig too (see :mod:`ilcframe.wholearm.sim.rig`). The object is a dynamic body whose frame sits at
its centre of mass (the object frame is offset from it by the configured ``com``: see :func:`object_pose_twist`).
Every shape is frictionless (``physics.friction``, default 0) and inelastic. Collision filtering: the object
collides with the environment and both fingers; fingers do not collide with the palm they are mounted over, nor
with each other (outside the paper's model; :func:`~ilcframe.wholearm.mechanics.scene.check_start` refuses overlapping
links at the start). Shapes carry a ``collision_type`` naming their body (environment i -> 1 + i, finger f ->
100 + f, object 200), which survives pickling, so contacts can be attributed after a restore.

Contact forces come from the impulses of the last Pymunk step: each contact point's accumulated normal impulse
``jnAcc`` divided by the step. Pymunk's public ``Arbiter`` only exposes the sum over an arbiter's points
(``total_impulse``), so the per-point values are read from the underlying Chipmunk arbiter (``_arbiter.contacts``)
— the same fields Pymunk itself pickles; a test checks their sum against ``total_impulse``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk

from ilcframe.wholearm.mechanics.geometry import rot
from ilcframe.wholearm.mechanics.layout import ObjectLayout, RigLayout

ENV_CATEGORY, FINGER_CATEGORY, OBJECT_CATEGORY = 0b001, 0b010, 0b100
#: translational mass of a finger body (kg): the contact solver sees it as immovable to ~1e-7 relative
PIN_MASS_KG = 1e6
ENV_TYPE0, FINGER_TYPE0, OBJECT_TYPE = 1, 100, 200


@dataclass(frozen=True)
class RigContact:
    """A contact read from Pymunk. point (2,) world, normal (2,) unit into the object; force (N) >= 0 along it;
    depth (m) >= 0 the overlap; body/finger as in :class:`~ilcframe.wholearm.mechanics.contacts.Contact`."""

    body: str
    finger: int | None
    point: np.ndarray
    normal: np.ndarray
    force: float
    depth: float


@dataclass
class SpaceHandles:
    """The space and its dynamic bodies (kept together so one pickle restores all references)."""

    space: pymunk.Space
    obj: pymunk.Body
    fingers: tuple[pymunk.Body, pymunk.Body]


def _shape_setup(shape: pymunk.Shape, rig: RigLayout, category: int, mask: int, ctype: int) -> None:
    shape.friction = rig.physics.friction
    shape.elasticity = rig.physics.elasticity
    shape.filter = pymunk.ShapeFilter(categories=category, mask=mask)
    shape.collision_type = ctype


def build_space(
    rig: RigLayout,
    obj: ObjectLayout,
    theta: np.ndarray,
    pose: np.ndarray,
    thetadot: np.ndarray,
    twist: np.ndarray,
) -> SpaceHandles:
    """A fresh space with the fingers at ``theta`` (2,) / ``thetadot`` (2,) and the object at ``pose`` (3,) moving
    with ``twist`` (3,) = (velocity of the object frame origin, angular velocity)."""
    ph = rig.physics
    space = pymunk.Space()
    space.gravity = (float(rig.gravity[0]), float(rig.gravity[1]))
    space.iterations = ph.iterations
    space.collision_slop = ph.collision_slop_m
    space.collision_bias = ph.collision_bias
    space.damping = 1.0
    space.solver_mode = pymunk.SolverMode.BASELINE  # fixed contact order: reproducible across machines

    for i, (_, poly) in enumerate(rig.environment):
        s = pymunk.Poly(space.static_body, [tuple(map(float, p)) for p in poly], radius=0.0)
        _shape_setup(s, rig, ENV_CATEGORY, OBJECT_CATEGORY, ENV_TYPE0 + i)
        space.add(s)

    fingers = []
    for f in rig.fingers:
        # a pinned rotor: centre of gravity on the joint axis, inertia about the joint, a huge translational mass;
        # the rig puts it back on its axis at rest before every step and applies the link's gravity torque itself
        body = pymunk.Body(PIN_MASS_KG, f.inertia_joint)
        body.angle = float(theta[f.index])
        body.position = (float(f.joint[0]), float(f.joint[1]))
        body.angular_velocity = float(thetadot[f.index])
        shape = pymunk.Poly(body, [tuple(map(float, p)) for p in f.polygon], radius=0.0)
        _shape_setup(shape, rig, FINGER_CATEGORY, OBJECT_CATEGORY, FINGER_TYPE0 + f.index)
        space.add(body, shape)
        fingers.append(body)

    # the body frame is at the centre of mass (Pymunk re-derives a body's centre of gravity from its origin on
    # unpickling, which is not bit-exact for an offset centre of gravity); the object frame is offset by -com
    body = pymunk.Body(obj.mass, obj.inertia_com)
    c = rot(float(pose[2])) @ obj.com  # object origin -> centre of mass, world frame
    body.angle = float(pose[2])
    body.position = (float(pose[0] + c[0]), float(pose[1] + c[1]))
    w = float(twist[2])
    body.velocity = (float(twist[0] - w * c[1]), float(twist[1] + w * c[0]))
    body.angular_velocity = w
    shape = pymunk.Poly(body, [tuple(map(float, p)) for p in obj.vertices - obj.com], radius=0.0)
    _shape_setup(shape, rig, OBJECT_CATEGORY, ENV_CATEGORY | FINGER_CATEGORY, OBJECT_TYPE)
    space.add(body, shape)
    return SpaceHandles(space, body, (fingers[0], fingers[1]))


def object_pose_twist(body: pymunk.Body, com: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose (3,) of the object frame and its time derivative (3,) from the object body (frame at the centre of
    mass ``com``, given in the object frame)."""
    a, w = body.angle, body.angular_velocity
    ca, sa = math.cos(a), math.sin(a)
    cx, cy = ca * com[0] - sa * com[1], sa * com[0] + ca * com[1]  # object origin -> centre of mass
    p, v = body.position, body.velocity
    return np.array([p.x - cx, p.y - cy, a]), np.array([v.x + w * cy, v.y - w * cx, w])


def body_names(rig: RigLayout) -> dict[int, tuple[str, int | None, int]]:
    """collision type -> (body name, finger index or None, sort rank) for every shape the object can touch."""
    out: dict[int, tuple[str, int | None, int]] = {}
    for i, (name, _) in enumerate(rig.environment):
        out[ENV_TYPE0 + i] = (name, None, i)
    for f in rig.fingers:
        out[FINGER_TYPE0 + f.index] = (f.name, f.index, len(rig.environment) + f.index)
    return out


def read_contacts(h: SpaceHandles, names: dict[int, tuple[str, int | None, int]], dt: float) -> tuple[RigContact, ...]:
    """Contacts of the object in the last Pymunk step of length ``dt``, with forces from impulses.

    ``names`` from :func:`body_names`. Ordered like the model's contacts: environment polygons, then the left and
    the right finger; by point (x, then y) within each body."""
    arbiters: list[pymunk.Arbiter] = []
    h.obj.each_arbiter(arbiters.append)
    rows = []
    for arb in arbiters:
        shape_a, shape_b = arb.shapes
        obj_is_b = shape_b.body is h.obj
        name, finger, rank = names[(shape_a if obj_is_b else shape_b).collision_type]
        cps = arb.contact_point_set
        sign = 1.0 if obj_is_b else -1.0  # the arbiter normal points from shape a to shape b
        nx, ny = sign * cps.normal.x, sign * cps.normal.y
        raw = arb._arbiter  # per-point impulses (see module docstring)
        for i, cp in enumerate(cps.points):
            pa, pb = cp.point_a, cp.point_b
            px, py = 0.5 * (pa.x + pb.x), 0.5 * (pa.y + pb.y)
            rows.append((rank, px, py, name, finger, nx, ny, raw.contacts[i].jnAcc / dt, max(0.0, -cp.distance)))
    rows.sort(key=lambda r: r[:3])
    return tuple(
        RigContact(name, finger, np.array([px, py]), np.array([nx, ny]), float(f), float(d))
        for _, px, py, name, finger, nx, ny, f, d in rows
    )
