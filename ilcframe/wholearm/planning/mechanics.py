"""The planner's quasi-static model of one rig + object: eq. 1 projection, eqs. 2-3 torque range, eqs. 4-5
modes.

Everything is evaluated on a kept contact set S (a tuple of :class:`~ilcframe.wholearm.planning.features.Feature`) with
finger V velocity-controlled and T = 1 - V torque-controlled:

- :meth:`Mechanics.project` holds theta_V fixed and solves gaps_S(q) = 0 for the unknowns z = (x, y, phi,
  theta_T) by Newton's method with the Jacobian [G_S^T  -J_{S,T}] of eq. 1 (least squares when |S| > 4).
  This is eq. 1
  integrated with its drift removed, so contacts stay exact along a motion;
- :meth:`Mechanics.rates` is eq. 1 itself (``solve_motion`` of the mechanics module): xdot_O and thetadot_T
  from thetadot_V, refused as singular above ``max_condition``;
- :meth:`Mechanics.torque_range` is eqs. 2-3 through the mechanics module's LP (the rig's configured backend);
- :meth:`Mechanics.assignment` is the rank rule of eqs. 4-5 (``assign_modes``) with the configured tie break.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.wholearm.mechanics.kinematics import MotionSolution, grasp_matrix, solve_motion
from ilcframe.wholearm.mechanics.layout import ObjectLayout, RigLayout
from ilcframe.wholearm.mechanics.modes import ModeAssignment, assign_modes
from ilcframe.wholearm.mechanics.statics import TorqueRange, statics_problem
from ilcframe.wholearm.mechanics.statics_lp import torque_range_solver
from ilcframe.wholearm.planning.features import Feature, Geometry, split

#: eq. 1 solutions remembered (cleared when full; a motion revisits only the last configuration or two)
RATES_CACHE_SIZE = 32

Features = tuple[Feature, ...]


@dataclass(frozen=True)
class Projection:
    """Result of :meth:`Mechanics.project`: the configuration q (5,), the largest |gap| left (m), success."""

    q: np.ndarray
    residual: float
    ok: bool


class Mechanics:
    """Quasi-static model used by both planner phases (built once per plan)."""

    def __init__(self, rig: RigLayout, obj: ObjectLayout, tie_break: str = "keep", newton_tol: float = 1e-10):
        self.rig = rig
        self.obj = obj
        self.geo = Geometry(rig, obj)
        self.solver = torque_range_solver(rig)
        self.tie_break = tie_break
        self.newton_tol = newton_tol
        self.max_condition = rig.mechanics.max_condition
        self._rates: dict[tuple, MotionSolution] = {}

    # ------------------------------------------------------------------------------------------ eq. 1
    def project(self, S: Features, q: np.ndarray, V: int, iters: int = 12) -> Projection:
        """Newton: theta_V = q[V] fixed, solve gaps_S = 0 for (x, y, phi, theta_T); q (5,) first guess."""
        q = np.array(q, dtype=float)
        T = 1 - V
        cols = [2, 3, 4, T]  # q indices of the unknowns
        jcols = [0, 1, 2, 3 + T]  # gap_jacobian columns of the same unknowns
        for _ in range(iters):
            g = self.geo.gaps(S, q)
            if np.max(np.abs(g)) <= self.newton_tol:
                return Projection(q, float(np.max(np.abs(g))), True)
            A = self.geo.gap_jacobian(S, q)[:, jcols]
            dz, *_ = np.linalg.lstsq(A, -g, rcond=None)
            if not np.all(np.isfinite(dz)) or np.max(np.abs(dz)) > 0.5:
                break
            q[cols] += dz
        g = self.geo.gaps(S, q)
        res = float(np.max(np.abs(g)))
        return Projection(q, res, res <= max(self.newton_tol, 1e-9))

    def close_all(self, S: Features, q: np.ndarray, iters: int = 12) -> Projection:
        """Newton with every coordinate free (minimum-norm steps): the configuration nearest q closing all of
        S, e.g. the contact state at an event, where one more contact than eq. 1 needs is touching."""
        q = np.array(q, dtype=float)
        order = [2, 3, 4, 0, 1]  # gap_jacobian's column order in q
        for _ in range(iters):
            g = self.geo.gaps(S, q)
            if np.max(np.abs(g)) <= self.newton_tol:
                break
            dz, *_ = np.linalg.lstsq(self.geo.gap_jacobian(S, q), -g, rcond=None)
            if not np.all(np.isfinite(dz)) or np.max(np.abs(dz)) > 0.5:
                break
            q[order] += dz
        res = float(np.max(np.abs(self.geo.gaps(S, q))))
        return Projection(q, res, res <= max(self.newton_tol, 1e-9))

    def matrices(self, S: Features, q: np.ndarray, V: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(G (3, n), J_V (n,), J_T (n,)) of eq. 1 for the kept contacts at q."""
        J = self.geo.gap_jacobian(S, q)
        return J[:, :3].T.copy(), -J[:, 3 + V], -J[:, 3 + (1 - V)]

    def rates(self, S: Features, q: np.ndarray, V: int, thetadot_V: float = 1.0) -> MotionSolution:
        """Eq. 1: object twist and theta_T rate for ``thetadot_V``; SingularContactError if singular.

        Remembered for the last few (S, q, V, thetadot_V): a motion step checks eq. 1 at its configuration
        and the next step's predictor asks for the same rates there again."""
        key = (S, np.asarray(q, dtype=float).tobytes(), V, thetadot_V)
        sol = self._rates.get(key)
        if sol is None:
            G, JV, JT = self.matrices(S, q, V)
            sol = solve_motion(G, JV, JT, thetadot_V, max_condition=self.max_condition, consistency_tol=1e-6)
            if len(self._rates) >= RATES_CACHE_SIZE:
                self._rates.clear()
            self._rates[key] = sol
        return sol

    def qdot(self, S: Features, q: np.ndarray, V: int, thetadot_V: float = 1.0) -> np.ndarray:
        """dq/dt (5,) from eq. 1 (joint rates first, then the object twist)."""
        sol = self.rates(S, q, V, thetadot_V)
        qd = np.zeros(5)
        qd[V] = thetadot_V
        qd[1 - V] = sol.thetadot_T
        qd[2:5] = sol.xdot_O
        return qd

    # ------------------------------------------------------------------------------------------ eqs. 2-5
    def torque_range(self, S: Features, q: np.ndarray, T: int) -> TorqueRange:
        """Eqs. 2-3: torque range of finger T with contacts S at q (empty range if infeasible)."""
        theta, pose = split(q)
        contacts = self.geo.contacts_at(S, q)
        problem = statics_problem(self.rig, self.obj, contacts, theta, pose, T)
        return self.solver.solve(problem)

    def assignment(self, S: Features, q: np.ndarray, current: int | None) -> ModeAssignment:
        """Eqs. 4-5: which finger is velocity-controlled for contact set S at q."""
        contacts = self.geo.contacts_at(S, q)
        return assign_modes(grasp_matrix(contacts, q[2:5]), contacts, self.tie_break, current)

    # ------------------------------------------------------------------------------------------ 3 contacts
    def equilibrium_torque(self, S: Features, q: np.ndarray, T: int) -> tuple[float, np.ndarray, float]:
        """With exactly 3 kept contacts eq. 2 has a unique solution: f = -G^{-1} g_O and tau_T* = g_T + J_T^T
        f.

        Returns (tau_T*, f (3,) in :meth:`Geometry.ordered` order, condition number of G); NaNs if
        singular."""
        theta, pose = split(q)
        contacts = self.geo.contacts_at(S, q)
        p = statics_problem(self.rig, self.obj, contacts, theta, pose, T)
        cond = float(np.linalg.cond(p.G))
        if not np.isfinite(cond) or cond > self.max_condition:
            return float("nan"), np.full(3, np.nan), cond
        f = np.linalg.solve(p.G, -p.g_O)
        return float(p.g_T + p.J_T @ f), f, cond

    def _torque_residual(self, S: Features, q: np.ndarray, T: int, tau: float) -> np.ndarray:
        return np.r_[self.geo.gaps(S, q), self.equilibrium_torque(S, q, T)[0] - tau]

    def torque_jacobian(self, S: Features, q: np.ndarray, T: int, eps: float = 1e-7) -> np.ndarray:
        """(5,) d tau_T* / d q by central differences (q order: theta_left, theta_right, x, y, phi)."""
        g = np.zeros(5)
        for i in range(5):
            dq = np.zeros(5)
            dq[i] = eps
            g[i] = (self.equilibrium_torque(S, q + dq, T)[0] - self.equilibrium_torque(S, q - dq, T)[0]) / (
                2 * eps
            )
        return g

    def project_torque(self, S: Features, q: np.ndarray, V: int, tau: float, iters: int = 12) -> Projection:
        """3 kept contacts and the torque finger at ``tau``: solve gaps_S = 0 and tau_T*(q) = tau for
        (x, y, phi, theta_T) at fixed theta_V (the torque finger's equilibrium along the 1-DOF contact
        family)."""
        q = np.array(q, dtype=float)
        T = 1 - V
        cols = [2, 3, 4, T]
        jcols = [0, 1, 2, 3 + T]
        for _ in range(iters):
            r = self._torque_residual(S, q, T, tau)
            if not np.all(np.isfinite(r)):
                break
            if np.max(np.abs(r[:3])) <= self.newton_tol and abs(r[3]) <= 1e3 * self.newton_tol:
                return Projection(q, float(np.max(np.abs(r[:3]))), True)
            A = np.vstack([self.geo.gap_jacobian(S, q)[:, jcols], self.torque_jacobian(S, q, T)[cols]])
            dz, *_ = np.linalg.lstsq(A, -r, rcond=None)
            if not np.all(np.isfinite(dz)) or np.max(np.abs(dz)) > 0.5:
                break
            q[cols] += dz
        r = self._torque_residual(S, q, T, tau)
        ok = bool(np.all(np.isfinite(r))) and np.max(np.abs(r[:3])) <= 1e-9 and abs(r[3]) <= 1e-6
        return Projection(q, float(np.max(np.abs(r[:3]))) if np.all(np.isfinite(r)) else np.inf, ok)

    def family_stiffness(self, S: Features, q: np.ndarray, V: int) -> float:
        """d tau_T* / d theta_T along the 1-DOF family of configurations that keep the 3 contacts at fixed
        theta_V.

        The equilibrium of the torque finger at a constant torque is stable iff this is > 0: the potential
        U = U_gravity - tau_T theta_T has U'' = (d tau_T*/ds)(d theta_T/ds) on the family (see
        docs/planner.md)."""
        T = 1 - V
        cols = [2, 3, 4, T]
        A = self.geo.gap_jacobian(S, q)[:, [0, 1, 2, 3 + T]]
        vt = np.linalg.svd(A)[2]
        d = np.zeros(5)
        d[cols] = vt[-1]
        if abs(d[T]) < 1e-9:
            return float("nan")
        return float(self.torque_jacobian(S, q, T) @ d / d[T])

    def torque_qdot(self, S: Features, q: np.ndarray, V: int, thetadot_V: float = 1.0) -> np.ndarray:
        """dq/dt (5,) of a 3-contact motion at constant torque: d/dt [gaps; tau_T*] = 0 given thetadot_V."""
        T = 1 - V
        cols = [2, 3, 4, T]
        A = np.vstack([self.geo.gap_jacobian(S, q)[:, [0, 1, 2, 3 + T]], self.torque_jacobian(S, q, T)[cols]])
        b = -np.r_[self.geo.gap_jacobian(S, q)[:, 3 + V], self.torque_jacobian(S, q, T)[V]] * thetadot_V
        z = np.linalg.solve(A, b)
        qd = np.zeros(5)
        qd[V] = thetadot_V
        qd[cols] = z
        return qd
