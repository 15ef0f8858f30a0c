"""Norm-optimal ILC on a lifted plant (beyond the papers; Amann, Owens & Rogers' formulation).

Lifted plant e = r - G u - (free response), G (N p x N m) from ``ilcframe.learning.lifted``. After trial k the
next input minimises, with the model predicting e_{k+1} = e_k - G (u_{k+1} - u_k),

    J(u_{k+1}) = ||e_{k+1}||_Qe^2 + ||u_{k+1} - u_k||_S^2 + ||u_{k+1}||_R^2        (||v||_W^2 = v^T W v)

Setting the gradient to zero gives, with H = G^T Qe G + S + R (positive definite),

    u_{k+1} = u_k + H^-1 ( G^T Qe e_k - R u_k )          (R = 0: u_{k+1} = u_k + (G^T Qe G + S)^-1 G^T Qe e_k)

With R = 0 the error falls monotonically in the Qe-norm on the model: ||e_{k+1}||_Qe <= ||e_k||_Qe (compare J
at u_{k+1} with J at u_k); with R > 0 the iteration trades the error for input size and converges to a nonzero
error. The learning matrix L = H^-1 G^T Qe (``NormOptimalILC.learning_matrix``) feeds
``convergence.analyze_convergence``.

Weights Qe, S, R: a scalar (w I), a diagonal vector or a full symmetric matrix on the lifted vectors; Qe and R
positive semidefinite, H positive definite (S positive definite suffices). H is Cholesky-factored once.

Trial records and the shift (``shift`` s): with G the s-shifted model of N - s samples (u(0..N-s-1) ->
e(s..N-1)), ``update`` takes whole records u_k (N, m), e_k (N, p), updates u(0..N-s-1) from e(s..N-1) and
gives the last s inputs (which reach no recorded error) the increment of the last updated sample, so the
feedforward stays continuous at its end. With s = 0, G covers the N samples directly.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

from ilcframe.learning._validate import LearningInputError, as_signal, restore, weight_matrix


class NormOptimalILC:
    """The norm-optimal update, factorisation cached. G: (n_e p, n_e m) lifted plant, n_e = N - shift."""

    def __init__(self, G: np.ndarray, Qe: object, S: object, R: object | None = None, shift: int = 0):
        G = np.asarray(G, dtype=float)
        if G.ndim != 2 or G.size == 0:
            raise LearningInputError(f"G must be a nonempty lifted matrix (N p, N m), got shape {G.shape}")
        if shift < 0:
            raise LearningInputError(f"shift must be >= 0, got {shift}")
        self.G = G
        self.shift = int(shift)
        n_y, n_u = G.shape
        self.Qe = weight_matrix(Qe, n_y, "Qe")
        self.S = weight_matrix(S, n_u, "S")
        self.R = None if R is None else weight_matrix(R, n_u, "R")
        H = G.T @ self.Qe @ G + self.S + (0.0 if self.R is None else self.R)
        try:
            self._factor = linalg.cho_factor(H, lower=True)
        except linalg.LinAlgError as exc:
            raise LearningInputError(
                "norm-optimal ILC: G^T Qe G + S + R is not positive definite; make S positive definite"
            ) from exc
        self._gtq = G.T @ self.Qe

    @property
    def learning_matrix(self) -> np.ndarray:
        """L = H^-1 G^T Qe (n_u, n_y): the update is u_{k+1} = u_k + L e_k - H^-1 R u_k."""
        return linalg.cho_solve(self._factor, self._gtq)

    def increment(self, u_lifted: np.ndarray, e_lifted: np.ndarray) -> np.ndarray:
        """Delta u = H^-1 (G^T Qe e - R u) on lifted vectors u (n_u,), e (n_y,)."""
        rhs = self._gtq @ e_lifted
        if self.R is not None:
            rhs = rhs - self.R @ u_lifted
        return linalg.cho_solve(self._factor, rhs)

    def update(self, u_k: np.ndarray, e_k: np.ndarray) -> np.ndarray:
        """u_{k+1} from trial k's record: u_k (N,) or (N, m), e_k (N,) or (N, p); returns the shape of u_k."""
        u, u_1d = as_signal(u_k, "u_k")
        e, _ = as_signal(e_k, "e_k")
        n, m = u.shape
        p = e.shape[1]
        s = self.shift
        n_eff = n - s
        if e.shape[0] != n:
            raise LearningInputError(f"u_k has {n} samples but e_k has {e.shape[0]}; they must match")
        if n_eff < 1 or self.G.shape != (n_eff * p, n_eff * m):
            raise LearningInputError(
                f"G is {self.G.shape}, but a record of N = {n} samples with {m} inputs, {p} outputs and "
                f"shift {s} needs G of shape {(n_eff * p, n_eff * m)} (lifted_matrix(..., N - shift, shift))"
            )
        du = self.increment(u[:n_eff].reshape(-1), e[s:].reshape(-1)).reshape(n_eff, m)
        u_next = u.copy()
        u_next[:n_eff] += du
        u_next[n_eff:] += du[-1]
        return restore(u_next, u_1d)


def norm_optimal_step(
    u_k: np.ndarray,
    e_k: np.ndarray,
    G: np.ndarray,
    Qe: object,
    S: object,
    R: object | None = None,
    shift: int = 0,
) -> np.ndarray:
    """One norm-optimal update (see :class:`NormOptimalILC`, which caches the factor across trials)."""
    return NormOptimalILC(G, Qe, S, R=R, shift=shift).update(u_k, e_k)
