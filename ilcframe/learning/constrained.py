"""Constrained norm-optimal ILC: the lifted update as a quadratic programme (solved by OSQP).

Lifted plant G (n p, n m), rows aligned with the error (``_lifted_io``). Stacking is time-first, each sample with
its channels: u = (u(0)_1 .. u(0)_m, u(1)_1, ..., u(n-1)_m), the row-major flattening of an (n, m) record, as
in ``ilcframe.learning.lifted``. After trial k, with the model's prediction e_{k+1} = e_k - G (u - u_k):

    minimise    J(u) = ||e_k - G (u - u_k)||_Qe^2 + ||u - u_k||_S^2 + ||u||_R^2            over u = u_{k+1}
    subject to  lo(t) <= u(t) <= hi(t)                          t = 0 .. n-1       (per channel)
                -r <= u(t+1) - u(t) <= r                        t = 0 .. n-2       (per channel)

With H0 = G^T Qe G + S this is, up to a constant, the QP in OSQP's form

    minimise 1/2 u^T P u + q^T u   s.t.   l <= A u <= u_bar,
    P = 2 (H0 + R),   q = -2 (H0 u_k + G^T Qe e_k),   A = [ I_{nm} ; D (x) I_m ]   (D: (n-1, n) first difference)

Without binding bounds the minimiser is the closed-form norm-optimal update u_k + (H0 + R)^-1 (G^T Qe e_k -
R u_k) (``ilcframe.learning.norm_optimal``). Only q changes from trial to trial, so ``ConstrainedILC`` sets up
(and factors) P and A once and warm-starts each solve from the previous trial's solution. Weights as in
``norm_optimal``: scalar, diagonal (n m,) or full symmetric; Qe, R PSD, S positive definite (P definite).
Bounds lo, hi: None (unbounded), a scalar, (m,) per channel or (n, m) per sample; r: None, a scalar or (m,),
r >= 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import osqp
from scipy import sparse

from ilcframe.learning._lifted_io import as_lifted_matrix, lifted_record, to_record
from ilcframe.learning._validate import LearningInputError, check_array_finite, weight_matrix

DEFAULT_SETTINGS = {"eps_abs": 1e-9, "eps_rel": 1e-9, "polishing": True, "max_iter": 50_000, "verbose": False}


@dataclass(frozen=True)
class QPData:
    """minimise 1/2 x^T P x + q^T x s.t. l <= A x <= u: P (n, n) dense symmetric, A sparse (n_c, n), l, u (n_c,)."""

    P: np.ndarray
    q: np.ndarray
    A: sparse.csc_matrix
    l: np.ndarray
    u: np.ndarray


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
    """The QP of one constrained norm-optimal update: u_k (n, m), e_k (n, p) aligned with G (n p, n m)."""
    G = as_lifted_matrix(G, "G")
    u, e, m, _ = lifted_record(u_k, e_k, G)
    H0, GtQe, Rm = _hessian_parts(G, Qe, S, R)
    A, lower, upper = constraint_data(u.size // m, m, lo, hi, rate)
    return QPData(P=2.0 * (H0 + Rm), q=-2.0 * (H0 @ u + GtQe @ e), A=A, l=lower, u=upper)


def _hessian_parts(G, Qe, S, R) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n_y, n_u = G.shape
    Qe_m = weight_matrix(Qe, n_y, "Qe")
    S_m = weight_matrix(S, n_u, "S", definite=True)
    R_m = np.zeros((n_u, n_u)) if R is None else weight_matrix(R, n_u, "R")
    GtQe = G.T @ Qe_m
    return GtQe @ G + S_m, GtQe, R_m


class ConstrainedILC:
    """The constrained update with OSQP set up once (P, A factored) and warm-started across trials.

    G (n p, n m); ``n_inputs`` m; weights and bounds as in the module docstring; ``settings``: OSQP settings
    overriding ``DEFAULT_SETTINGS``. ``last_info``: the last solve's OSQP info (iterations, times, status).
    """

    def __init__(
        self, G: object, Qe: object, S: object, R: object | None = None, *, n_inputs: int = 1,
        lo: object = None, hi: object = None, rate: object = None, **settings: object,
    ):
        G = as_lifted_matrix(G, "G")
        m = int(n_inputs)
        if m < 1 or G.shape[1] % m:
            raise LearningInputError(f"G has {G.shape[1]} columns, not a multiple of n_inputs = {n_inputs}")
        n = G.shape[1] // m
        if G.shape[0] % n:
            raise LearningInputError(f"G has {G.shape[0]} rows, not a multiple of n = {n} samples")
        self.G, self.n, self.m = G, n, m
        self._H0, self._GtQe, Rm = _hessian_parts(G, Qe, S, R)
        A, lower, upper = constraint_data(n, m, lo, hi, rate)
        P = sparse.triu(sparse.csc_matrix(2.0 * (self._H0 + Rm)), format="csc")
        self._solver = osqp.OSQP()
        self._solver.setup(P, np.zeros(n * m), A, lower, upper, **{**DEFAULT_SETTINGS, **settings})
        self.last_info = None

    def update(self, u_k: object, e_k: object) -> np.ndarray:
        """u_{k+1}: u_k (n,) | (n, m), e_k (n,) | (n, p) aligned with G's rows; returns u_k's shape."""
        u, e, m, u_1d = lifted_record(u_k, e_k, self.G)
        if m != self.m:
            raise LearningInputError(f"u_k has {m} channels, the solver was built for n_inputs = {self.m}")
        self._solver.update(q=-2.0 * (self._H0 @ u + self._GtQe @ e))
        res = self._solver.solve(raise_error=False)
        self.last_info = res.info
        if res.info.status_val != osqp.SolverStatus.OSQP_SOLVED:
            raise LearningInputError(
                f"constrained ILC QP not solved: OSQP status '{res.info.status}' after {res.info.iter} "
                "iterations; check that the input and rate bounds admit a solution (e.g. time-varying bounds "
                "that jump by more than the rate bound allows)"
            )
        x = np.asarray(res.x, dtype=float)
        check_array_finite(x, "constrained ILC solution")
        return to_record(x, m, u_1d)
