"""Constrained norm-optimal ILC: the lifted update as a quadratic programme (solved by PIQP or Clarabel).

Lifted plant G (n p, n m), rows aligned with the error (``_lifted_io``). Stacking is time-first, each sample with
its channels: u = (u(0)_1 .. u(0)_m, u(1)_1, ..., u(n-1)_m), the row-major flattening of an (n, m) record, as
in ``ilcframe.learning.lifted``. After trial k, with the model's prediction e_{k+1} = e_k - G (u - u_k):

    minimise    J(u) = ||e_k - G (u - u_k)||_Qe^2 + ||u - u_k||_S^2 + ||u||_R^2            over u = u_{k+1}
    subject to  lo(t) <= u(t) <= hi(t)                          t = 0 .. n-1       (per channel)
                -r <= u(t+1) - u(t) <= r                        t = 0 .. n-2       (per channel)

With H0 = G^T Qe G + S this is, up to a constant, the QP (``constrained_qp_data``)

    minimise 1/2 u^T P u + q^T u   s.t.   l <= A u <= u_bar,
    P = 2 (H0 + R),   q = -2 (H0 u_k + G^T Qe e_k),   A = [ I_{nm} ; D (x) I_m ]   (D: (n-1, n) first difference)

Without binding bounds the minimiser is the closed-form norm-optimal update u_k + (H0 + R)^-1 (G^T Qe e_k -
R u_k) (``ilcframe.learning.norm_optimal``).

``ConstrainedILC`` solves it for the change du = u - u_k, in one of two forms (``ConstrainedILC.form``):

- ``"dense"`` (a lifted G): minimise 1/2 du^T P du - 2 (G^T Qe e_k - R u_k)^T du s.t. the rows of A du <=
  u_bar - A u_k and -A du <= A u_k - l with finite bounds; P is dense, so every interior-point iteration
  factors an (n m) dense block: seconds per update at n m = 4000.
- ``"state_space"`` (``state_space=(A, B, C, D)``, read with ``shift``): the partially condensed variables z of
  :mod:`ilcframe.learning.structured` (du = E z), minimise 1/2 z^T (2 H_z) z - 2 g^T z s.t. F z = 0 (the
  dynamics) and the same bound rows on E z; P block diagonal and F banded, so each iteration's KKT
  factorisation is sparse, O(n).

The dense form is solved by Clarabel (an interior-point method), set up once per instance with q = 0, so that its
equilibration depends on P and A only; each update writes q and the bound vector and solves from Clarabel's own
starting point. The state-space form is solved by PIQP (:mod:`ilcframe.learning.box_qp`), which takes the input
bounds as bounds on the variables du = z[u_index] and keeps only the rate bounds as rows: about 2.5 times faster
at N = 2000, m = 2; should PIQP not solve it, Clarabel does. No solver state carries from one update to the next:
an update is a pure function of (u_k, e_k), and a fresh instance returns bit-identical results (a resumed campaign
rebuilds the same inputs).
A solve that ends neither Solved nor AlmostSolved (Clarabel's statuses; e.g. PrimalInfeasible for bounds that
jump by more than the rate bound allows) raises LearningInputError.
Weights as in ``norm_optimal``: scalar, diagonal (n m,) or full symmetric (block diagonal per sample in the
state-space form); Qe, R PSD, S positive definite (P definite). Bounds lo, hi: None (unbounded), a scalar, (m,)
per channel or (n, m) per sample; r: None, a scalar or (m,), r >= 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import clarabel
import numpy as np
from scipy import sparse

from ilcframe.learning._lifted_io import as_lifted_matrix, lifted_record, to_record
from ilcframe.learning._validate import LearningInputError, check_array_finite
from ilcframe.learning.box_qp import SparseBoxQP
from ilcframe.learning.structured import CondensedTrial, ShiftedRealisation, Weight, lifted_weight

#: Clarabel settings for every solve (``ConstrainedILC(..., **settings)`` overrides them). Data updates need
#: presolve off and structural zeros kept.
DEFAULT_SETTINGS = {"verbose": False, "presolve_enable": False, "input_sparse_dropzeros": False,
                    "tol_gap_abs": 1e-10, "tol_gap_rel": 1e-12, "tol_feas": 1e-10, "max_iter": 200,
                    "iterative_refinement_enable": False}
_FORM_SETTINGS = {"dense": {"direct_solve_method": "faer", "max_threads": 1},
                  "state_space": {"direct_solve_method": "qdldl"}}
_ACCEPTED = ("Solved", "AlmostSolved")
#: the tolerances of a second solve when the first stalls (Clarabel's defaults): a badly scaled plant (e.g. the
#: hand's inverse inertias, 1e3 to 1e6) can leave the tight default gap out of reach, ending in InsufficientProgress
RELAXED_TOLERANCES = {"tol_gap_abs": 1e-8, "tol_gap_rel": 1e-8, "tol_feas": 1e-8}


@dataclass(frozen=True)
class QPData:
    """minimise 1/2 x^T P x + q^T x s.t. l <= A x <= u: P (n, n) dense symmetric, A sparse (n_c, n), l, u (n_c,)."""

    P: np.ndarray
    q: np.ndarray
    A: sparse.csc_matrix
    l: np.ndarray
    u: np.ndarray


@dataclass(frozen=True)
class SolveInfo:
    """What the last solve reported: Clarabel's status, iterations (``iter``), solve time (s), objective."""

    status: str
    iter: int
    solve_time: float
    obj_val: float
    relaxed: bool = False  # solved with RELAXED_TOLERANCES after the tight solve stalled
    solver: str = "clarabel"  # "piqp" (the state-space form's first try) or "clarabel"


