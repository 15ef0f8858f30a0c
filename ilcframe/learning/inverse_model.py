"""Inverse-model ILC on a lifted model G_hat (n p, n m), rows aligned with the error (``_lifted_io``).

    u_{k+1} = u_k + gamma * G_hat^+ e_k,     G_hat^+ = (G_hat^T G_hat + lam I)^-1 G_hat^T   (lam = 0: G_hat^-1)

On the true plant G (not G_hat) the error obeys e_{k+1} = (I - gamma M) e_k with M = G G_hat^+ (n p, n p).

- Exact model, lam = 0: M = I, e_{k+1} = (1 - gamma) e_k (monotone for 0 < gamma < 2, one trial at gamma = 1).
- Gain error G = (1 + delta) G_hat: M = (1 + delta) I, e_{k+1} = (1 - gamma (1 + delta)) e_k, monotone iff
  0 < gamma < 2 / (1 + delta); a model gain that may be 20 % off (|delta| <= 0.2) needs gamma < 2 / 1.2 = 5/3.
- General model error: ||(I - gamma M) x||^2 = |x|^2 - 2 gamma x^T M x + gamma^2 |M x|^2
  <= (1 - 2 gamma mu + gamma^2 s^2) |x|^2 with mu = lambda_min((M + M^T)/2), s = sigma_max(M). Hence the
  sufficient condition for monotone decrease of ||e_k||_2 (``monotone_gamma_bound``):

      mu > 0   and   0 < gamma < 2 mu / s^2.

  For the pure gain error it is exact (2 (1+delta) / (1+delta)^2 = 2 / (1+delta)). mu <= 0 (a model error
  that flips the sign of the plant in some direction) leaves no gamma > 0 with guaranteed monotone decrease.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

from ilcframe.learning._lifted_io import as_lifted_matrix, lifted_record, to_record
from ilcframe.learning._validate import LearningInputError
from ilcframe.learning.design import check_invertible, regularized_inverse


class InverseModelILC:
    """u_{k+1} = u_k + gamma G_hat^+ e_k with the model's factorisation cached (LU for lam = 0, else Cholesky)."""

    def __init__(self, G_hat: object, gamma: float, lam: float = 0.0):
        G_hat = as_lifted_matrix(G_hat, "G_hat")
        if not (np.isfinite(gamma) and gamma > 0):
            raise LearningInputError(f"learning gain gamma must be > 0, got {gamma!r}")
        if not (np.isfinite(lam) and lam >= 0):
            raise LearningInputError(f"regularisation lam must be >= 0, got {lam!r}")
        self.G_hat, self.gamma, self.lam = G_hat, float(gamma), float(lam)
        if lam == 0:
            check_invertible(G_hat)
            self._lu = linalg.lu_factor(G_hat)
        else:
            self._cho = linalg.cho_factor(G_hat.T @ G_hat + lam * np.eye(G_hat.shape[1]))

    def apply_inverse(self, e: np.ndarray) -> np.ndarray:
        """G_hat^+ e on a lifted vector e (n p,) -> (n m,)."""
        if self.lam == 0:
            return linalg.lu_solve(self._lu, e)
        return linalg.cho_solve(self._cho, self.G_hat.T @ e)

    def update(self, u_k: object, e_k: object) -> np.ndarray:
        """u_{k+1}: u_k (n,) | (n, m), e_k (n,) | (n, p) aligned with G_hat's rows; returns u_k's shape."""
        u, e, m, u_1d = lifted_record(u_k, e_k, self.G_hat)
        return to_record(u + self.gamma * self.apply_inverse(e), m, u_1d)


def inverse_model_step(u_k: object, e_k: object, G_hat: object, gamma: float, lam: float = 0.0) -> np.ndarray:
    """One update (see :class:`InverseModelILC`, which keeps the factorisation across trials)."""
    return InverseModelILC(G_hat, gamma, lam).update(u_k, e_k)


def error_iteration_matrix(G: object, G_hat: object, gamma: float, lam: float = 0.0) -> np.ndarray:
    """I - gamma G G_hat^+ (n p, n p): e_{k+1} = (this) e_k on the true plant G."""
    G = as_lifted_matrix(G, "G")
    M = G @ regularized_inverse(G_hat, lam)
    return np.eye(M.shape[0]) - gamma * M


def monotone_gamma_bound(G: object, G_hat: object, lam: float = 0.0) -> float:
    """2 mu / s^2 (module docstring): every 0 < gamma below it gives ||e_{k+1}||_2 < ||e_k||_2 on G.

    Returns 0.0 when mu <= 0 (no guarantee for any gamma).
    """
    G = as_lifted_matrix(G, "G")
    M = G @ regularized_inverse(G_hat, lam)
    if M.shape[0] != M.shape[1]:
        raise LearningInputError(f"G G_hat^+ must be square, got {M.shape}")
    mu = float(np.linalg.eigvalsh(0.5 * (M + M.T)).min())
    if mu <= 0:
        return 0.0
    return 2.0 * mu / float(np.linalg.norm(M, 2)) ** 2
