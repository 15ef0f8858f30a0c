"""GA tuning of the computed-torque PID of SPEC §2 (Table 3): the objective E (eq. 22) and the tuner.

E = sum_i int_t0^tf e_i(t)^2 dt over the joints of one finger.

Exact E under a perfect model (:func:`pid_error_exact`). With computed torque and the true M, N, each joint's
error obeys the linear ODE  s = (int e, e, edot),  s_dot = A_i s,  A_i = [[0, 1, 0], [0, 0, 1], [-KI, -KP, -KD]],
whatever the reference, so  int_0^T e_i^2 dt = s0^T W_i(T) s0  with the finite-horizon observability Gramian
W(T) = X - e^{A^T T} X e^{A T}, X the solution of A^T X + X A + c c^T = 0 (c = (0, 1, 0)), for Hurwitz A_i
(evaluated in modal form, sum_jk r_j r_k (e^{(l_j + l_k) T} - 1)/(l_j + l_k), unless the eigenvectors are
ill-conditioned).
Non-Hurwitz gains give E = inf. This is what the simulation gives when plant = model (a test checks it), and it
costs microseconds, so it serves as the GA's fitness where the plant is the model; otherwise the tuner takes a
simulation-based fitness (:func:`ilcframe.hand.compare.simulated_pid_error`).

Genome: [KP (n), KI (n), KD (n)], each gain in its own [lower, upper] box.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.linalg import expm, solve_continuous_lyapunov

from ilcframe.hand.ga import GAConfig, GAResult, minimise
from ilcframe.hand.pid import PIDGains


def _joint_gramian_error(kp: float, ki: float, kd: float, s0: np.ndarray, horizon: float) -> float:
    if ki > 0:
        a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-ki, -kp, -kd]])
        c = np.array([0.0, 1.0, 0.0])
        s = s0
    else:  # the integral state no longer feeds back; drop it (A would have a zero eigenvalue)
        a = np.array([[0.0, 1.0], [-kp, -kd]])
        c = np.array([1.0, 0.0])
        s = s0[1:]
    lam, vec = np.linalg.eig(a)
    if np.max(lam.real) >= 0:
        return np.inf
    if np.linalg.cond(vec) < 1e6:
        # modal form: e(t) = sum_k r_k e^{lam_k t}, int_0^T e^2 = sum_jk r_j r_k (e^{(lam_j+lam_k) T} - 1)/(lam_j+lam_k)
        r = (c @ vec) * np.linalg.solve(vec, s)
        lsum = lam[:, None] + lam[None, :]
        return float(np.real(np.sum(np.outer(r, r) * np.expm1(lsum * horizon) / lsum)))
    # (nearly) repeated eigenvalues: the Gramian route below is well conditioned
    x = solve_continuous_lyapunov(a.T, -np.outer(c, c))
    phi = expm(a * horizon)
    w = x - phi.T @ x @ phi
    return float(s @ w @ s)


def pid_error_exact(gains: PIDGains, e0: np.ndarray, ed0: np.ndarray | None = None, horizon: float = 20.0) -> float:
    """E (eq. 22) over [0, horizon] under a perfect model, for initial errors e0, ed0 (n,) and zero integrals."""
    e0 = np.asarray(e0, float)
    ed0 = np.zeros_like(e0) if ed0 is None else np.asarray(ed0, float)
    total = 0.0
    for i in range(e0.size):
        s0 = np.array([0.0, e0[i], ed0[i]])
        total += _joint_gramian_error(gains.kp[i], gains.ki[i], gains.kd[i], s0, horizon)
    return total


def gain_bounds(n: int, lower: tuple[float, float, float], upper: tuple[float, float, float]):
    """Box bounds (3n,) for [KP, KI, KD] from per-gain-type (kp, ki, kd) limits."""
    lo = np.repeat(np.asarray(lower, float), n)
    hi = np.repeat(np.asarray(upper, float), n)
    return lo, hi


def tune_pid(
    fitness: Callable[[PIDGains], float],
    n: int,
    cfg: GAConfig,
    lower: tuple[float, float, float] = (1.0, 0.0, 1.0),
    upper: tuple[float, float, float] = (1000.0, 1000.0, 1000.0),
    initial: np.ndarray | None = None,
) -> tuple[PIDGains, GAResult]:
    """GA-minimise ``fitness(gains)`` over diagonal PID gains of n joints; returns the best gains and the GA run."""
    lo, hi = gain_bounds(n, lower, upper)
    result = minimise(lambda x: fitness(PIDGains.from_vector(x)), lo, hi, cfg, initial=initial)
    return PIDGains.from_vector(result.best), result
