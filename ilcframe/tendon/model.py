"""The 13-state tendon-driven index finger (SPEC §3 eqs. 1–4), continuous and discrete, with Jacobians.

State x = (theta_1..3, thetadot_1..3, F_1..7) (rad, rad/s, N), control u (7,) tendon commands, N, u in [u_min, u_max].

Continuous drift (the paper's eq. 1 with the friction written as a dissipative term, see ``data/index_finger.md``)::

    thetaddot = I(theta)^-1 (M(theta) F - h(theta, thetadot) - b thetadot)
    Fdot      = -(F - u) / tau                  (+ sigma dw in the SDE; the simulator adds it)

Discrete step used by the simulator and every controller (semi-implicit Euler with implicit damping)::

    (I + dt b) thetadot' = I thetadot + dt (M F - h)       (the damping time constant of the DIP, ~1.5 ms,
    theta'               = theta + dt thetadot'             is far below dt = 0.01 s: explicit Euler diverges)
    F'                   = F + dt (u - F) / tau             (stable for dt < 2 tau)

The stiff damping mode is treated implicitly, so it is stable for any dt; the Coriolis terms and the activation
are explicit (dt < 2 tau). I, h and M are evaluated at the old state.
All functions broadcast over leading axes: x (..., 13), u (..., 7). Jacobians are analytic:
A = dx'/dx (..., 13, 13), B = dx'/du (..., 13, 7) for the step; df/dx, df/du for the continuous drift.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ilcframe.tendon.chain import (
    chain_mu,
    chain_trig,
    coriolis,
    coriolis_terms,
    dense_derivatives,
    dense_forms,
    inertia,
    inertia_entries,
    inv_sym3,
    solve_sym3,
    xp_of,
)
from ilcframe.tendon.moment_arms import make_moment_arms
from ilcframe.tendon.params import FingerParams

NX, NU = 13, 7


class TendonFinger:
    """The finger model built from :class:`FingerParams`."""

    nx = NX
    nu = NU

    def __init__(self, params: FingerParams | None = None):
        self.params = params if params is not None else FingerParams()
        p = self.params
        self.mu = chain_mu(np.asarray(p.link_lengths_m), np.asarray(p.masses_kg))
        self.b = np.asarray(p.damping_nms_per_rad, dtype=float)
        self.tau = float(p.tau_s)
        self.sigma = float(p.sigma)
        self.u_min = np.asarray(p.u_min_n, dtype=float)
        self.u_max = np.asarray(p.u_max_n, dtype=float)
        self.arms = make_moment_arms(p)
        self._dense = dense_forms(self.mu)

    # -- pieces ---------------------------------------------------------------------------------------------------
    def inertia(self, theta: Any) -> Any:
        """I(theta): (..., 3) -> (..., 3, 3), kg·m²."""
        return inertia(theta, self.mu)

    def coriolis(self, theta: Any, dtheta: Any) -> Any:
        """h(theta, thetadot): (..., 3) -> (..., 3), N·m."""
        return coriolis(theta, dtheta, self.mu)

    def moment_arms(self, theta: Any) -> Any:
        """M(theta): (..., 3) -> (..., 3, 7), m."""
        return self.arms.matrix(theta)

    def kinetic_energy(self, x: np.ndarray) -> np.ndarray:
        """E = 1/2 thetadot^T I thetadot: (..., 13) -> (...), J."""
        I = self.inertia(x[..., :3])
        v = x[..., 3:6]
        return 0.5 * np.einsum("...i,...ij,...j->...", v, I, v)

    # -- continuous drift -------------------------------------------------------------------------------------------
    def accel(self, x: np.ndarray) -> np.ndarray:
        """thetaddot = I^-1 (M F - h - b thetadot): (..., 13) -> (..., 3)."""
        th, dth, F = x[..., :3], x[..., 3:6], x[..., 6:]
        rhs = self.arms.torque(th, F) - self.coriolis(th, dth) - self.b * dth
        return solve_sym3(inertia_entries(th, self.mu), rhs)

    def f(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Drift xdot = f(x, u): x (..., 13), u (..., 7) -> (..., 13)."""
        dF = (u - x[..., 6:]) / self.tau
        return np.concatenate([x[..., 3:6], self.accel(x), dF + 0.0 * x[..., :1]], -1)

    def f_jacobians(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(df/dx (..., 13, 13), df/du (..., 13, 7)) of the continuous drift."""
        x = np.asarray(x, dtype=float)
        lead = np.broadcast_shapes(x.shape[:-1], np.shape(u)[:-1])
        x = np.broadcast_to(x, (*lead, NX))
        th, dth, F = x[..., :3], x[..., 3:6], x[..., 6:]
        I, _, dI, dh_dth, dh_dd = dense_derivatives(th, dth, self._dense)
        a = self.accel(x)
        rhs_th = -dh_dth - np.einsum("...ijk,...j->...ik", dI, a)
        if self.arms.posture_dependent:
            rhs_th = rhs_th + np.einsum("...ijk,...j->...ik", self.arms.dmatrix(th), F)
        rhs = np.concatenate([rhs_th, -(dh_dd + np.diag(self.b)), self.moment_arms(th)], -1)  # (..., 3, 13)
        da = np.linalg.solve(I, rhs)
        A = np.zeros((*lead, NX, NX))
        A[..., 0:3, 3:6] = np.eye(3)
        A[..., 3:6, :] = da
        A[..., 6:, 6:] = -np.eye(NU) / self.tau
        B = np.zeros((*lead, NX, NU))
        B[..., 6:, :] = np.eye(NU) / self.tau
        return A, B

    # -- discrete step ---------------------------------------------------------------------------------------------
    def step(self, x: Any, u: Any, dt: float) -> Any:
        """One noise-free semi-implicit step x' = phi(x, u): (..., 13), (..., 7) -> (..., 13). numpy or torch."""
        xp = xp_of(x)
        th, dth, F = x[..., :3], x[..., 3:6], x[..., 6:]
        trig = chain_trig(th)
        i11, i12, i13, i22, i23, i33 = inertia_entries(th, self.mu, trig)
        h1, h2, h3 = coriolis_terms(dth, self.mu, trig)
        T = self.arms.torque(th, F)
        d1, d2, d3 = dth[..., 0], dth[..., 1], dth[..., 2]
        w = xp.stack(
            [
                i11 * d1 + i12 * d2 + i13 * d3 + dt * (T[..., 0] - h1),
                i12 * d1 + i22 * d2 + i23 * d3 + dt * (T[..., 1] - h2),
                i13 * d1 + i23 * d2 + i33 * d3 + dt * (T[..., 2] - h3),
            ],
            -1,
        )
        b1, b2, b3 = (dt * float(v) for v in self.b)
        v = solve_sym3((i11 + b1, i12, i13, i22 + b2, i23, i33 + b3), w)
        F_next = F + (dt / self.tau) * (u - F)
        return xp.concatenate([th + dt * v, v, F_next], -1)

    def step_dense(self, x: Any, u: Any, dt: float) -> Any:
        """:meth:`step` written with a few dense products and a batched solve (x (B, 13), u (B, 7)).

        Same map as :meth:`step`, in about a fifth of the operations: what the FBSDE's autograd trains through.
        """
        xp = xp_of(x)
        A0, A, P = self._dense
        if xp is not np:
            A0, A, P = (xp.as_tensor(m, dtype=x.dtype) for m in (A0, A, P))
        th, dth, F = x[..., :3], x[..., 3:6], x[..., 6:]
        c, s = xp.cos(th[..., 1:]), xp.sin(th[..., 1:])
        c2, c3, s2, s3 = c[..., :1], c[..., 1:], s[..., :1], s[..., 1:]
        cs = xp.concatenate([c, c2 * c3 - s2 * s3], -1)  # (c2, c3, c23)
        ss = xp.concatenate([s, s2 * c3 + c2 * s3], -1)  # (s2, s3, s23)
        I = A0 + (cs @ A).reshape(*cs.shape[:-1], 3, 3)
        dd = (dth[..., :, None] * dth[..., None, :]).reshape(*dth.shape[:-1], 9)
        h = ((dd @ P).reshape(*dth.shape[:-1], 3, 3) * ss[..., :, None]).sum(-2)
        w = (I @ dth[..., None])[..., 0] + dt * (self.arms.torque(th, F) - h)
        K = I + dt * (A0 * 0.0 + (np.diag(self.b) if xp is np else xp.as_tensor(np.diag(self.b), dtype=x.dtype)))
        v = xp.linalg.solve(K, w[..., None])[..., 0]
        F_next = F + (dt / self.tau) * (u - F)
        return xp.concatenate([th + dt * v, v, F_next], -1)

    def step_jacobians(self, x: np.ndarray, u: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(A = dx'/dx (..., 13, 13), B = dx'/du (..., 13, 7)) of :meth:`step`."""
        _, A, B = self.step_with_jacobians(x, u, dt)
        return A, B

    def step_with_jacobians(self, x: np.ndarray, u: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x' (..., 13), A (..., 13, 13), B (..., 13, 7)): :meth:`step` and its analytic Jacobians.

        With K = I + dt b and v = thetadot':  dv/dtheta_k = K^-1 (dI/dtheta_k (thetadot - v) + dt (dM/dtheta_k F
        - dh/dtheta_k)),  dv/dthetadot = K^-1 (I - dt dh/dthetadot),  dv/dF = dt K^-1 M;  theta' = theta + dt v.
        """
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        lead = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        x = np.broadcast_to(x, (*lead, NX))
        th, dth, F = x[..., :3], x[..., 3:6], x[..., 6:]
        I, h, dI, dh_dth, dh_dd = dense_derivatives(th, dth, self._dense)
        M = self.moment_arms(th)
        Kinv = inv_sym3(I + dt * np.diag(self.b))
        w = (I @ dth[..., None])[..., 0] + dt * ((M @ F[..., None])[..., 0] - h)
        v = (Kinv @ w[..., None])[..., 0]
        x_next = np.concatenate([th + dt * v, v, F + (dt / self.tau) * (u - F)], -1)
        rhs_th = np.einsum("...ijk,...j->...ik", dI, dth - v) - dt * dh_dth
        if self.arms.posture_dependent:
            rhs_th = rhs_th + dt * np.einsum("...ijk,...j->...ik", self.arms.dmatrix(th), F)
        dv = Kinv @ np.concatenate([rhs_th, I - dt * dh_dd, dt * M], -1)  # (..., 3, 13)
        A = np.zeros((*lead, NX, NX))
        A[..., 0:3, :] = dt * dv
        A[..., 0:3, 0:3] += np.eye(3)
        A[..., 3:6, :] = dv
        A[..., 6:, 6:] = (1.0 - dt / self.tau) * np.eye(NU)
        B = np.zeros((*lead, NX, NU))
        B[..., 6:, :] = (dt / self.tau) * np.eye(NU)
        return x_next, A, B


class DiscreteFinger:
    """The finger's step at a fixed dt, in the shape the trajectory optimisers use (see ``control.ilqg``)."""

    def __init__(self, finger: TendonFinger, dt: float):
        self.finger, self.dt = finger, float(dt)
        self.nx, self.nu = NX, NU
        self.u_min, self.u_max = finger.u_min, finger.u_max

    def step(self, x: Any, u: Any) -> Any:
        """x (..., 13), u (..., 7) -> x' (..., 13)."""
        return self.finger.step(x, u, self.dt)

    def jacobians(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A (..., 13, 13), B (..., 13, 7)."""
        return self.finger.step_jacobians(x, u, self.dt)
