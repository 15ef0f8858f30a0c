"""Deep forward–backward SDE controller (Pereira, Wang, Exarchos & Theodorou 2019, LSTM variant). SPEC §3.

For dx = (f(x) + G u) dt + Sigma dw with G = [0; 0; I_7 / tau], Sigma = [0; 0; sigma I_7] and cost
phi(x_T) + int (q(x) + 1/2 u^T R u) dt, the HJB's minimiser over the box u in [u_min, u_max] is, for diagonal R,

    u*(x, t) = clip(-R^-1 G^T V_x, u_min, u_max) = clip(-V_x,F / (r tau), u_min, u_max).

Along the forward SDE driven by u* itself (importance sampling), Ito's rule and the HJB give the backward SDE

    dV = -(q(x) + 1/2 u*^T R u*) dt + V_x^T Sigma dw.

A two-layer stacked LSTM (8 units each) reads the state x_k at every step and outputs V_x(x_k, t_k); V(x_0, 0) is
a trainable scalar. Discretised on the finger's semi-implicit step with Euler–Maruyama noise, a batch of paths is
propagated forward, V_k alongside it, and the loss (terminal condition of the BSDE)

    mean[ (V_N - phi(x_N))^2 + w_grad || (V_x,N - phi_x(x_N)) / vx_scale ||^2 ]
      + w_term mean[ phi(x_N)^2 + w_grad || phi_x(x_N) / vx_scale ||^2 ]

is minimised by Adam through the whole unrolled graph (the second line as in Pereira et al. 2019: the squared
target terms; gradients reach them through the forward SDE, whose drift is the network's own control).
PyTorch is the optional extra ``deep``: it is imported only inside :func:`train_fbsde`. The trained network is
exported to numpy (:class:`FbsdePolicy`), so executing it on the plant needs no torch.
"""

from __future__ import annotations

import contextlib
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ilcframe.errors import IlcError
from ilcframe.tendon.cost import QuadraticCost
from ilcframe.tendon.model import TendonFinger

log = logging.getLogger(__name__)


class TorchMissingError(IlcError, ImportError):
    """The deep FBSDE needs PyTorch (the optional extra ``deep``)."""


@dataclass(frozen=True)
class FbsdeSettings:
    hidden: int = 8
    layers: int = 2
    iterations: int = 10_000
    learning_rate: float = 1e-3
    batch_size: int = 128
    #: weight of the terminal-gradient terms of the loss
    grad_weight: float = 1.0
    #: weight of the terminal-cost terms phi(x_N)^2 + |phi_x(x_N)|^2 (Pereira et al. 2019): with the small noise
    #: of the tap the BSDE terms alone are met by any policy whose cost equals V0; these make it reach the target
    terminal_weight: float = 1.0
    #: scales of the network input (x - eta) / input_scale: 3 angles (rad), 3 rates (rad/s), 7 tensions (N)
    input_scale: tuple[float, float, float] = (1.0, 10.0, 5.0)
    #: scales of the network output V_x = out * vx_scale: angle/rate part, tension part
    vx_scale: tuple[float, float] = (10.0, 0.05)
    torch_threads: int = 1
    #: how autograd goes through the dynamics: "jacobian" (one node per step, analytic A, B) or "autograd"
    step_backend: str = "jacobian"
    dtype: str = "float64"

    def __post_init__(self) -> None:
        if self.hidden < 1 or self.layers < 1 or self.iterations < 0 or self.batch_size < 1:
            raise ValueError("FbsdeSettings: hidden, layers, batch_size >= 1 and iterations >= 0 required")
        if self.step_backend not in ("jacobian", "autograd"):
            raise ValueError("FbsdeSettings.step_backend must be jacobian or autograd")
        if self.dtype not in ("float32", "float64"):
            raise ValueError("FbsdeSettings.dtype must be float32 or float64")


def _scales(s: FbsdeSettings) -> tuple[np.ndarray, np.ndarray]:
    a, r, f = s.input_scale
    vs, vf = s.vx_scale
    return np.r_[[a] * 3, [r] * 3, [f] * 7].astype(float), np.r_[[vs] * 6, [vf] * 7].astype(float)


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * z))


