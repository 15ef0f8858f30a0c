"""Quasi-static equilibrium and the torque range of the torque-controlled finger, SPEC §1 eqs. 2-3 (seed 001 §II).

    maximize tau_T  (and separately minimize tau_T)
    subject to  [ G_n ; -J_nT^T ] f_n = [ -g_O ; g_T - tau_T ]                                        (eq. 2)
                f_margin <= f_n <= f_cap          ("f_n > 0": compressive, at least a small margin)
                -tau_limit <= tau_T <= tau_limit
    T = { tau_T | tau_Tmin <= tau_T <= tau_Tmax }                                                      (eq. 3)

Signs: ``g_O`` (3,) is the gravity wrench *applied to* the object about its frame origin, so the first rows say
contact wrenches + gravity = 0. ``g_T`` is the gravity term of the finger's equation of motion
``I thetaddot + g(theta) = tau + (contact torques)``, i.e. ``g_T = -(gravity torque about the joint)`` =
``m |g| d cos(theta)`` for a link with its centre of mass at distance d along the axis; the last row is then
``tau_T - J_nT^T f_n - g_T = 0``. The velocity finger's torque is free (its servo supplies what is needed):
``tau_V = g_V + J_nV^T f_n``; with ``limit_velocity_finger`` it must also lie within +-tau_limit (not in the paper).

The paper's "f_n > 0" is enforced as ``f_n >= force_margin_N`` (default 0.01 N) so that a range never relies on a
contact that carries no load; ``f_cap`` (default 1000 N) bounds the LP. An infeasible grasp gives an *empty* range
(``feasible`` False, NaN bounds), never an exception. The LPs themselves are in
:mod:`ilcframe.wholearm.mechanics.statics_lp` (cvxpy reference and a direct Clarabel path).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from ilcframe.wholearm.mechanics.contacts import Contact
from ilcframe.wholearm.mechanics.geometry import cross2, rot
from ilcframe.wholearm.mechanics.kinematics import grasp_matrix, normal_jacobians
from ilcframe.wholearm.mechanics.layout import ObjectLayout, RigLayout


@dataclass(frozen=True)
class StaticsProblem:
    """The data of eq. 2 for one configuration and mode assignment.

    G (3, n), J_T (n,), J_V (n,), g_O (3,), g_T and g_V scalars (gravity terms of the torque and velocity fingers).
    """

    G: np.ndarray
    J_T: np.ndarray
    J_V: np.ndarray
    g_O: np.ndarray
    g_T: float
    g_V: float

    @property
    def n(self) -> int:
        return self.G.shape[1]


@dataclass(frozen=True)
class TorqueRange:
    """Eq. 3: [tau_min, tau_max] (N m) and the contact forces (n,) at each end; NaN and ``feasible`` False if empty."""

    tau_min: float
    tau_max: float
    feasible: bool
    f_at_min: np.ndarray
    f_at_max: np.ndarray
    status: str

    def contains(self, tau: float) -> bool:
        return self.feasible and self.tau_min <= tau <= self.tau_max


#: ends of a one-point range that the LP returns crossed by at most this (N m; measured up to 1.8e-15) are the point
POINT_RANGE_TOL_NM = 1e-9


def solved_range(
    tau_min: float, tau_max: float, f_at_min: np.ndarray, f_at_max: np.ndarray, status: str
) -> TorqueRange:
    """A feasible range from the LP's two ends; a one-point range crossed by round-off becomes that point."""
    if 0 < tau_min - tau_max <= POINT_RANGE_TOL_NM:
        tau_min = tau_max = 0.5 * (tau_min + tau_max)
    return TorqueRange(float(tau_min), float(tau_max), True, f_at_min, f_at_max, status)


def empty_range(n: int, status: str) -> TorqueRange:
    nan = np.full(n, np.nan)
    return TorqueRange(float("nan"), float("nan"), False, nan, nan.copy(), status)


def object_gravity_wrench(obj: ObjectLayout, pose: np.ndarray, gravity: np.ndarray) -> np.ndarray:
    """g_O (3,): gravity force at the centre of mass and its moment about the object frame origin."""
    pose = np.asarray(pose, dtype=float)
    F = obj.mass * np.asarray(gravity, dtype=float)
    r = rot(pose[2]) @ obj.com
    return np.array([F[0], F[1], float(cross2(r, F))])


def finger_gravity_term(rig: RigLayout, finger: int, theta: float) -> float:
    """g(theta) of finger ``finger``: minus the gravity torque about its joint (N m)."""
    f = rig.fingers[finger]
    r = rot(theta) @ f.com
    return -float(cross2(r, f.mass * rig.gravity))


def statics_problem(
    rig: RigLayout,
    obj: ObjectLayout,
    contacts: tuple[Contact, ...],
    theta: np.ndarray,
    pose: np.ndarray,
    torque_finger: int,
) -> StaticsProblem:
    """Assemble eq. 2 for finger ``torque_finger`` (0 left, 1 right) being torque-controlled."""
    theta = np.asarray(theta, dtype=float)
    J = normal_jacobians(contacts, rig.joints)
    v = 1 - torque_finger
    return StaticsProblem(
        G=grasp_matrix(contacts, pose),
        J_T=J[:, torque_finger].copy(),
        J_V=J[:, v].copy(),
        g_O=object_gravity_wrench(obj, pose, rig.gravity),
        g_T=finger_gravity_term(rig, torque_finger, theta[torque_finger]),
        g_V=finger_gravity_term(rig, v, theta[v]),
    )


def equilibrium_forces(problem: StaticsProblem, tau_T: float) -> tuple[np.ndarray, float]:
    """Non-negative contact forces (n,) closest to equilibrium at torque ``tau_T``, and the residual norm.

    Solves min ||[G; -J_T^T] f - [-g_O; g_T - tau_T]|| over f >= 0 (scipy NNLS). When the 4 x n matrix has rank n
    (e.g. 4 independent contacts) the forces are unique; a residual > 0 means ``tau_T`` admits no equilibrium.
    """
    A = np.vstack([problem.G, -problem.J_T[None, :]])
    b = np.r_[-problem.g_O, problem.g_T - tau_T]
    if problem.n == 0:  # no contact (scipy's nnls must not be called with an empty matrix)
        return np.zeros(0), float(np.linalg.norm(b))
    f, res = nnls(A, b)
    return f, float(res)


def object_point_wrench(points: np.ndarray, forces: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """Total wrench (3,) about ``origin`` (2,) of force vectors ``forces`` (k, 2) at ``points`` (k, 2)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    forces = np.asarray(forces, dtype=float).reshape(-1, 2)
    return np.r_[forces.sum(axis=0), np.sum(cross2(points - origin, forces))]
