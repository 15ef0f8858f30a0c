"""Heuristic ILC by design: a learning filter from an approximate plant inverse, and a zero-phase Q-filter.

Lifted plant (``ilcframe.learning.lifted``) over n samples, time-first stacking, rows aligned with the error:
e = r - G u - (free response), G (n p, n m). The update, applied after the whole trial (non-causal in time):

    u_{k+1} = Q[ u_k + L e_k ],        L = alpha * G_reg^+,   G_reg^+ = (G^T G + lam I)^-1 G^T     (n m, n p)

- lam = 0 and G square: G_reg^+ = G^-1 (the exact lifted inverse; for the shifted model of a relative-degree-one
  plant G is lower triangular with C B on its diagonal, invertible when C B is).
- lam > 0: Tikhonov-regularised inverse. G L = alpha G (G^T G + lam I)^-1 G^T has eigenvalues
  alpha s_i^2 / (s_i^2 + lam) in [0, alpha) (s_i the singular values of G), so without Q the error obeys
  e_{k+1} = (I - G L) e_k with ||I - G L||_2 <= 1 for 0 < alpha <= 1: monotone, even for a non-minimum-phase
  plant whose exact lifted inverse grows like |zero|^n.
- Q: a time-domain operator on (n, m) records, e.g. ``qfilter.ZeroPhaseLowPass`` (forward-backward Butterworth,
  Q(e^jw) = |H(e^jw)|^2, no lag), or None (identity).

With the exact inverse and no Q: e_{k+1} = (1 - alpha) e_k, so e_k = (1 - alpha)^k e_0 and alpha = 1 removes
the error in one trial (on the model).

Transfer functions: H(z) = num(z) / den(z) in descending powers of z (scipy.signal's convention); its lifted
matrix comes from its Markov parameters (``lifted_from_tf``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import linalg, signal

from ilcframe.learning._lifted_io import as_lifted_matrix, lifted_record, to_record
from ilcframe.learning._validate import LearningInputError, as_signal
from ilcframe.learning.lifted import lifted_matrix

#: condition number above which the exact inverse (lam = 0) is refused
MAX_COND = 1e12


def lifted_from_tf(num: object, den: object, n_samples: int, relative_degree_shift: int = 0) -> np.ndarray:
    """Lifted G (n, n) of the SISO discrete H(z) = num(z)/den(z) (descending powers of z, deg num <= deg den)."""
    num_a = np.atleast_1d(np.asarray(num, dtype=float))
    den_a = np.atleast_1d(np.asarray(den, dtype=float))
    if num_a.ndim != 1 or den_a.ndim != 1 or den_a.size == 0 or den_a[0] == 0:
        raise LearningInputError(f"transfer function needs 1-D num, den with den[0] != 0, got {num!r}, {den!r}")
    if np.trim_zeros(num_a, "f").size > den_a.size:
        raise LearningInputError("transfer function is improper (deg num > deg den): not causal")
    A, B, C, D = signal.tf2ss(num_a, den_a)
    if A.size == 0:  # a static gain
        A, B, C = np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1))
    return lifted_matrix(A, B, C, D, n_samples, relative_degree_shift)


def check_invertible(G: np.ndarray) -> None:
    """Refuse a non-square, singular or ill-conditioned (cond >= MAX_COND) G for the exact inverse."""
    if G.shape[0] != G.shape[1]:
        raise LearningInputError(
            f"the exact inverse needs a square G, got {G.shape}; use lam > 0 (least-squares inverse)"
        )
    cond = np.linalg.cond(G)
    if not cond < MAX_COND:
        raise LearningInputError(
            f"G is singular or ill-conditioned (cond = {cond:.3g}); for a relative-degree-r plant use the "
            "shifted model (relative_degree_shift=r), for a non-minimum-phase plant use lam > 0"
        )


def regularized_inverse(G: object, lam: float = 0.0) -> np.ndarray:
    """G_reg^+ = (G^T G + lam I)^-1 G^T (n m, n p); lam = 0 needs G square and invertible (returns G^-1)."""
    G = as_lifted_matrix(G, "G")
    if not (np.isfinite(lam) and lam >= 0):
        raise LearningInputError(f"regularisation lam must be >= 0, got {lam!r}")
    if lam == 0:
        check_invertible(G)
        return linalg.solve(G, np.eye(G.shape[0]))
    H = G.T @ G + lam * np.eye(G.shape[1])
    return linalg.solve(H, G.T, assume_a="pos")


def design_learning_matrix(G: object, alpha: float, lam: float = 0.0) -> np.ndarray:
    """L = alpha * G_reg^+ (n m, n p), 0 < alpha (alpha <= 1 for monotone convergence on the model)."""
    if not (np.isfinite(alpha) and alpha > 0):
        raise LearningInputError(f"learning gain alpha must be > 0, got {alpha!r}")
    return alpha * regularized_inverse(G, lam)


def heuristic_update(
    u_k: object,
    e_k: object,
    G: object,
    L: object,
    q_filter: Callable[[np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """u_{k+1} = Q[u_k + L e_k]: u_k (n,) | (n, m), e_k (n,) | (n, p) aligned with G's rows; returns u_k's shape.

    G (n p, n m) is used only to check the shapes; L (n m, n p); ``q_filter`` maps an (n, m) record to one of the
    same shape along time (None: identity).
    """
    G = as_lifted_matrix(G, "G")
    L = as_lifted_matrix(L, "L")
    u, e, m, u_1d = lifted_record(u_k, e_k, G)
    if L.shape != (G.shape[1], G.shape[0]):
        raise LearningInputError(f"L must be {(G.shape[1], G.shape[0])} (the transpose shape of G), got {L.shape}")
    v = (u + L @ e).reshape(-1, m)
    if q_filter is not None:
        v, _ = as_signal(q_filter(v), "Q-filter output")
        if v.shape[0] * v.shape[1] != u.size:
            raise LearningInputError(f"the Q-filter changed the record's shape to {v.shape}")
    return to_record(v.reshape(-1), m, u_1d)
