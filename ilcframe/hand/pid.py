"""PID on the joint angles with computed torque: the GA-tuned baseline of SPEC §2 (Table 3).

Exact form (e = q_d - q, diagonal gains, the controller's model M, N = C + G):

    v   = qdd_d(t) + K_P e + K_I a + K_D edot,      a_dot = e,  a(t0) = 0
    tau = M(q) v + N(q, qd) + u_ff(t)

With a perfect model the error of each joint obeys  e''' + K_D e'' + K_P e' + K_I e = 0  (independently of the
reference), which is why SPEC §2's ring and index fingers, with the same geometry and gains but different masses,
report the same E (docs/hand.md). ``include_reference_acceleration=False`` drops qdd_d from v.

Anti-windup (optional, ``integral_limit``): conditional integration, a_dot = 0 while |a_i| >= limit and e_i would
push it further. The paper reports none; the default (None) integrates freely.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.errors import ConfigError
from ilcframe.hand.planar_chain import PlanarChain
from ilcframe.hand.signal import UniformSignal


@dataclass(frozen=True)
class PIDGains:
    """Diagonal gains (n,) each: kp 1/s^2, ki 1/s^3, kd 1/s (they multiply joint errors into accelerations)."""

    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.kp)
        for name in ("kp", "ki", "kd"):
            v = np.asarray(getattr(self, name), float)
            if v.shape != (n,):
                raise ConfigError(f"controller.{name}", f"need {n} gains (one per joint), got {v.shape}")
            if np.any(v < 0):
                raise ConfigError(f"controller.{name}", f"gains must be >= 0, got {v.tolist()}")
            object.__setattr__(self, name, v)

    @classmethod
    def from_vector(cls, x: np.ndarray) -> PIDGains:
        """From [kp, ki, kd] stacked (3n,) (the GA's genome)."""
        kp, ki, kd = np.split(np.asarray(x, float), 3)
        return cls(kp, ki, kd)

    def vector(self) -> np.ndarray:
        return np.concatenate([self.kp, self.ki, self.kd])


class ComputedTorquePID:
    """The law of the module docstring; ``reference`` gives [q_d, qd_d, qdd_d] (3n,) at t."""

    def __init__(
        self,
        model: PlanarChain,
        gains: PIDGains,
        reference: UniformSignal,
        feedforward: UniformSignal | None = None,
        integral_limit: float | None = None,
        include_reference_acceleration: bool = True,
    ):
        self.model = model
        self.gains = gains
        self.reference = reference
        self.feedforward = feedforward
        self.integral_limit = integral_limit
        self.acc_scale = 1.0 if include_reference_acceleration else 0.0
        self.n_aux = model.n

    def initial_aux(self) -> np.ndarray:
        return np.zeros(self.n_aux)

    def _rate(self, e: np.ndarray, a: np.ndarray) -> np.ndarray:
        if self.integral_limit is None:
            return e
        saturated = (np.abs(a) >= self.integral_limit) & (np.sign(e) == np.sign(a))
        return np.where(saturated, 0.0, e)

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray, aux: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.n_aux
        r = self.reference(t)
        e = r[:n] - q
        ed = r[n : 2 * n] - qd
        g = self.gains
        v = self.acc_scale * r[2 * n :] + g.kp * e + g.ki * aux + g.kd * ed
        mm, nn = self.model.bias(q, qd)
        tau = mm @ v + nn
        if self.feedforward is not None:
            tau = tau + self.feedforward(t)
        return tau, self._rate(e, aux)

    def torques(self, t: np.ndarray, q: np.ndarray, qd: np.ndarray, aux: np.ndarray) -> np.ndarray:
        n = self.n_aux
        r = self.reference.sample(t)
        g = self.gains
        v = self.acc_scale * r[:, 2 * n :] + g.kp * (r[:, :n] - q) + g.ki * aux + g.kd * (r[:, n : 2 * n] - qd)
        tau = self.model.inverse_dynamics(q, qd, v)
        if self.feedforward is not None:
            tau = tau + self.feedforward.sample(t)
        return tau
