"""Deep FBSDE: torch stays optional; the exported numpy LSTM and the analytic-Jacobian autograd node are exact;
a short training run is deterministic and lowers the loss."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from ilcframe.tendon.cost import QuadraticCost
from ilcframe.tendon.fbsde import FbsdePolicy, FbsdeSettings, train_fbsde
from ilcframe.tendon.model import TendonFinger

THETA0, TARGET = np.radians([150.0, 90.0, 18.0]), np.radians([210.0, 45.0, 15.0])
X0, ETA = np.concatenate([THETA0, np.zeros(10)]), np.concatenate([TARGET, np.zeros(10)])
Q = np.r_[5, 50, 50, 0.1, 0.5, 0.5, np.zeros(7)]


def test_package_imports_without_torch():
    code = (
        "import sys; import ilcframe.tendon.fbsde, ilcframe.tendon.campaign, ilcframe.tendon.ilc; "
        "assert 'torch' not in sys.modules, 'torch imported eagerly'"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_numpy_lstm_equals_torch_lstm():
    torch = pytest.importorskip("torch", reason="the deep FBSDE needs the optional extra 'deep' (torch)")
    with torch.random.fork_rng():  # seeded weights without touching torch's global generator
        torch.manual_seed(0)
        cells = [torch.nn.LSTMCell(13, 8, dtype=torch.float64), torch.nn.LSTMCell(8, 8, dtype=torch.float64)]
        head = torch.nn.Linear(8, 13, dtype=torch.float64)
    scale_in, scale_out = np.linspace(1, 5, 13), np.linspace(0.1, 2, 13)
    pol = FbsdePolicy(
        cells=[
            (c.weight_ih.detach().numpy(), c.weight_hh.detach().numpy(), (c.bias_ih + c.bias_hh).detach().numpy())
            for c in cells
        ],
        W_out=head.weight.detach().numpy(),
        b_out=head.bias.detach().numpy(),
        V0=0.0,
        target=ETA,
        in_scale=scale_in,
        vx_scale=scale_out,
        r=np.full(7, 0.2),
        tau=0.04,
        u_min=np.zeros(7),
        u_max=np.full(7, 50.0),
    )
    rng = np.random.default_rng(1)
    xs = X0 + rng.normal(0, 1, (5, 4, 13))  # 5 steps, 4 trajectories
    pol.reset(4)
    state = [(torch.zeros(4, 8, dtype=torch.float64),) * 2 for _ in cells]
    for x in xs:
        z = torch.as_tensor((x - ETA) / scale_in)
        for j, c in enumerate(cells):
            state[j] = c(z, state[j])
            z = state[j][0]
        ref = (head(z).detach().numpy()) * scale_out
        np.testing.assert_allclose(pol.value_gradient(x), ref, rtol=1e-12, atol=1e-12)  # same float64 arithmetic


def test_analytic_jacobian_node_matches_autograd_through_the_step():
    torch = pytest.importorskip("torch", reason="the deep FBSDE needs the optional extra 'deep' (torch)")
    from ilcframe.tendon.fbsde import _step_function

    fin = TendonFinger()
    rng = np.random.default_rng(2)
    x = np.concatenate(
        [np.tile(THETA0, (6, 1)) + rng.normal(0, 0.3, (6, 3)), rng.normal(0, 3, (6, 3)), rng.uniform(0, 4, (6, 7))], 1
    )
    u, w = rng.uniform(0, 4, (6, 7)), rng.normal(size=(6, 13))
    grads = []
    for step in (_step_function(torch, fin, 0.02), lambda a, b: fin.step_dense(a, b, 0.02)):
        xt = torch.tensor(x, requires_grad=True)
        ut = torch.tensor(u, requires_grad=True)
        (step(xt, ut) * torch.as_tensor(w)).sum().backward()
        grads.append((xt.grad.numpy(), ut.grad.numpy()))
    for a, b in zip(*grads):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max())


def test_short_training_is_deterministic_and_learns(tmp_path):
    pytest.importorskip("torch", reason="the deep FBSDE needs the optional extra 'deep' (torch)")
    fin = TendonFinger()
    cost = QuadraticCost(q=Q, q_terminal=Q, r=np.full(7, 0.2), target=ETA, dt=0.02)
    s = FbsdeSettings(iterations=60, batch_size=16)
    a = train_fbsde(fin, cost, X0, 21, s, seed=3)
    b = train_fbsde(fin, cost, X0, 21, s, seed=3)
    np.testing.assert_array_equal(a.losses, b.losses)
    assert (
        np.all(np.isfinite(a.losses)) and a.losses[-10:].mean() < 0.9 * a.losses[:10].mean()
    )  # measured: -19 % in 60 steps
    a.save(tmp_path / "net.npz")
    c = FbsdePolicy.load(tmp_path / "net.npz")
    x = np.tile(X0, (3, 1))
    a.reset(3)
    c.reset(3)
    for _ in range(3):
        ua, uc = a.command(x), c.command(x)
        np.testing.assert_array_equal(ua, uc)
        assert np.all(ua >= 0) and np.all(ua <= fin.u_max)
        x = fin.step(x, ua, 0.02)