@dataclass
class FbsdePolicy:
    """The trained network as numpy arrays; ``command`` runs it along the plant's own (noisy) states.

    cells: per layer (W_ih (4h, in), W_hh (4h, h), b (4h,)) in torch's gate order i, f, g, o;
    W_out (13, h), b_out (13,); V0 the value at (x_0, 0); losses: training loss per iteration.
    """

    cells: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
    W_out: np.ndarray
    b_out: np.ndarray
    V0: float
    target: np.ndarray
    in_scale: np.ndarray
    vx_scale: np.ndarray
    r: np.ndarray
    tau: float
    u_min: np.ndarray
    u_max: np.ndarray
    losses: np.ndarray = field(default_factory=lambda: np.zeros(0))
    train_wall_s: float = 0.0
    _state: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list, repr=False)

    def save(self, path: str | Path) -> None:
        """Write the trained network to an .npz file (numpy only)."""
        arrays: dict[str, np.ndarray] = {f"cell{j}_{n}": a for j, c in enumerate(self.cells) for n, a in zip("ihb", c)}
        for name in ("W_out", "b_out", "target", "in_scale", "vx_scale", "r", "u_min", "u_max", "losses"):
            arrays[name] = getattr(self, name)
        arrays["scalars"] = np.array([self.V0, self.tau, self.train_wall_s, len(self.cells)])
        with open(path, "wb") as f:
            np.savez(f, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> FbsdePolicy:
        """Read a network written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as z:
            V0, tau, wall, n = z["scalars"]
            cells = [tuple(z[f"cell{j}_{n_}"] for n_ in "ihb") for j in range(int(n))]
            kw = {
                k: z[k] for k in ("W_out", "b_out", "target", "in_scale", "vx_scale", "r", "u_min", "u_max", "losses")
            }
        return cls(cells=cells, V0=float(V0), tau=float(tau), train_wall_s=float(wall), **kw)  # type: ignore[arg-type]

    def reset(self, n: int = 1) -> None:
        """Zero the LSTM memory for n trajectories."""
        h = self.W_out.shape[1]
        self._state = [(np.zeros((n, h)), np.zeros((n, h))) for _ in self.cells]

    def value_gradient(self, x: np.ndarray) -> np.ndarray:
        """One LSTM step: x (n, 13) -> V_x (n, 13); advances the memory."""
        z = (x - self.target) / self.in_scale
        new = []
        for (W_ih, W_hh, b), (h, c) in zip(self.cells, self._state):
            g = z @ W_ih.T + h @ W_hh.T + b
            i, f, gg, o = np.split(g, 4, axis=-1)
            c = _sigmoid(f) * c + _sigmoid(i) * np.tanh(gg)
            h = _sigmoid(o) * np.tanh(c)
            new.append((h, c))
            z = h
        self._state = new
        return (z @ self.W_out.T + self.b_out) * self.vx_scale

    def command(self, x: np.ndarray) -> np.ndarray:
        """u = clip(-V_x,F / (r tau)): x (n, 13) -> (n, 7). Call once per step, in order, after :meth:`reset`."""
        vx = self.value_gradient(np.atleast_2d(x))
        return np.clip(-vx[:, 6:] / (self.r * self.tau), self.u_min, self.u_max)


@contextlib.contextmanager
def _torch_threads(torch: Any, n: int):
    old = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(old)


def _import_torch() -> Any:
    try:
        import torch
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise TorchMissingError(
            "the deep FBSDE controller needs PyTorch: install the optional extra, pip install 'ilcframe[deep]'"
        ) from e
    return torch


def _step_function(torch: Any, finger: TendonFinger, dt: float) -> Any:
    """The finger step as one autograd node: numpy forward, backward through the analytic Jacobians A, B.

    (One node per step instead of dozens of small tensor operations: the training loop is overhead-bound.)
    """

    class Step(torch.autograd.Function):
        @staticmethod
        def forward(ctx: Any, x: Any, u: Any) -> Any:
            xn, un = x.detach().double().numpy(), u.detach().double().numpy()
            x_next, A, B = finger.step_with_jacobians(xn, un, dt)
            ctx.save_for_backward(torch.from_numpy(A).to(x.dtype), torch.from_numpy(B).to(x.dtype))
            return torch.from_numpy(x_next).to(x.dtype)

        @staticmethod
        def backward(ctx: Any, g: Any) -> tuple[Any, Any]:
            A, B = ctx.saved_tensors
            return (g[:, None, :] @ A)[:, 0], (g[:, None, :] @ B)[:, 0]

    return Step.apply


def _unrolled_loss(
    finger: TendonFinger, cost: QuadraticCost, net: Any, T: dict, xi: Any, s: FbsdeSettings, step: Any
) -> Any:
    """The BSDE terminal loss of one batch; xi (N, B, 7) standard normal increments."""
    import torch

    cells, head, V0 = net
    N, B = xi.shape[0], xi.shape[1]
    dt, sq = cost.dt, finger.sigma * float(np.sqrt(cost.dt))
    x = T["x0"].expand(B, 13)
    V = V0.expand(B)
    state = [(x.new_zeros(B, s.hidden), x.new_zeros(B, s.hidden)) for _ in cells]

    def vx_of(x: Any) -> Any:
        z = (x - T["target"]) / T["in_scale"]
        for j, cell in enumerate(cells):
            state[j] = cell(z, state[j])
            z = state[j][0]
        return head(z) * T["vx_scale"]

    for k in range(N):
        vx = vx_of(x)
        u = torch.minimum(torch.maximum(-vx[:, 6:] / (T["r"] * finger.tau), T["u_min"]), T["u_max"])
        e = x - T["target"]
        dw = sq * xi[k]
        V = V - dt * ((e * e) @ T["q"] + 0.5 * (u * u) @ T["r"]) + (vx[:, 6:] * dw).sum(-1)
        x = step(x, u)
        x = torch.cat([x[:, :6], x[:, 6:] + dw], -1)
    e = x - T["target"]
    phi = (e * e) @ T["qT"]
    phi_x = 2 * e * T["qT"] / T["vx_scale"]
    g_err = vx_of(x) / T["vx_scale"] - phi_x
    bsde = ((V - phi) ** 2).mean() + s.grad_weight * (g_err * g_err).sum(-1).mean()
    target = (phi**2).mean() + s.grad_weight * (phi_x * phi_x).sum(-1).mean()
    return bsde + s.terminal_weight * target


def train_fbsde(
    finger: TendonFinger,
    cost: QuadraticCost,
    x0: np.ndarray,
    n_steps: int,
    settings: FbsdeSettings,
    seed: int,
) -> FbsdePolicy:
    """Train the LSTM-FBSDE for n_steps of cost.dt from x0 (13,); deterministic in ``seed``."""
    torch = _import_torch()
    s = settings
    dtype = getattr(torch, s.dtype)
    in_scale, vx_scale = _scales(s)
    with _torch_threads(torch, s.torch_threads), torch.random.fork_rng():
        torch.manual_seed(seed)
        gen = torch.Generator().manual_seed(seed + 1)
        cells = torch.nn.ModuleList(
            [torch.nn.LSTMCell(13 if k == 0 else s.hidden, s.hidden, dtype=dtype) for k in range(s.layers)]
        )
        head = torch.nn.Linear(s.hidden, 13, dtype=dtype)
        # V(x0, 0) = v_scale * p: Adam moves p by ~lr per step, so V0 moves by ~lr * v_scale (the value's own scale)
        v_scale = max(float(cost.terminal(x0)), 1.0)
        p0 = torch.nn.Parameter(torch.tensor(1.0, dtype=dtype))
        opt = torch.optim.Adam([*cells.parameters(), *head.parameters(), p0], lr=s.learning_rate)
        T = {
            k: torch.as_tensor(v, dtype=dtype)
            for k, v in dict(
                target=cost.target,
                q=cost.q,
                qT=cost.q_terminal,
                r=cost.r,
                in_scale=in_scale,
                vx_scale=vx_scale,
                u_min=finger.u_min,
                u_max=finger.u_max,
                x0=x0,
            ).items()
        }
        step = (
            _step_function(torch, finger, cost.dt)
            if s.step_backend == "jacobian"
            else (lambda x, u: finger.step_dense(x, u, cost.dt))
        )
        losses = np.empty(s.iterations)
        t0 = time.perf_counter()
        for it in range(s.iterations):
            xi = torch.randn((n_steps, s.batch_size, 7), generator=gen, dtype=dtype)
            loss = _unrolled_loss(finger, cost, (cells, head, v_scale * p0), T, xi, s, step)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            losses[it] = float(loss.detach())
            if it % 1000 == 0:
                log.info("FBSDE iteration %d: loss %.4g", it, losses[it])
        wall = time.perf_counter() - t0
        export = [
            (
                c.weight_ih.detach().double().numpy().copy(),
                c.weight_hh.detach().double().numpy().copy(),
                (c.bias_ih + c.bias_hh).detach().double().numpy().copy(),
            )
            for c in cells
        ]
        return FbsdePolicy(
            cells=export,
            W_out=head.weight.detach().double().numpy().copy(),
            b_out=head.bias.detach().double().numpy().copy(),
            V0=v_scale * float(p0.detach()),
            target=cost.target.copy(),
            in_scale=in_scale,
            vx_scale=vx_scale,
            r=cost.r.copy(),
            tau=finger.tau,
            u_min=finger.u_min.copy(),
            u_max=finger.u_max.copy(),
            losses=losses,
            train_wall_s=wall,
        )
