"""Steepest-descent (lifted gradient) ILC: u_{k+1} = u_k + beta_k G^T e_k.

Lifted plant G (n p, n m), rows aligned with the error (``_lifted_io``); e(u) = r - G u - (free response). The
cost E(u) = 1/2 ||e(u)||_2^2 has gradient dE/du = -G^T e, so the update steps down the gradient. On the model

    e_{k+1} = (I - beta G G^T) e_k,

whose eigenvalues are 1 - beta s_i^2 (s_i the singular values of G). Fixed step:

    0 < beta < 2 / s_max^2   =>   ||e_{k+1}||_2 <= ||e_k||_2   (monotone; ``max_fixed_step``)

and for beta > 2 / s_max^2 the component of e along the top left singular vector grows by |1 - beta s_max^2|
> 1 per trial: divergence. Optimal step (exact line search of E along g = G^T e_k):

    beta_k = ||G^T e_k||^2 / ||G G^T e_k||^2    ( = argmin_beta ||e_k - beta G g||^2 )

which decreases ||e|| every trial while g != 0 (``optimal_step``); it needs one extra product with G, which
on a rig means a model (the step is computed from G, not from an extra trial).
"""

from __future__ import annotations

import numpy as np

from ilcframe.learning._lifted_io import as_lifted_matrix, lifted_record, to_record
from ilcframe.learning._validate import LearningInputError


def cost_gradient(G: object, e: np.ndarray) -> np.ndarray:
    """dE/du = -G^T e (n m,) of E = 1/2 ||e||^2 at the lifted error e (n p,)."""
    return -as_lifted_matrix(G, "G").T @ np.asarray(e, dtype=float)


def max_fixed_step(G: object) -> float:
    """2 / s_max(G)^2: the supremum of fixed steps beta with monotone ||e_k||_2 on the model."""
    s = float(np.linalg.norm(as_lifted_matrix(G, "G"), 2))
    if s == 0:
        raise LearningInputError("G is zero: the plant does not respond to its input")
    return 2.0 / s**2


def optimal_step(G: object, e: np.ndarray) -> float:
    """beta_k = ||G^T e||^2 / ||G G^T e||^2 for the lifted error e (n p,); 0.0 when G^T e = 0 (a stationary point)."""
    G = as_lifted_matrix(G, "G")
    g = G.T @ np.asarray(e, dtype=float)
    Gg = G @ g
    den = float(Gg @ Gg)
    return 0.0 if den == 0 else float(g @ g) / den


def steepest_descent_step(u_k: object, e_k: object, G: object, beta: float | str = "optimal") -> np.ndarray:
    """u_{k+1} = u_k + beta G^T e_k: u_k (n,) | (n, m), e_k (n,) | (n, p) aligned with G; returns u_k's shape.

    ``beta``: a fixed step > 0 (monotone below ``max_fixed_step(G)``; not checked, so that divergence can be
    studied) or "optimal" (``optimal_step``).
    """
    G = as_lifted_matrix(G, "G")
    u, e, m, u_1d = lifted_record(u_k, e_k, G)
    if isinstance(beta, str):
        if beta != "optimal":
            raise LearningInputError(f"beta must be a positive number or 'optimal', got {beta!r}")
        step = optimal_step(G, e)
    else:
        step = float(beta)
        if not (np.isfinite(step) and step > 0):
            raise LearningInputError(f"step beta must be > 0, got {beta!r}")
    return to_record(u + step * (G.T @ e), m, u_1d)
