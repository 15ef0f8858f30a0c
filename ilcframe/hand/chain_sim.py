"""Integrating a planar chain (one finger of the hand, SPEC §2) under the torques of a control law.

Plant:      M_p(q) qdd + C_p(q, qd) + G_p(q) + b qd = tau          (b: viscous joint friction, unmodelled)
Law:        (tau, a_dot) = law(t, q, qd, a)                         (a: the law's own states, e.g. PID integrals)
Quadrature: E_dot = running_cost(t, q, qd)                          (optional, e.g. SPEC eq. 22's sum of e_i^2)

The plant's chain parameters may differ from the ones the controller was built with (masses, lengths, friction).

Integrator: scipy's ``solve_ivp``, by default the implicit BDF method (rtol 1e-5, atol 1e-7; any solve_ivp method
by configuration). The closed loops are stiff for explicit methods: the Table 3 PID gains put poles near
-240 1/s, so RK45 is stability-bound to steps of ~10 ms during the whole 20 s although the motion is slow,
while BDF takes a few hundred steps (measured: 3–8x fewer evaluations than RK45, and E within 1e-6 relative
of a DOP853 run at rtol 1e-10).
A fixed step would have to resolve the initial transient everywhere. The torque inputs are continuous in t
(linear interpolation of tabulated gains and feedforward), so no restarts are needed.
Results are read out at ``t_eval`` from the solver's dense output; E is integrated as a state, so it does not
depend on the output grid.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.integrate import solve_ivp

from ilcframe.errors import DivergenceError
from ilcframe.hand.planar_chain import PlanarChain


class TorqueLaw(Protocol):
    """A feedback law with ``n_aux`` internal states integrated alongside the plant."""

    n_aux: int

    def initial_aux(self) -> np.ndarray:
        """(n_aux,) internal states at t0."""
        ...

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray, aux: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(tau (n,), aux rate (n_aux,)) at one instant."""
        ...

    def torques(self, t: np.ndarray, q: np.ndarray, qd: np.ndarray, aux: np.ndarray) -> np.ndarray:
        """Batched torques (N, n) along a trajectory t (N,), q, qd (N, n), aux (N, n_aux)."""
        ...


@dataclass(frozen=True)
class ChainPlant:
    """The simulated finger: true chain dynamics plus viscous friction b (n,), N·m·s/rad."""

    chain: PlanarChain
    viscous: np.ndarray

    @classmethod
    def of(cls, chain: PlanarChain, viscous_friction: float | np.ndarray = 0.0) -> ChainPlant:
        return cls(chain, np.broadcast_to(np.asarray(viscous_friction, float), (chain.n,)).copy())

    def acceleration(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        mm, nn = self.chain.bias(q, qd)
        return np.linalg.solve(mm, tau - nn - self.viscous * qd)


@dataclass
class ChainTrajectory:
    """A simulated run: t (N,), q, qd (N, n), tau (N, n) (None if not recorded), aux (N, n_aux), cost (N,)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    aux: np.ndarray
    cost: np.ndarray
    tau: np.ndarray | None
    nfev: int

    @property
    def total_cost(self) -> float:
        """The running cost integrated over the whole run (its last sample)."""
        return float(self.cost[-1])


def simulate(
    plant: ChainPlant,
    law: TorqueLaw,
    q0: np.ndarray,
    qd0: np.ndarray,
    t_eval: np.ndarray,
    running_cost: Callable[[float, np.ndarray, np.ndarray], float] | None = None,
    record_torque: bool = True,
    method: str = "BDF",
    rtol: float = 1e-5,
    atol: float = 1e-7,
    blowup: float = 1e6,
    max_angle: float | None = None,
) -> ChainTrajectory:
    """Integrate the plant under ``law`` from (q0, qd0) over [t_eval[0], t_eval[-1]], sampled at t_eval (N,).

    Raises :class:`DivergenceError` if the integration fails, a state exceeds ``blowup`` (rad or rad/s) or a joint
    angle exceeds ``max_angle`` (rad; None: only ``blowup``).
    """
    n = plant.chain.n
    na = law.n_aux
    t_eval = np.asarray(t_eval, float)
    cost_fn = running_cost or (lambda _t, _q, _qd: 0.0)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        q, qd, aux = y[:n], y[n : 2 * n], y[2 * n : 2 * n + na]
        tau, aux_rate = law(t, q, qd, aux)
        out = np.empty_like(y)
        out[:n] = qd
        out[n : 2 * n] = plant.acceleration(q, qd, tau)
        out[2 * n : 2 * n + na] = aux_rate
        out[-1] = cost_fn(t, q, qd)
        return out

    def blew_up(_t: float, y: np.ndarray) -> float:
        margin = blowup - np.max(np.abs(y[: 2 * n]))
        return margin if max_angle is None else min(margin, max_angle - np.max(np.abs(y[:n])))

    blew_up.terminal = True  # type: ignore[attr-defined]
    y0 = np.concatenate([np.asarray(q0, float), np.asarray(qd0, float), law.initial_aux(), [0.0]])
    sol = solve_ivp(
        rhs, (t_eval[0], t_eval[-1]), y0, method=method, t_eval=t_eval, rtol=rtol, atol=atol, events=blew_up
    )
    if sol.status != 0 or sol.y.shape[1] != t_eval.size or not np.all(np.isfinite(sol.y)):
        raise DivergenceError(
            f"chain simulation stopped at t = {sol.t[-1] if sol.t.size else t_eval[0]:.3f} s "
            f"({sol.message}; states beyond {blowup:g}"
            + ("" if max_angle is None else f" or joint angles beyond {max_angle:g} rad")
            + " or not finite): lower the gains or check the plant"
        )
    y = sol.y.T
    q, qd, aux, cost = y[:, :n], y[:, n : 2 * n], y[:, 2 * n : 2 * n + na], y[:, -1]
    tau = law.torques(t_eval, q, qd, aux) if record_torque else None
    return ChainTrajectory(t=t_eval, q=q, qd=qd, aux=aux, cost=cost, tau=tau, nfev=int(sol.nfev))
