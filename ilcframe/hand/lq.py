"""Finite-time LQ tracking, original and exponentially weighted (alpha), with feedback linearisation (SPEC §2).

Brunovsky form of n joints (eq. 3):  x = [q; qd],  xdot = A x + B u,  A = [[0, I], [0, 0]],  B = [[0], [I]].
Tracking cost with alpha >= 0 (eqs. 7 and 13; alpha = 0 is the original problem):

    J = 1/2 e^{2 alpha tf} e(tf)^T F e(tf) + 1/2 int_t0^tf e^{2 alpha t} (e^T Q e + u^T R u) dt,   e = z - x.

With A_a = A + alpha I and S = B R^-1 B^T, the optimum is (eqs. 8–11 and 17–20)

    Pdot = -P A_a - A_a^T P + P S P - Q,                     P(tf) = F
    ghat_dot = -(A_a - S P)^T ghat - Q zhat,  zhat = e^{alpha t} z,  ghat(tf) = F zhat(tf)
    u = -R^-1 B^T P x + e^{-alpha t} R^-1 B^T ghat.

ghat grows like e^{alpha t} (e^200 at alpha = 10, tf = 20 s), so we never form it: the scaled costate
gt = e^{-alpha t} ghat obeys

    gt_dot = -(A + 2 alpha I - S P)^T gt - Q z,    gt(tf) = F z(tf),    u = -R^-1 B^T (P x - gt),

which involves no exponential at all (derivation: gt_dot = -alpha gt + e^{-alpha t} ghat_dot). P and gt are
integrated backward together from tf with scipy's ``solve_ivp`` and tabulated on the reference grid.

Reference input (optional, ``u_ref``): penalising u - u_r instead of u, i.e. (u - u_r)^T R (u - u_r) in J, gives

    gt_dot = -(A + 2 alpha I - S P)^T gt - Q z + P B u_r,     u = u_r - R^-1 B^T (P x - gt).

With u_r = qdd_d the reference is an exact trajectory of the Brunovsky system (zdot = A z + B u_r) and gt = P z
solves this equation exactly, so u = qdd_d + R^-1 B^T P (z - x): the LQ regulator of the tracking error. SPEC eqs.
6–20 are u_r = 0. The difference matters for alpha > 0: with u_r = 0 the e^{2 alpha t} weighting makes the optimum
look ahead (the slowest closed-loop poles of SPEC's weights lie just above -2 alpha, so gt's backward dynamics
grow) and it leaves a slowly decaying tracking offset early on (docs/hand.md).
Applied torque (eqs. 5, 12): tau = M(q) u + N(q, qd) with the controller's model M, N (+ a feedforward, for ILC).

Weights of SPEC §2: F = 0, R = I/30 and Q built from 2x2 blocks Q11 .. Q33 (:func:`spec_weights`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from ilcframe.errors import ConfigError
from ilcframe.hand.planar_chain import PlanarChain
from ilcframe.hand.signal import UniformSignal

_Q11 = np.array([[10.0, 2.0], [2.0, 10.0]])
_Q22 = np.array([[30.0, 0.0], [0.0, 30.0]])
_Q33 = np.array([[20.0, 1.0], [1.0, 20.0]])
_Q12 = np.array([[4.0, 4.0], [3.0, 6.0]])
_Q13 = np.array([[4.0, 4.0], [3.0, 6.0]])
_Q23 = np.array([[4.0, 3.0], [4.0, 6.0]])

#: how SPEC §2's Q (written in 2x2 blocks) is laid over the state: "stacked" applies it to x = [q; qd] as written
#: (the paper's x); "per_joint" reads block (i, j) as coupling joint i's (q_i, qd_i) with joint j's.
Q_LAYOUTS = ("stacked", "per_joint")


def brunovsky(n: int) -> tuple[np.ndarray, np.ndarray]:
    """A (2n, 2n), B (2n, n) of n double integrators, state [q; qd]."""
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    b = np.zeros((2 * n, n))
    b[n:] = np.eye(n)
    return a, b


def spec_q(n: int, layout: str = "stacked") -> np.ndarray:
    """SPEC §2's Q for a 2-joint (4x4) or 3-joint (6x6) finger, in the [q; qd] state order."""
    blk = {
        2: [[_Q11, _Q12], [_Q12.T, _Q22]],
        3: [[_Q11, _Q12, _Q13], [_Q12.T, _Q22, _Q23], [_Q13.T, _Q23.T, _Q33]],
    }
    if n not in blk:
        raise ConfigError("controller.Q", f"SPEC §2 gives Q only for 2 or 3 joints, not {n}")
    if layout not in Q_LAYOUTS:
        raise ConfigError("controller.q_layout", f"unknown {layout!r}", ", ".join(Q_LAYOUTS))
    q = np.block(blk[n])
    if layout == "per_joint":
        perm = np.ravel(np.column_stack([np.arange(n), n + np.arange(n)]))  # interleaved index -> stacked index
        out = np.empty_like(q)
        out[np.ix_(perm, perm)] = q
        q = out
    return q


@dataclass(frozen=True)
class LQWeights:
    """Q (2n, 2n) PSD, R (n, n) PD, F (2n, 2n) PSD."""

    Q: np.ndarray
    R: np.ndarray
    F: np.ndarray

    def __post_init__(self) -> None:
        for name, mat, strict in (("Q", self.Q, False), ("R", self.R, True), ("F", self.F, False)):
            if not np.allclose(mat, mat.T, atol=1e-12):
                raise ConfigError(f"controller.{name}", "must be symmetric")
            lo = np.linalg.eigvalsh(mat).min()
            if lo <= 0 if strict else lo < -1e-12:
                raise ConfigError(f"controller.{name}", f"must be positive {'' if strict else 'semi'}definite")


