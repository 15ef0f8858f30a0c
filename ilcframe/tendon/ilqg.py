"""Iterative LQG (Todorov & Li 2005) with box-constrained controls (Tassa, Mansard & Todorov 2014). SPEC §3.

Problem: minimise E[ phi(x_N) + sum_k l(x_k, u_k) ] over u_k in [u_min, u_max] for x_{k+1} = step(x_k, u_k) + w_k.
The tap's noise is additive (it enters the tendon tensions, independent of x and u), so it adds the constant
1/2 sum_k tr(V_xx,k+1 Sigma_w) to the expected cost and leaves the locally optimal controller unchanged: the
iteration below is the deterministic one, and the result is a nominal trajectory plus time-varying feedback.

Each iteration, around the nominal (X, U) with Jacobians A_k, B_k:

backward pass (k = N-1 .. 0; V_x, V_xx from phi at k = N), with Levenberg–Marquardt regularisation mu on V_xx::

    Q_x  = l_x + A^T V_x           Q_u  = l_u + B^T V_x          Q_xx = l_xx + A^T V_xx A
    Q_uu = l_uu + B^T (V_xx + mu I) B                            Q_ux = B^T (V_xx + mu I) A
    kff  = argmin_{u_min - u_k <= du <= u_max - u_k}  1/2 du^T Q_uu du + Q_u^T du     (box QP, projected Newton)
    K    = -Q_uu,ff^-1 Q_ux,f  on the free controls, 0 on the clamped ones
    V_x  = Q_x + K^T Q_uu kff + K^T Q_u + Q_ux^T kff
    V_xx = Q_xx + K^T Q_uu K + K^T Q_ux + Q_ux^T K

(a failed factorisation raises mu and restarts), forward pass with line search over alpha::

    u_k = clip(U_k + alpha kff_k + K_k (x_k - X_k)),   x_{k+1} = step(x_k, u_k)

accepting the largest alpha whose actual cost reduction is at least ``accept_ratio`` times the predicted
alpha dV_1 + alpha^2 dV_2. All alphas are rolled out at once as one batch.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import scipy.linalg as sla

from ilcframe.errors import IlcError
from ilcframe.tendon.box_qp import box_qp
from ilcframe.tendon.cost import QuadraticCost

log = logging.getLogger(__name__)


class DiscreteDynamics(Protocol):
    nx: int
    nu: int
    u_min: np.ndarray
    u_max: np.ndarray

    def step(self, x: Any, u: Any) -> Any: ...

    def jacobians(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


class IlqgError(IlcError):
    """iLQG could not make progress (regularisation exceeded its maximum)."""


@dataclass(frozen=True)
class IlqgSettings:
    max_iter: int = 200
    #: stop when the relative cost decrease of an accepted step falls below this
    tol_rel: float = 1e-7
    #: accept a step when actual/predicted cost reduction exceeds this (Armijo ratio)
    accept_ratio: float = 0.1
    #: line-search steps, largest first
    alphas: tuple[float, ...] = tuple(10.0 ** np.linspace(0, -3, 11))
    mu_init: float = 1.0
    mu_min: float = 1e-6
    mu_max: float = 1e12
    mu_factor: float = 1.6


@dataclass
class IlqgSolution:
    """X (N+1, nx), U (N, nu) nominal; K (N, nu, nx) feedback; kff (N, nu) last feed-forward step; cost trace."""

    X: np.ndarray
    U: np.ndarray
    K: np.ndarray
    kff: np.ndarray
    cost: float
    iterations: int
    converged: bool
    costs: list[float] = field(default_factory=list)

    def command(self, k: int, x: np.ndarray, u_min: np.ndarray, u_max: np.ndarray) -> np.ndarray:
        """The feedback law u = clip(U_k + K_k (x - X_k)): x (n, nx) -> (n, nu)."""
        return np.clip(self.U[k] + (x - self.X[k]) @ self.K[k].T, u_min, u_max)


def rollout(dyn: DiscreteDynamics, x0: np.ndarray, U: np.ndarray) -> np.ndarray:
    """Open-loop states X (N+1, ..., nx) from x0 (..., nx) under U (N, ..., nu)."""
    X = np.empty((U.shape[0] + 1, *np.broadcast_shapes(np.shape(x0), (*U.shape[1:-1], dyn.nx))))
    X[0] = x0
    for k in range(U.shape[0]):
        X[k + 1] = dyn.step(X[k], U[k])
    return X


def backward_pass(
    dyn: DiscreteDynamics, cost: QuadraticCost, X: np.ndarray, U: np.ndarray, mu: float, kff0: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(kff (N, nu), K (N, nu, nx), dV (2,)) or None when a Q_uu factorisation fails at this mu."""
    N, nx, nu = U.shape[0], dyn.nx, dyn.nu
    A, B = dyn.jacobians(X[:-1], U)
    lx, lu, lxx, luu = cost.running_grads(X[:-1], U)
    Vx, Vxx = cost.terminal_grads(X[-1])
    kff, K, dV = np.zeros((N, nu)), np.zeros((N, nu, nx)), np.zeros(2)
    reg = mu * np.eye(nx)
    for k in range(N - 1, -1, -1):
        Ak, Bk = A[k], B[k]
        Qx = lx[k] + Ak.T @ Vx
        Qu = lu[k] + Bk.T @ Vx
        VA = Vxx @ Ak
        Qxx = lxx + Ak.T @ VA
        Qux = Bk.T @ VA
        Quu = luu + Bk.T @ Vxx @ Bk
        Vreg = Vxx + reg
        Quu_r = luu + Bk.T @ Vreg @ Bk
        Qux_r = Bk.T @ Vreg @ Ak
        qp = box_qp(0.5 * (Quu_r + Quu_r.T), Qu, dyn.u_min - U[k], dyn.u_max - U[k], x0=kff0[k])
        if not qp.ok:
            return None
        kk = qp.x
        Kk = np.zeros((nu, nx))
        if qp.chol_free is not None:
            Kk[qp.free] = -sla.cho_solve((qp.chol_free, True), Qux_r[qp.free])
        dV += (kk @ Qu, 0.5 * kk @ Quu @ kk)
        Vx = Qx + Kk.T @ (Quu @ kk) + Kk.T @ Qu + Qux.T @ kk
        Vxx = Qxx + Kk.T @ Quu @ Kk + Kk.T @ Qux + Qux.T @ Kk
        Vxx = 0.5 * (Vxx + Vxx.T)
        kff[k], K[k] = kk, Kk
    return kff, K, dV


