"""The finite-horizon LQ tracking problem of :mod:`ilcframe.hand.lq`, discretised and solved as a QP (cvxpy).

An independent check of the DRE / g-equation solution (SPEC §2 eqs. 6–20): no Riccati equation, no costate.
On the grid t_k = t0 + k dt, k = 0..N, with zero-order-hold inputs u_k on [t_k, t_k+1):

    minimise   sum_{k<N} dt c_k [ (z_k - x_k)^T Q (z_k - x_k) + (u_k - ur_k)^T R (u_k - ur_k) ]
               + c_N (z_N - x_N)^T F (z_N - x_N),                         c_k = e^{2 alpha (t_k - tf)}
    subject to x_{k+1} = Ad x_k + Bd u_k,  x_0 given,                      Ad = e^{A dt}, Bd = int_0^dt e^{A s} ds B

The weights are e^{2 alpha t} divided by the constant e^{2 alpha tf} (same minimiser, numbers <= 1). The QP
solution converges to the continuous optimum at first order in dt (rectangle rule, ZOH), which the tests use.
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from scipy.linalg import expm

from ilcframe.hand.lq import LQWeights, brunovsky


@dataclass(frozen=True)
class QPTrajectory:
    """x (N+1, 2n) states at t (N+1,), u (N, n) held on [t_k, t_k+1), and the solver's status."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    status: str


def zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation (Ad, Bd) via one matrix exponential."""
    nx, nu = b.shape
    blk = np.zeros((nx + nu, nx + nu))
    blk[:nx, :nx] = a
    blk[:nx, nx:] = b
    e = expm(blk * dt)
    return e[:nx, :nx], e[:nx, nx:]


def _factor(mat: np.ndarray) -> np.ndarray:
    """L with L^T L = mat for a PSD matrix (eigendecomposition, so singular F is fine)."""
    w, v = np.linalg.eigh(mat)
    return (v * np.sqrt(np.clip(w, 0.0, None))).T


def solve_tracking_qp(
    weights: LQWeights,
    alpha: float,
    t: np.ndarray,
    z: np.ndarray,
    x0: np.ndarray,
    u_ref: np.ndarray | None = None,
    solver: str = "CLARABEL",
) -> QPTrajectory:
    """Solve the discretised problem on the uniform grid t (N+1,); z (N+1, 2n) desired states, x0 (2n,),
    u_ref (N, n) reference inputs (None: zero, as in SPEC eqs. 6–20)."""
    t = np.asarray(t, float)
    z = np.asarray(z, float)
    n_steps = t.size - 1
    nx = z.shape[1]
    n = nx // 2
    dt = float(t[1] - t[0])
    ad, bd = zoh(*brunovsky(n), dt)
    ur = np.zeros((n_steps, n)) if u_ref is None else np.asarray(u_ref, float)[:n_steps]
    c = np.exp(2.0 * alpha * (t - t[-1]))
    lq, lr, lf = _factor(weights.Q), _factor(weights.R), _factor(weights.F)
    x = cp.Variable((n_steps + 1, nx))
    u = cp.Variable((n_steps, n))
    sw = np.sqrt(dt * c[:-1])[:, None]
    cost = cp.sum_squares(cp.multiply(sw, (z[:-1] - x[:-1]) @ lq.T))
    cost += cp.sum_squares(cp.multiply(sw, (u - ur) @ lr.T))
    cost += c[-1] * cp.sum_squares(lf @ (z[-1] - x[-1]))
    cons = [x[0] == np.asarray(x0, float), x[1:] == x[:-1] @ ad.T + u @ bd.T]
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver=solver)
    if prob.status not in ("optimal", "optimal_inaccurate"):
        raise ArithmeticError(f"tracking QP not solved: status {prob.status} ({solver})")
    return QPTrajectory(t=t, x=np.asarray(x.value), u=np.asarray(u.value), status=str(prob.status))