def _bound(b: object, n: int, m: int, name: str, fill: float) -> np.ndarray:
    if b is None:
        return np.full((n, m), fill)
    arr = np.asarray(b, dtype=float)
    if arr.ndim == 0 or arr.shape in ((m,), (n, m)):
        out = np.broadcast_to(arr, (n, m)).astype(float)
    else:
        raise LearningInputError(f"bound {name} must be None, a scalar, ({m},) or ({n}, {m}), got {arr.shape}")
    if np.isnan(out).any():
        raise LearningInputError(f"bound {name} holds NaN")
    return out


def constraint_data(
    n: int, m: int, lo: object = None, hi: object = None, rate: object = None
) -> tuple[sparse.csc_matrix, np.ndarray, np.ndarray]:
    """(A ((2n-1) m, n m), l, u) of the input and rate bounds (module docstring); checks lo <= hi and r >= 0."""
    lo_a, hi_a = _bound(lo, n, m, "lo", -np.inf), _bound(hi, n, m, "hi", np.inf)
    bad = np.argwhere(lo_a > hi_a)
    if bad.size:
        t, c = (int(i) for i in bad[0])
        raise LearningInputError(f"input bounds: lo > hi at sample {t}, channel {c}; the QP has no solution")
    r = _bound(rate, n - 1, m, "rate", np.inf) if n > 1 else np.zeros((0, m))
    if (r < 0).any():
        raise LearningInputError("rate bound r must be >= 0")
    diff = sparse.diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n))
    A = sparse.vstack([sparse.identity(n * m), sparse.kron(diff, sparse.identity(m))], format="csc")
    return A, np.concatenate([lo_a.ravel(), -r.ravel()]), np.concatenate([hi_a.ravel(), r.ravel()])