def spec_weights(n: int, r_scale: float = 1.0 / 30.0, layout: str = "stacked") -> LQWeights:
    """F = 0, R = r_scale I, Q of SPEC §2."""
    return LQWeights(Q=spec_q(n, layout), R=r_scale * np.eye(n), F=np.zeros((2 * n, 2 * n)))


@dataclass(frozen=True)
class LQSolution:
    """The tabulated solution on t (N,): P (N, 2n, 2n), gt (N, 2n) the scaled costate, and the control law
    u = -K x + k with K = R^-1 B^T P (N, n, 2n), k = R^-1 B^T gt + u_r (N, n)."""

    t: np.ndarray
    P: np.ndarray
    g: np.ndarray
    K: np.ndarray
    k: np.ndarray
    alpha: float
    nfev: int

    def control(self, x: np.ndarray) -> np.ndarray:
        """u (N, n) for states x (N, 2n) on the grid t."""
        return -np.einsum("tij,tj->ti", self.K, x) + self.k


def solve_tracking(
    weights: LQWeights,
    alpha: float,
    t: np.ndarray,
    z: np.ndarray,
    u_ref: np.ndarray | None = None,
    method: str = "LSODA",
    rtol: float = 1e-7,
    atol: float = 1e-9,
) -> LQSolution:
    """Backward integration of the DRE and the scaled g-equation (module docstring) on the uniform grid t (N,).

    z (N, 2n): the desired state [q_d; qd_d] on t; u_ref (N, n): optional reference input u_r (None: 0, as in
    SPEC eqs. 6–20). Returns the tables of :class:`LQSolution` (its k includes u_r).
    ``method`` is the ``solve_ivp`` method: LSODA switches to BDF where the backward DRE is stiff (its
    linearisation has rates of about twice the closed-loop poles, up to ~85 1/s at alpha = 10).
    """
    if alpha < 0:
        raise ConfigError("controller.alpha", f"must be >= 0, got {alpha}")
    t = np.asarray(t, float)
    z = np.asarray(z, float)
    nx = z.shape[1]
    n = nx // 2
    a, b = brunovsky(n)
    q, r, f = weights.Q, weights.R, weights.F
    rinv_bt = np.linalg.solve(r, b.T)
    s = b @ rinv_bt
    a_p = a + alpha * np.eye(nx)  # A + alpha I (DRE)
    a_g = a + 2 * alpha * np.eye(nx)  # A + 2 alpha I (scaled g-equation)
    ur = np.zeros((t.size, n)) if u_ref is None else np.asarray(u_ref, float)
    zs = UniformSignal(t[0], t[1] - t[0], np.concatenate([z, ur], axis=1))

    def rhs(tt: float, y: np.ndarray) -> np.ndarray:
        p = y[: nx * nx].reshape(nx, nx)
        g = y[nx * nx :]
        pa = p @ a_p
        dp = -pa - pa.T + p @ s @ p - q
        zu = zs(tt)
        dg = -(a_g - s @ p).T @ g - q @ zu[:nx] + p @ (b @ zu[nx:])
        return np.concatenate([dp.ravel(), dg])

    y_tf = np.concatenate([f.ravel(), f @ z[-1]])
    sol = solve_ivp(rhs, (t[-1], t[0]), y_tf, method=method, t_eval=t[::-1], rtol=rtol, atol=atol)
    if sol.status != 0 or not np.all(np.isfinite(sol.y)):
        raise ArithmeticError(f"DRE/g backward integration failed: {sol.message}")
    y = sol.y.T[::-1]
    p = y[:, : nx * nx].reshape(-1, nx, nx)
    p = 0.5 * (p + p.transpose(0, 2, 1))
    g = y[:, nx * nx :]
    return LQSolution(t=t, P=p, g=g, K=rinv_bt @ p, k=g @ rinv_bt.T + ur, alpha=float(alpha), nfev=int(sol.nfev))


class LQTrackingLaw:
    """tau = M(q) (-K(t) x + k(t)) + N(q, qd) + u_ff(t): feedback-linearised LQ tracking (SPEC eqs. 5, 12, 20)."""

    n_aux = 0

    def __init__(self, model: PlanarChain, solution: LQSolution, feedforward: UniformSignal | None = None):
        self.model = model
        self.solution = solution
        dt = solution.t[1] - solution.t[0]
        self._K = UniformSignal(solution.t[0], dt, solution.K)
        self._k = UniformSignal(solution.t[0], dt, solution.k)
        # [-K | k] in one table: u = [-K | k](t) @ [x; 1] costs one interpolation per call
        self._Kk = UniformSignal(solution.t[0], dt, np.concatenate([-solution.K, solution.k[:, :, None]], axis=2))
        self._x1 = np.ones(2 * model.n + 1)
        self.feedforward = feedforward

    def initial_aux(self) -> np.ndarray:
        return np.zeros(0)

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray, aux: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.model.n
        x1 = self._x1
        x1[:n] = q
        x1[n : 2 * n] = qd
        u = self._Kk(t) @ x1
        mm, nn = self.model.bias(q, qd)
        tau = mm @ u + nn
        if self.feedforward is not None:
            tau = tau + self.feedforward(t)
        return tau, aux

    def torques(self, t: np.ndarray, q: np.ndarray, qd: np.ndarray, aux: np.ndarray) -> np.ndarray:
        x = np.concatenate([q, qd], axis=1)
        u = self._k.sample(t) - np.einsum("tij,tj->ti", self._K.sample(t), x)
        tau = self.model.inverse_dynamics(q, qd, u)
        if self.feedforward is not None:
            tau = tau + self.feedforward.sample(t)
        return tau
