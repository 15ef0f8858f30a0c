"""The quadratic cost of the tendon-finger tap (SPEC §3 eqs. 10–11), discretised with step dt.

    J = (x_N - eta)^T Q_T (x_N - eta) + sum_{k<N} dt [ (x_k - eta)^T Q (x_k - eta) + 1/2 u_k^T R u_k ]

Q, Q_T and R are diagonal (the paper gives diagonals only); eta is the target state (theta_T, 0, 0). The same object
gives the cost of many trajectories at once (leading axes broadcast) and the derivatives iLQG needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class QuadraticCost:
    """q (nx,) diag Q; q_terminal (nx,) diag Q_T; r (nu,) diag R; target (nx,) eta; dt, s (finger: 13, 7)."""

    q: np.ndarray
    q_terminal: np.ndarray
    r: np.ndarray
    target: np.ndarray
    dt: float

    def __post_init__(self) -> None:
        nx, nu = np.shape(self.q)[0], np.shape(self.r)[0]
        for name, n in (("q", nx), ("q_terminal", nx), ("r", nu), ("target", nx)):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (n,):
                raise ValueError(f"QuadraticCost.{name} must have shape ({n},), got {a.shape}")
            object.__setattr__(self, name, a)
        if np.any(self.q < 0) or np.any(self.q_terminal < 0) or np.any(self.r <= 0):
            raise ValueError("QuadraticCost needs Q, Q_T >= 0 and R > 0 (diagonals)")

    def running(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """dt [ (x-eta)^T Q (x-eta) + 1/2 u^T R u ]: x (..., 13), u (..., 7) -> (...)."""
        e = x - self.target
        return self.dt * ((e * e) @ self.q + 0.5 * (u * u) @ self.r)

    def terminal(self, x: np.ndarray) -> np.ndarray:
        """(x-eta)^T Q_T (x-eta): (..., 13) -> (...)."""
        e = x - self.target
        return (e * e) @ self.q_terminal

    def total(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """J of trajectories X (N+1, ..., 13), U (N, ..., 7) -> (...)."""
        return self.running(X[:-1], U).sum(0) + self.terminal(X[-1])

    # derivatives (time-first: X (N, 13), U (N, 7))
    def running_grads(self, X: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, ...]:
        """(l_x (N, 13), l_u (N, 7), l_xx (13, 13), l_uu (7, 7)); l_ux = 0."""
        return (
            2 * self.dt * (X - self.target) * self.q,
            self.dt * U * self.r,
            np.diag(2 * self.dt * self.q),
            np.diag(self.dt * self.r),
        )

    def terminal_grads(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(phi_x (13,), phi_xx (13, 13))."""
        return 2 * (x - self.target) * self.q_terminal, np.diag(2 * self.q_terminal)
