"""The two linear programs of SPEC §1 eq. 2 (max and min of tau_T), solved as one LP.

Both LPs share their constraints and their objectives are separable, so they are solved together:

    maximize  tau_hi - tau_lo
    over      (f_hi, tau_hi), (f_lo, tau_lo)      each subject to eq. 2's constraints

whose optimum is (tau_Tmax, tau_Tmin) and whose infeasibility is that of eq. 2. Two backends, chosen by name
(``rig.mechanics.lp_backend``) from :data:`LP_BACKENDS`:

- ``"cvxpy"`` — the reference: a DPP-parametrised cvxpy problem built once for up to ``max_contacts`` contacts
  (unused force slots are pinned to 0 through their bounds) and re-solved with the solver named explicitly
  (CLARABEL or HIGHS); about 1 ms per configuration, mostly cvxpy's per-solve overhead;
- ``"clarabel"`` — the same LP written directly in Clarabel's conic form (A x + s = b, s in {0}^8 x R+^m),
  sized to the actual number of contacts; several times faster, cross-checked against the reference in the tests.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from typing import Protocol

import clarabel
import numpy as np
import scipy.sparse as sp

from ilcframe.errors import ConfigError
from ilcframe.wholearm.mechanics.layout import RigLayout
from ilcframe.wholearm.mechanics.statics import StaticsProblem, TorqueRange, empty_range, solved_range

log = logging.getLogger(__name__)

_FEASIBLE_CVXPY = ("optimal", "optimal_inaccurate")
_INFEASIBLE_CVXPY = ("infeasible", "infeasible_inaccurate")


class TorqueRangeSolver(Protocol):
    def solve(self, problem: StaticsProblem) -> TorqueRange: ...

    def solve_many(self, problems: Iterable[StaticsProblem]) -> list[TorqueRange]: ...


class _Base:
    def __init__(
        self,
        tau_limit: float,
        force_margin: float = 0.01,
        force_cap: float = 1000.0,
        max_contacts: int = 10,
        limit_velocity_finger: bool = False,
    ):
        self.tau_limit = float(tau_limit)
        self.force_margin = float(force_margin)
        self.force_cap = float(force_cap)
        self.max_contacts = int(max_contacts)
        self.limit_velocity_finger = bool(limit_velocity_finger)

    def _check_size(self, problem: StaticsProblem) -> None:
        if problem.n > self.max_contacts:
            raise ConfigError(
                "rig.mechanics.max_contacts",
                f"the configuration has {problem.n} contacts, more than the LP was built for ({self.max_contacts})",
                "raise max_contacts",
            )

    def solve_many(self, problems: Iterable[StaticsProblem]) -> list[TorqueRange]:
        """Torque ranges of a sequence of configurations (e.g. a trajectory), in order."""
        return [self.solve(p) for p in problems]


class CvxpyTorqueRange(_Base):
    """Reference backend: one parametrised cvxpy problem, built once, re-solved per configuration."""

    def __init__(self, tau_limit: float, *, solver: str = "CLARABEL", **kw: float | int | bool):
        import cvxpy as cp  # imported here: it takes seconds, and the fast backend does not need it

        super().__init__(tau_limit, **kw)  # type: ignore[arg-type]
        self._cp = cp
        if solver not in cp.installed_solvers():
            raise ConfigError(
                "rig.mechanics.cvxpy_solver", f"{solver} is not installed", ", ".join(cp.installed_solvers())
            )
        self.solver = solver
        m = self.max_contacts
        self.A = cp.Parameter((4, m), name="A")  # [G_n ; -J_nT^T], unused columns 0
        self.b = cp.Parameter(4, name="b")  # [-g_O ; g_T]
        self.lb = cp.Parameter(m, name="lb")
        self.ub = cp.Parameter(m, name="ub")
        self.jv = cp.Parameter(m, name="J_V")
        self.gv = cp.Parameter(name="g_V")
        self.f = [cp.Variable(m, name="f_hi"), cp.Variable(m, name="f_lo")]
        self.tau = [cp.Variable(name="tau_hi"), cp.Variable(name="tau_lo")]
        e4 = np.array([0.0, 0.0, 0.0, 1.0])
        cons = []
        for f, t in zip(self.f, self.tau):
            cons += [
                self.A @ f + e4 * t == self.b,
                f >= self.lb,
                f <= self.ub,
                t <= self.tau_limit,
                t >= -self.tau_limit,
            ]
            if self.limit_velocity_finger:
                cons += [cp.abs(self.gv + self.jv @ f) <= self.tau_limit]
        self.problem = cp.Problem(cp.Maximize(self.tau[0] - self.tau[1]), cons)
        assert self.problem.is_dpp()

    def solve(self, problem: StaticsProblem) -> TorqueRange:
        """Torque range (eq. 3) of one configuration."""
        self._check_size(problem)
        n, m = problem.n, self.max_contacts
        A = np.zeros((4, m))
        A[:3, :n] = problem.G
        A[3, :n] = -problem.J_T
        jv = np.zeros(m)
        jv[:n] = problem.J_V
        lb, ub = np.zeros(m), np.zeros(m)
        lb[:n], ub[:n] = self.force_margin, self.force_cap
        self.A.value, self.b.value = A, np.r_[-problem.g_O, problem.g_T]
        self.lb.value, self.ub.value, self.jv.value, self.gv.value = lb, ub, jv, problem.g_V
        try:
            self.problem.solve(solver=self.solver)
        except self._cp.error.SolverError as e:
            log.warning("torque range: %s failed (%s); reporting an empty range", self.solver, e)
            return empty_range(n, "solver_error")
        status = self.problem.status
        if status in _FEASIBLE_CVXPY:
            return solved_range(
                float(self.tau[1].value),
                float(self.tau[0].value),
                np.asarray(self.f[1].value[:n], dtype=float).copy(),
                np.asarray(self.f[0].value[:n], dtype=float).copy(),
                status,
            )
        if status not in _INFEASIBLE_CVXPY:
            log.warning("torque range: %s returned status %r; reporting an empty range", self.solver, status)
        return empty_range(n, status)


class ClarabelTorqueRange(_Base):
    """Fast backend: the same LP in Clarabel's conic form, built per configuration (no padding)."""

    _OK = ("Solved", "AlmostSolved")
    _INFEASIBLE = ("PrimalInfeasible", "AlmostPrimalInfeasible")

    def __init__(self, tau_limit: float, **kw: float | int | bool):
        super().__init__(tau_limit, **kw)  # type: ignore[arg-type]
        self.settings = clarabel.DefaultSettings()
        self.settings.verbose = False
        self._zero_P: dict[int, sp.csc_matrix] = {}  # the LP's (empty) quadratic term, per problem size

    def solve(self, problem: StaticsProblem) -> TorqueRange:
        """Torque range (eq. 3) of one configuration (any number of contacts: the LP is built to its size)."""
        n = problem.n
        k = n + 1  # one copy: [f (n), tau]
        Aeq = np.zeros((4, k))
        Aeq[:3, :n] = problem.G
        Aeq[3, :n] = -problem.J_T
        Aeq[3, n] = 1.0
        beq = np.append(-problem.g_O, problem.g_T)  # not np.r_: its index machinery showed in profiles here
        # inequalities of one copy, as rows of  M x <= h
        I = np.eye(k)
        rows = [-I[:n], I[:n], I[n:], -I[n:]]
        h = [np.full(n, -self.force_margin), np.full(n, self.force_cap), [self.tau_limit], [self.tau_limit]]
        if self.limit_velocity_finger:
            jv = np.append(problem.J_V, 0.0)[None, :]
            rows += [jv, -jv]
            h += [[self.tau_limit - problem.g_V], [self.tau_limit + problem.g_V]]
        M = np.vstack(rows)
        hv = np.concatenate([np.asarray(x, dtype=float) for x in h])
        r = len(M)
        A = np.zeros((8 + 2 * r, 2 * k))  # [[Aeq, 0], [0, Aeq], [M, 0], [0, M]]
        A[:4, :k] = A[4:8, k:] = Aeq
        A[8 : 8 + r, :k] = A[8 + r :, k:] = M
        b = np.concatenate((beq, beq, hv, hv))
        q = np.zeros(2 * k)
        q[n], q[k + n] = -1.0, 1.0  # minimise -tau_hi + tau_lo
        cones = [clarabel.ZeroConeT(8), clarabel.NonnegativeConeT(2 * len(hv))]
        P = self._zero_P.get(2 * k)
        if P is None:
            P = self._zero_P[2 * k] = sp.csc_matrix((2 * k, 2 * k))
        result = clarabel.DefaultSolver(P, q, _csc(A), b, cones, self.settings).solve()
        status = str(result.status)
        if status in self._OK:
            x = np.asarray(result.x, dtype=float)
            return solved_range(float(x[k + n]), float(x[n]), x[k : k + n].copy(), x[:n].copy(), status)
        if status not in self._INFEASIBLE:
            log.warning("torque range: Clarabel returned status %s; reporting an empty range", status)
        return empty_range(n, status)