def constrained_qp_data(
    G: object, Qe: object, S: object, R: object | None, u_k: object, e_k: object,
    lo: object = None, hi: object = None, rate: object = None,
) -> QPData:
    """The QP of one constrained norm-optimal update in u (module docstring): u_k (n, m), e_k (n, p) aligned
    with G (n p, n m)."""
    G = as_lifted_matrix(G, "G")
    u, e, m, _ = lifted_record(u_k, e_k, G)
    Qe_w, S_w, R_w = _weights(G.shape, Qe, S, R, m, G.shape[0] // (u.size // m))
    H0 = _gt_weighted(G, Qe_w) @ G
    S_w.add_to(H0)
    P = H0.copy()
    if R_w is not None:
        R_w.add_to(P)
    A, lower, upper = constraint_data(u.size // m, m, lo, hi, rate)
    return QPData(P=2.0 * P, q=-2.0 * (H0 @ u + _gt_weighted(G, Qe_w) @ e), A=A, l=lower, u=upper)


def _weights(shape, Qe, S, R, m: int, p: int) -> tuple[Weight, Weight, Weight | None]:
    n_y, n_u = shape
    return (lifted_weight(Qe, n_y, "Qe", block=p), lifted_weight(S, n_u, "S", block=m, definite=True),
            None if R is None else lifted_weight(R, n_u, "R", block=m))


def _gt_weighted(G: np.ndarray, Qe: Weight) -> np.ndarray:
    return (G * Qe.diag[:, None]).T if Qe.full is None else G.T @ Qe.full


def _settings(form: str, overrides: dict[str, object]) -> clarabel.DefaultSettings:
    st = clarabel.DefaultSettings()
    for k, v in {**DEFAULT_SETTINGS, **_FORM_SETTINGS[form], **overrides}.items():
        if not hasattr(st, k) or k.startswith("_"):
            raise LearningInputError(f"constrained ILC: {k!r} is not a Clarabel setting")
        setattr(st, k, v)
    if st.presolve_enable or st.input_sparse_dropzeros:
        raise LearningInputError("constrained ILC: presolve_enable and input_sparse_dropzeros must stay False "
                                 "(the solver is set up once and its q and b are updated per trial)")
    return st


class ConstrainedILC:
    """The constrained update (module docstring): the dense form by Clarabel, set up once per instance; the
    state-space form by PIQP, set up afresh every solve, with Clarabel (set up when first needed) as its fallback.

    ``G`` (n p, n m) with ``n_inputs`` m; or None with ``state_space=(A, B, C, D)`` read with ``shift`` (error
    row t is y(t + shift)) and ``n_samples`` = n, the rows of the aligned records ``update`` takes (with both,
    the realisation is used and checked against G). Weights and bounds as in the module docstring;
    ``block_length``: samples per condensed block (state-space form); ``settings``: Clarabel settings overriding
    ``DEFAULT_SETTINGS`` (PIQP's are :data:`ilcframe.learning.box_qp.SETTINGS`). ``last_info``: what the last
    solve reported (never read by a solve).
    """

    def __init__(
        self, G: object | None, Qe: object, S: object, R: object | None = None, *, n_inputs: int | None = None,
        lo: object = None, hi: object = None, rate: object = None, state_space: tuple | None = None,
        shift: int = 0, n_samples: int | None = None, block_length: int | None = None, **settings: object,
    ):
        self.G = None if G is None else as_lifted_matrix(G, "G")
        if state_space is None:
            if self.G is None:
                raise LearningInputError("constrained ILC needs a lifted G or state_space=(A, B, C, D)")
            m = 1 if n_inputs is None else int(n_inputs)
            if m < 1 or self.G.shape[1] % m:
                raise LearningInputError(f"G has {self.G.shape[1]} columns, not a multiple of n_inputs = {n_inputs}")
            n = self.G.shape[1] // m
            if self.G.shape[0] % n:
                raise LearningInputError(f"G has {self.G.shape[0]} rows, not a multiple of n = {n} samples")
            p = self.G.shape[0] // n
            if shift:
                raise LearningInputError("shift is read only with state_space (a lifted G is already aligned with "
                                         "the error rows)")
            self.form = "dense"
        else:
            ss = tuple(state_space)
            ss = ss if len(ss) == 4 else (*ss, None) if len(ss) == 3 else None
            if ss is None:
                raise LearningInputError("state_space must be (A, B, C, D) (or (A, B, C))")
            model = ShiftedRealisation(*ss, shift=shift)
            _, m, p = model.dims
            if n_inputs is not None and int(n_inputs) != m:
                raise LearningInputError(f"n_inputs = {n_inputs} but the realisation's B has {m} columns")
            if self.G is not None:
                n = self.G.shape[1] // m
                model.check_lifted(self.G, n)
            elif n_samples is None or int(n_samples) < 1:
                raise LearningInputError("state_space without G needs n_samples >= 1 (the aligned record length)")
            else:
                n = int(n_samples)
            self.form = "state_space"
        self.n, self.m, self.p = n, m, p
        self.Qe, self.S, self.R = _weights((n * p, n * m), Qe, S, R, m, p)
        self._box, lower, upper = constraint_data(n, m, lo, hi, rate)
        self._fin_hi, self._fin_lo = np.isfinite(upper), np.isfinite(lower)
        self._upper, self._lower = upper[self._fin_hi], lower[self._fin_lo]
        if self.form == "dense":
            H = _gt_weighted(self.G, self.Qe) @ self.G
            self.S.plus(self.R).add_to(H)
            P = sparse.csc_matrix(np.triu(2.0 * H))
            E = sparse.identity(n * m, format="csr")
            eq = sparse.csr_matrix((0, n * m))
        else:
            self._trial = CondensedTrial(model, n, block_length)
            P = sparse.triu(2.0 * self._trial.hessian(self.Qe, self.S.plus(self.R)), format="csc")
            E, eq = self._trial.E, self._trial.F
        box = (self._box @ E).tocsr()
        A = sparse.vstack([eq, box[self._fin_hi], -box[self._fin_lo]], format="csc")
        cones = ([clarabel.ZeroConeT(eq.shape[0])] if eq.shape[0] else []) + (
            [clarabel.NonnegativeConeT(A.shape[0] - eq.shape[0])] if A.shape[0] > eq.shape[0] else [])
        self._n_eq = eq.shape[0]
        self._problem = (P, A, cones)
        self._settings = settings
        _settings(self.form, settings)  # checked now, also where Clarabel is only the fallback
        self._bounds = (lower, upper)
        # the state-space form: PIQP first, the input bounds as bounds on the variables z[u_index] (set up with the
        # bounds of u_k = 0, which fix which sides are finite); Clarabel, set up when first needed, if it fails
        nm = n * m
        self._rows = nm + np.flatnonzero(np.isfinite(lower[nm:]) | np.isfinite(upper[nm:]))  # rate rows that bound
        self._box_qp = None if self.form == "dense" else SparseBoxQP(
            P, eq, box[self._rows], lower[self._rows], upper[self._rows],
            *self._variable_bounds(lower[:nm], upper[:nm]))
        self._solver = self._new_solver(settings) if self.form == "dense" else None
        self._relaxed_solver: clarabel.DefaultSolver | None = None  # set up the first time a solve stalls
        self.last_info: SolveInfo | None = None

    def _variable_bounds(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x_l, x_u) over the condensed variables z: the input bounds on z[u_index], free elsewhere."""
        x_l, x_u = np.full(self._trial.n_z, -np.inf), np.full(self._trial.n_z, np.inf)
        x_l[self._trial.u_index], x_u[self._trial.u_index] = lo, hi
        return x_l, x_u

    def _new_solver(self, settings: dict[str, object]) -> clarabel.DefaultSolver:
        P, A, cones = self._problem
        return clarabel.DefaultSolver(P, np.zeros(P.shape[0]), A, np.zeros(A.shape[0]), cones,
                                      _settings(self.form, settings))

    def _solve(self, solver: clarabel.DefaultSolver, q: np.ndarray, b: np.ndarray):
        solver.update(q=q, b=b)
        return solver.solve()

    def _q(self, u: np.ndarray, e: np.ndarray) -> np.ndarray:
        if self.form == "dense":
            q = self.G.T @ self.Qe.matvec(e)
            if self.R is not None:
                q = q - self.R.matvec(u)
        else:
            q = self._trial.gradient(self.Qe, self.R, u, e)
        return -2.0 * q

    def update(self, u_k: object, e_k: object) -> np.ndarray:
        """u_{k+1}: u_k (n,) | (n, m), e_k (n,) | (n, p) aligned with the model's rows; returns u_k's shape."""
        u, e, m, u_1d = self._record(u_k, e_k)
        Au = self._box @ u
        q = self._q(u, e)
        if self._box_qp is not None:
            z = self._solve_box(q, Au)
            if z is not None:
                return self._result(u, z[self._trial.u_index], m, u_1d)
            self._solver = self._solver or self._new_solver(self._settings)
        b = np.concatenate([np.zeros(self._n_eq), self._upper - Au[self._fin_hi], Au[self._fin_lo] - self._lower])
        sol = self._solve(self._solver, q, b)
        status, relaxed = str(sol.status), False
        if status == "InsufficientProgress":  # the same QP again at looser tolerances, from a solver of its own
            if self._relaxed_solver is None:
                self._relaxed_solver = self._new_solver({**self._settings, **RELAXED_TOLERANCES})
            sol = self._solve(self._relaxed_solver, q, b)
            status, relaxed = str(sol.status), True
        self.last_info = SolveInfo(status, int(sol.iterations), float(sol.solve_time), float(sol.obj_val), relaxed)
        if status not in _ACCEPTED:
            raise LearningInputError(
                f"constrained ILC QP not solved: Clarabel status '{status}' after {sol.iterations} iterations; "
                "check that the input and rate bounds admit a solution (e.g. time-varying bounds that jump by "
                "more than the rate bound allows)"
            )
        z = np.asarray(sol.x, dtype=float)
        return self._result(u, z if self.form == "dense" else z[self._trial.u_index], m, u_1d)

    def _solve_box(self, q: np.ndarray, Au: np.ndarray) -> np.ndarray | None:
        """The state-space QP by PIQP, with every bound shifted by u_k (the variables are du): z, or None."""
        lower, upper = self._bounds
        nm = self.n * self.m
        lo, hi = lower - Au, upper - Au
        sol = self._box_qp.solve(q, lo[self._rows], hi[self._rows], *self._variable_bounds(lo[:nm], hi[:nm]))
        self.last_info = SolveInfo(sol.status, sol.iterations, sol.solve_time, float("nan"), solver="piqp")
        return sol.x

    def _result(self, u: np.ndarray, du: np.ndarray, m: int, u_1d: bool) -> np.ndarray:
        x = u + du
        check_array_finite(x, "constrained ILC solution")
        return to_record(x, m, u_1d)

    def _record(self, u_k: object, e_k: object) -> tuple[np.ndarray, np.ndarray, int, bool]:
        shape = (self.n * self.p, self.n * self.m)
        u, e, m, u_1d = lifted_record(u_k, e_k, _Shape(shape))  # type: ignore[arg-type]
        if m != self.m:
            raise LearningInputError(f"u_k has {m} channels, the solver was built for n_inputs = {self.m}")
        return u, e, m, u_1d


class _Shape:
    """Stands in for G in ``lifted_record``'s shape check (only ``.shape`` is read)."""

    def __init__(self, shape: tuple[int, int]):
        self.shape = shape