def _forward_lines(
    dyn: DiscreteDynamics,
    cost: QuadraticCost,
    X: np.ndarray,
    U: np.ndarray,
    kff: np.ndarray,
    K: np.ndarray,
    alphas: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed-loop rollouts for every alpha at once: (Xa (N+1, n_a, nx), Ua (N, n_a, nu), J (n_a,))."""
    N, na = U.shape[0], alphas.shape[0]
    Xa = np.empty((N + 1, na, dyn.nx))
    Ua = np.empty((N, na, dyn.nu))
    Xa[0] = X[0]
    with np.errstate(over="ignore", invalid="ignore"):  # a too-long step may diverge: it gets J = inf
        for k in range(N):
            u = U[k] + alphas[:, None] * kff[k] + (Xa[k] - X[k]) @ K[k].T
            Ua[k] = np.clip(u, dyn.u_min, dyn.u_max)
            Xa[k + 1] = dyn.step(Xa[k], Ua[k])
        J = cost.total(Xa, Ua)
    J = np.where(np.all(np.isfinite(Xa), axis=(0, 2)), J, np.inf)
    return Xa, Ua, J


def ilqg(
    dyn: DiscreteDynamics,
    cost: QuadraticCost,
    x0: np.ndarray,
    U0: np.ndarray,
    settings: IlqgSettings | None = None,
) -> IlqgSolution:
    """Optimise the control sequence from x0 (nx,), starting at U0 (N, nu) (clipped into the bounds)."""
    s = settings or IlqgSettings()
    U = np.clip(np.asarray(U0, dtype=float), dyn.u_min, dyn.u_max)
    X = rollout(dyn, np.asarray(x0, dtype=float), U)
    J = float(cost.total(X, U))
    alphas = np.asarray(s.alphas, dtype=float)
    mu, dmu = s.mu_init, 1.0
    kff = np.zeros_like(U)
    K = np.zeros((U.shape[0], dyn.nu, dyn.nx))
    costs, converged, it = [J], False, 0
    for it in range(1, s.max_iter + 1):
        back = backward_pass(dyn, cost, X, U, mu, kff)
        while back is None:
            dmu = max(dmu * s.mu_factor, s.mu_factor)
            mu = max(mu * dmu, s.mu_min)
            if mu > s.mu_max:
                raise IlqgError(f"iLQG: regularisation mu exceeded {s.mu_max:g} at iteration {it}; check the cost")
            back = backward_pass(dyn, cost, X, U, mu, kff)
        kff, K, dV = back
        Xa, Ua, Ja = _forward_lines(dyn, cost, X, U, kff, K, alphas)
        predicted = -(alphas * dV[0] + alphas**2 * dV[1])
        ratio = np.where(predicted > 0, (J - Ja) / np.where(predicted > 0, predicted, 1.0), -np.inf)
        good = np.flatnonzero((ratio > s.accept_ratio) & (Ja < J))
        if good.size:
            i = good[0]
            rel = (J - Ja[i]) / max(abs(J), 1e-300)
            X, U, J = Xa[:, i].copy(), Ua[:, i].copy(), float(Ja[i])
            costs.append(J)
            dmu = min(dmu / s.mu_factor, 1.0 / s.mu_factor)
            mu = mu * dmu if mu * dmu > s.mu_min else 0.0
            if rel < s.tol_rel:
                converged = True
                break
        else:
            if predicted.max() <= 1e-12 * max(abs(J), 1.0):
                converged = True  # no predicted improvement: at a (constrained) local minimum
                break
            dmu = max(dmu * s.mu_factor, s.mu_factor)
            mu = max(mu * dmu, s.mu_min)
            if mu > s.mu_max:
                log.warning("iLQG stopped: line search failed with mu = %g at iteration %d", mu, it)
                break
    # Feedback gains consistent with the final nominal trajectory.
    back = backward_pass(dyn, cost, X, U, max(mu, s.mu_min), kff)
    if back is not None:
        kff, K, _ = back
    log.info("iLQG: cost %.6g after %d iterations (converged=%s)", J, it, converged)
    return IlqgSolution(X=X, U=U, K=K, kff=kff, cost=J, iterations=it, converged=converged, costs=costs)
