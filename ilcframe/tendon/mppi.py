"""Model-predictive path-integral control (MPPI; Williams et al. 2017, discrete form). SPEC §3.

At every control step, from the measured state x_0 and the nominal sequence U (H, nu) of the receding horizon:

    eps_i  ~ N(0, Sigma) per step, Sigma = nu^2 I    (optionally AR(1)-correlated along the horizon, rho)
    V_i    = clip(U + eps_i, u_min, u_max),  eps_i <- V_i - U                                  (i = 1 .. n_samples)
    S_i    = phi(x_H^i) + sum_{h<H} dt [ q(x_h^i) + 1/2 U_h^T R U_h + U_h^T R eps_{i,h} ]      (rollouts of V_i)
    w_i    = exp(-(S_i - min S) / lambda) / sum_j exp(-(S_j - min S) / lambda)
    U     <- U + step_size * sum_i w_i eps_i ;   apply u = U_0 ;   warm start: U <- (U_1, .., U_{H-1}, U_{H-1})

The temperature follows the path-integral derivation's relation between control cost and noise,
lambda Sigma^-1 = R dt, i.e. lambda = r nu^2 dt for R = r I (the paper: "the control cost is set to be inversely
proportional to the noise"); the cross term U^T R eps is the importance-sampling correction of that derivation.

All samples roll out as one (n_samples, nx) batch, by default in float32 (the plant itself stays float64).
Choices the paper leaves open (documented in docs/tendon_finger.md): the exploration std nu, its correlation rho
along the horizon (white exploration of the very light distal joint wastes most samples), and warm-up
iterations from the known start state before the first command.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.tendon.cost import QuadraticCost
from ilcframe.tendon.ilqg import DiscreteDynamics

_DTYPES = {"float32": np.float32, "float64": np.float64}


@dataclass(frozen=True)
class MppiSettings:
    horizon: int = 20
    n_samples: int = 2000
    #: exploration standard deviation nu of the sampled controls, N (Sigma = nu^2 I)
    noise_std: float = 0.3
    #: correlation rho of the exploration noise between consecutive horizon steps (AR(1); 0 = white)
    noise_correlation: float = 0.9
    #: step of the update U <- U + step_size * sum_i w_i eps_i (1 = the path-integral update)
    step_size: float = 1.0
    #: MPPI iterations per control step (1 = plain MPPI with warm start)
    iterations: int = 1
    #: iterations from the start state before the first command (the tap's start is known in advance)
    warmup_iterations: int = 0
    #: dtype of the sampled rollouts: "float32" or "float64"
    rollout_dtype: str = "float32"

    def __post_init__(self) -> None:
        if self.horizon < 1 or self.n_samples < 1 or self.iterations < 1 or self.warmup_iterations < 0:
            raise ValueError("MppiSettings: horizon, n_samples, iterations must be >= 1, warmup_iterations >= 0")
        if self.noise_std <= 0 or self.step_size <= 0:
            raise ValueError("MppiSettings: noise_std and step_size must be > 0")
        if not 0 <= self.noise_correlation < 1:
            raise ValueError("MppiSettings: noise_correlation must lie in [0, 1)")
        if self.rollout_dtype not in _DTYPES:
            raise ValueError(f"MppiSettings: rollout_dtype must be one of {sorted(_DTYPES)}")


def temperature(cost: QuadraticCost, settings: MppiSettings) -> float:
    """lambda = r nu^2 dt from lambda Sigma^-1 = R dt (R = r I must be isotropic for this relation)."""
    r = cost.r
    if not np.allclose(r, r[0]):
        raise ValueError(f"MPPI's lambda/R relation needs R = r I; got diag(R) = {r.tolist()}")
    return float(r[0] * settings.noise_std**2 * cost.dt)


class Mppi:
    """Receding-horizon MPPI for one trajectory; its state is the nominal sequence ``U`` (H, nu)."""

    def __init__(self, dyn: DiscreteDynamics, cost: QuadraticCost, settings: MppiSettings):
        self.dyn, self.cost, self.s = dyn, cost, settings
        self.lam = temperature(cost, settings)
        self.dtype = _DTYPES[settings.rollout_dtype]
        self.U = np.zeros((settings.horizon, dyn.nu))
        self.rng = np.random.default_rng(0)
        self.sample_steps = 0  # rollout sample-steps since reset (for benchmarks)
        self._fresh = True  # the next command is the episode's first: run the warm-up iterations

    def reset(self, rng: np.random.Generator, U_init: np.ndarray | None = None) -> None:
        """Start an episode with sampling Generator ``rng`` and nominal sequence U_init (H, nu) (default zeros)."""
        H, nu = self.s.horizon, self.dyn.nu
        U = np.zeros((H, nu)) if U_init is None else np.asarray(U_init, dtype=float)
        if U.shape != (H, nu):
            raise ValueError(f"MPPI U_init must have shape ({H}, {nu}), got {U.shape}")
        self.U = np.clip(U, self.dyn.u_min, self.dyn.u_max)
        self.rng = rng
        self.sample_steps = 0
        self._fresh = True

    def sample_noise(self) -> np.ndarray:
        """Exploration noise (H, n_samples, nu): stationary AR(1) along the horizon, std nu, correlation rho."""
        H, n, nu = self.s.horizon, self.s.n_samples, self.dyn.nu
        rho = self.s.noise_correlation
        # float64 draws (numpy's float32 normals are no faster), cast once; the AR(1) in place, in rollout dtype
        w = (self.s.noise_std * self.rng.standard_normal((H, n, nu))).astype(self.dtype, copy=False)
        if rho > 0:
            a, c = self.dtype(rho), self.dtype(np.sqrt(1 - rho**2))
            for h in range(1, H):
                w[h] *= c
                w[h] += a * w[h - 1]
        return w

    def rollout_costs(self, x0: np.ndarray, V: np.ndarray, eps: np.ndarray) -> np.ndarray:
        """S (n_samples,) of the perturbed sequences V (H, n, nu) (perturbations eps) from x0 (nx,)."""
        c, U = self.cost, self.U
        n = V.shape[1]
        x = np.broadcast_to(x0.astype(self.dtype), (n, self.dyn.nx))
        target = c.target.astype(self.dtype)
        S = np.zeros(n)
        with np.errstate(over="ignore", invalid="ignore"):
            for h in range(V.shape[0]):
                e = x - target
                S += c.dt * ((e * e) @ c.q)
                x = self.dyn.step(x, V[h])
            e = x - target
            S += (e * e) @ c.q_terminal
        # control cost of the nominal (equal for every sample) plus the importance-sampling cross term
        S += c.dt * (0.5 * np.sum(U * U * c.r) + np.einsum("hu,hnu->n", U * c.r, eps))
        self.sample_steps += n * V.shape[0]
        return np.where(np.isfinite(S), S, np.inf)

    def optimise(self, x0: np.ndarray, iterations: int | None = None) -> None:
        """Run ``iterations`` (default: settings.iterations) updates of the nominal sequence from x0 (nx,)."""
        lo, hi = self.dyn.u_min.astype(self.dtype), self.dyn.u_max.astype(self.dtype)
        for _ in range(self.s.iterations if iterations is None else iterations):
            U = self.U.astype(self.dtype)[:, None, :]
            V = np.clip(U + self.sample_noise(), lo, hi)
            eps = V - U
            S = self.rollout_costs(np.asarray(x0, dtype=float), V, eps)
            if not np.isfinite(S.min()):
                continue  # every sample diverged: keep the nominal sequence
            w = np.exp(-(S - S.min()) / self.lam)
            w /= w.sum()
            dU = np.einsum("n,hnu->hu", w, eps.astype(float))
            self.U = np.clip(self.U + self.s.step_size * dU, self.dyn.u_min, self.dyn.u_max)

    def command(self, x: np.ndarray) -> np.ndarray:
        """Plan from x (nx,) or (1, nx), return u (nu,) and shift the nominal sequence (warm start)."""
        x = np.asarray(x, dtype=float).reshape(-1)
        if self._fresh and self.s.warmup_iterations:
            self.optimise(x, self.s.warmup_iterations)
        self._fresh = False
        self.optimise(x)
        u = self.U[0].copy()
        self.U = np.concatenate([self.U[1:], self.U[-1:]], 0)
        return u
