"""Contact kinematics of the whole-arm system, SPEC §1 eq. 1 (seed 001 §II).

With n frictionless contacts, keeping every contact constrains only the relative velocity along each normal:

    [ G_n^T   -J_nT ] [ xdot_O ; thetadot_T ] = J_nV thetadot_V                                    (eq. 1)

- ``xdot_O`` (3,) = (xdot, ydot, thetadot) of the object frame origin, i.e. the time derivative of the pose;
- ``G_n`` (3, n): column i = [n_i ; (p_i - o) x n_i], the unit wrench about the object origin ``o`` of a unit force
  along the inward normal ``n_i`` at the contact point ``p_i``; ``G_n^T xdot_O`` is the object's normal velocity;
- ``J_n`` (n, 2): entry (i, f) = (p_i - joint_f) x n_i if contact i is on finger f, else 0; ``J_n[i, f] thetadot_f``
  is finger f's velocity along ``n_i`` at the contact. Column 0/1 are the left/right fingers: which one is J_nV or
  J_nT depends on the control-mode assignment.

The solve is refused (:class:`SingularContactError`, with the condition number) when the n x 4 matrix has rank < 4
or its condition number exceeds ``max_condition``. With n > 4 (redundant contacts) the least-squares solution is
returned with its residual; a residual above ``consistency_tol`` means the commanded motion cannot keep every
contact (``consistent`` is False) - the contact state must change.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.errors import SingularContactError
from ilcframe.wholearm.mechanics.contacts import Contact
from ilcframe.wholearm.mechanics.geometry import cross2


def grasp_matrix(contacts: tuple[Contact, ...], pose: np.ndarray) -> np.ndarray:
    """Normal grasp matrix G_n (3, n) about the object frame origin ``pose[:2]``."""
    if not contacts:
        return np.zeros((3, 0))
    p = np.array([c.point for c in contacts])
    n = np.array([c.normal for c in contacts])
    return np.vstack([n.T, cross2(p - np.asarray(pose, dtype=float)[:2], n)[None, :]])


def normal_jacobians(contacts: tuple[Contact, ...], joints: np.ndarray) -> np.ndarray:
    """Normal Jacobians J_n (n, 2): column f for finger f (0 left, 1 right), joints (2, 2)."""
    J = np.zeros((len(contacts), 2))
    for i, c in enumerate(contacts):
        if c.finger is not None:
            J[i, c.finger] = float(cross2(c.point - joints[c.finger], c.normal))
    return J


@dataclass(frozen=True)
class MotionSolution:
    """Eq. 1 solved: xdot_O (3,), thetadot_T, and diagnostics of the n x 4 matrix."""

    xdot_O: np.ndarray
    thetadot_T: float
    condition: float
    rank: int
    residual: float
    consistent: bool


def solve_motion(
    G: np.ndarray,
    J_V: np.ndarray,
    J_T: np.ndarray,
    thetadot_V: float,
    max_condition: float = 1e6,
    consistency_tol: float = 1e-9,
) -> MotionSolution:
    """Solve eq. 1 for the object velocity and the torque finger's joint rate.

    G (3, n), J_V (n,), J_T (n,): grasp matrix and the velocity/torque fingers' normal Jacobians.
    ``consistency_tol`` scales with |J_V thetadot_V| (relative residual).
    Raises :class:`SingularContactError` if [G^T  -J_T] does not determine the motion.
    """
    A = np.hstack([G.T, -np.asarray(J_T, dtype=float).reshape(-1, 1)])
    b = np.asarray(J_V, dtype=float).reshape(-1) * thetadot_V
    n = A.shape[0]
    sv = np.linalg.svd(A, compute_uv=False) if n else np.zeros(0)
    rank = int(np.sum(sv > 1e-12 * (sv[0] if n else 1.0)))
    cond = float(sv[0] / sv[3]) if n >= 4 and sv[3] > 0 else float("inf")
    if rank < 4 or cond > max_condition:
        raise SingularContactError(
            f"eq. 1 is singular for this contact state: [G_n^T  -J_nT] is {n} x 4 with rank {rank} and condition "
            f"number {cond:.3g} (limit {max_condition:.3g}); the velocity finger does not determine the object "
            "motion - it needs at least 4 independent contact normals including the torque finger's"
        )
    x, *_ = np.linalg.lstsq(A, b, rcond=None)
    res = float(np.linalg.norm(A @ x - b))
    scale = max(float(np.linalg.norm(b)), 1e-12)
    return MotionSolution(
        xdot_O=x[:3].copy(),
        thetadot_T=float(x[3]),
        condition=cond,
        rank=rank,
        residual=res,
        consistent=res <= consistency_tol * scale + 1e-15,
    )
