"""Euler–Maruyama simulation of the stochastic tendon-driven finger (SPEC §3), vectorised over trajectories.

For n_traj independent trajectories at once (arrays (n_traj, 13); no Python loop over samples)::

    x_{k+1} = phi(x_k, sat(u_k), dt) + [0_6 ; sigma sqrt(dt) xi_k],    xi_k ~ N(0, I_7) i.i.d.

phi is the noise-free semi-implicit step of :meth:`TendonFinger.step` (implicit joint damping: explicit Euler is
unstable at dt = 0.01 s because the DIP's velocity time constant I/b is ~1.5 ms). The Brownian increment enters
the tendon tensions only, as in dF = -(F - u)/tau dt + sigma dw. sat() clips commands to [u_min, u_max]: the
plant's tendons can only pull and have a maximal force, whatever a controller asks for.

``substeps`` > 1 integrates each control interval dt (zero-order hold on u) with that many steps of dt/substeps,
each with its own Brownian increment. The default 1 is the paper's discrete-time model at dt; the step is
first-order accurate, and docs/tendon_finger.md gives its measured deviation from the continuous-time model.

All noise of a run comes from the one ``np.random.Generator`` passed in (one per trial, seeded by the caller).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ilcframe.errors import DivergenceError
from ilcframe.tendon.model import NU, NX, TendonFinger

#: policy(t, x) -> u: t (scalar, s), x (n_traj, 13) -> u (n_traj, 7)
Policy = Callable[[float, np.ndarray], np.ndarray]


@dataclass
class SimResult:
    """t (N+1,) s; X (N+1, n_traj, 13) states; U (N, n_traj, 7) applied (saturated) commands."""

    t: np.ndarray
    X: np.ndarray
    U: np.ndarray


def check_dt(finger: TendonFinger, dt: float) -> None:
    """The activation update F' = F + dt (u - F)/tau is stable only for dt < 2 tau."""
    if not (0 < dt < 2 * finger.tau):
        raise ValueError(f"dt = {dt} s must lie in (0, 2 tau) = (0, {2 * finger.tau}) s for the activation dynamics")


def em_step(finger: TendonFinger, x: np.ndarray, u: np.ndarray, dt: float, xi: np.ndarray) -> np.ndarray:
    """One Euler–Maruyama step: x (n, 13), u (n, 7), xi (n, 7) standard normal -> x' (n, 13)."""
    u = np.clip(u, finger.u_min, finger.u_max)
    x_next = finger.step(x, u, dt)
    x_next[..., 6:] += finger.sigma * np.sqrt(dt) * xi
    return x_next


def simulate(
    finger: TendonFinger,
    x0: np.ndarray,
    policy: Policy,
    n_steps: int,
    dt: float,
    rng: np.random.Generator,
    substeps: int = 1,
) -> SimResult:
    """Simulate n_traj noisy trajectories from x0 ((13,) or (n_traj, 13)) under ``policy`` for n_steps steps.

    The policy is called once per control step dt. Raises DivergenceError if a state becomes non-finite
    (the message gives the step and time).
    """
    if substeps < 1:
        raise ValueError(f"substeps must be >= 1, got {substeps}")
    h = dt / substeps
    check_dt(finger, h)
    x = np.atleast_2d(np.asarray(x0, dtype=float)).copy()
    if x.shape[-1] != NX:
        raise ValueError(f"x0 must have 13 columns (theta, thetadot, F), got shape {x.shape}")
    n = x.shape[0]
    xi = rng.standard_normal((n_steps, substeps, n, NU))
    X = np.empty((n_steps + 1, n, NX))
    U = np.empty((n_steps, n, NU))
    X[0] = x
    t = np.arange(n_steps + 1) * dt
    for k in range(n_steps):
        u = np.clip(np.broadcast_to(policy(t[k], x), (n, NU)), finger.u_min, finger.u_max)
        for j in range(substeps):
            x = em_step(finger, x, u, h, xi[k, j])
        if not np.all(np.isfinite(x)):
            raise DivergenceError(f"tendon finger state became non-finite at step {k + 1} (t = {t[k + 1]:.3f} s)")
        U[k], X[k + 1] = u, x
    return SimResult(t=t, X=X, U=U)
