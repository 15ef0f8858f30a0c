"""Box-constrained quadratic program by projected Newton (Bertsekas 1982; used by Tassa, Mansard & Todorov 2014).

    minimize_x  1/2 x^T H x + g^T x      subject to  lower <= x <= upper      (H symmetric)

Each iteration splits the variables into *clamped* ones (at a bound with the gradient pushing outwards) and *free*
ones, takes a Newton step on the free set, and backtracks along the projected path (Armijo). The result keeps the
Cholesky factor of H restricted to the free set at the solution: the iLQG backward pass builds its feedback gain
from it, with zero gain for clamped controls.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla


@dataclass
class BoxQPResult:
    """x (n,) the minimiser; free (n,) bool; chol_free: lower Cholesky factor of H[free][:, free] (or None)."""

    x: np.ndarray
    free: np.ndarray
    chol_free: np.ndarray | None
    status: str  # "converged", "all_clamped", "max_iter", "no_descent" or "not_pd"
    iterations: int

    @property
    def ok(self) -> bool:
        return self.status != "not_pd"


def _chol(H: np.ndarray) -> np.ndarray | None:
    try:
        return np.linalg.cholesky(H)
    except np.linalg.LinAlgError:
        return None


def _free_set(x: np.ndarray, grad: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    clamped = ((x <= lower) & (grad > 0)) | ((x >= upper) & (grad < 0))
    return ~clamped


def box_qp(
    H: np.ndarray,
    g: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    x0: np.ndarray | None = None,
    max_iter: int = 100,
    tol_grad: float = 1e-10,
    tol_rel: float = 1e-12,
    armijo: float = 0.1,
    backtrack: float = 0.6,
    min_step: float = 1e-20,
) -> BoxQPResult:
    """Solve the box QP. H (n, n) symmetric, g (n,), lower/upper (n,) with lower <= upper, x0 (n,) warm start."""
    H, g = np.asarray(H, dtype=float), np.asarray(g, dtype=float)
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    n = g.shape[0]
    if H.shape != (n, n) or lower.shape != (n,) or upper.shape != (n,):
        raise ValueError(f"box_qp: H {H.shape}, g {g.shape}, lower {lower.shape}, upper {upper.shape} disagree")
    if np.any(lower > upper):
        raise ValueError(f"box_qp: lower > upper at indices {np.flatnonzero(lower > upper).tolist()}")

    def value(z: np.ndarray) -> float:
        return float(0.5 * z @ H @ z + g @ z)

    x = np.clip(np.zeros(n) if x0 is None else np.asarray(x0, dtype=float), lower, upper)
    f = value(x)
    status, it = "max_iter", 0
    for it in range(1, max_iter + 1):
        grad = g + H @ x
        free = _free_set(x, grad, lower, upper)
        if not free.any():
            status = "all_clamped"
            break
        chol = _chol(H[np.ix_(free, free)])
        if chol is None:
            return BoxQPResult(x, free, None, "not_pd", it)
        if np.linalg.norm(grad[free]) < tol_grad:
            status = "converged"
            break
        search = np.zeros(n)
        search[free] = -sla.cho_solve((chol, True), grad[free])
        step, accepted = 1.0, False
        while step >= min_step:
            xc = np.clip(x + step * search, lower, upper)
            fc = value(xc)
            predicted = float(grad @ (x - xc))  # first-order decrease along the projected path
            if predicted > 0 and f - fc >= armijo * predicted:
                accepted = True
                break
            step *= backtrack
        if not accepted:
            status = "no_descent"
            break
        improvement = f - fc
        x, f = xc, fc
        if improvement < tol_rel * (abs(f) + 1e-300):
            status = "converged"
            break
    grad = g + H @ x
    free = _free_set(x, grad, lower, upper)
    chol = _chol(H[np.ix_(free, free)]) if free.any() else None
    if free.any() and chol is None:
        status = "not_pd"
    return BoxQPResult(x, free, chol, status, it)