def _csc(A: np.ndarray) -> sp.csc_matrix:
    """``sp.csc_matrix(A)`` of a dense matrix (the same canonical arrays), without its generic conversion path,
    which cost more than the solve here."""
    nz = A.T != 0  # column-major: row j of A.T is column j of A
    indptr = np.zeros(A.shape[1] + 1, dtype=np.int32)
    np.cumsum(nz.sum(axis=1), out=indptr[1:])
    _, rows = np.nonzero(nz)
    return sp.csc_matrix((A.T[nz], rows.astype(np.int32), indptr), shape=A.shape)


LP_BACKENDS: dict[str, type[_Base]] = {"cvxpy": CvxpyTorqueRange, "clarabel": ClarabelTorqueRange}


def torque_range_solver(rig: RigLayout, backend: str | None = None) -> TorqueRangeSolver:
    """The LP backend named ``backend`` (default ``rig.mechanics.lp_backend``) set up from the rig's settings."""
    mech = rig.mechanics
    name = backend or mech.lp_backend
    if name not in LP_BACKENDS:
        raise ConfigError("rig.mechanics.lp_backend", f"unknown backend {name!r}", ", ".join(LP_BACKENDS))
    kw: dict = dict(
        force_margin=mech.force_margin_N,
        force_cap=mech.force_cap_N,
        max_contacts=mech.max_contacts,
        limit_velocity_finger=mech.limit_velocity_finger,
    )
    if name == "cvxpy":
        kw["solver"] = mech.cvxpy_solver
    return LP_BACKENDS[name](rig.tau_limit, **kw)
