"""MPPI: the path-integral temperature, convergence to the exact LQ optimum (cvxpy), bounds, warm start, seeding."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from ilcframe.tendon.cost import QuadraticCost
from ilcframe.tendon.model import DiscreteFinger, TendonFinger
from ilcframe.tendon.mppi import Mppi, MppiSettings, temperature
from ilcframe.tendon.sim import simulate


class DoubleIntegrator:
    def __init__(self, dt, lo=-1e6, hi=1e6):
        self.A = np.array([[1, dt], [0, 1]])
        self.B = np.array([[0], [dt]])
        self.nx, self.nu = 2, 1
        self.u_min, self.u_max = np.array([lo]), np.array([hi])

    def step(self, x, u):
        return x @ self.A.T + u @ self.B.T


def _lq(dt=0.05, H=20):
    dyn = DoubleIntegrator(dt)
    cost = QuadraticCost(
        q=np.array([10.0, 1]), q_terminal=np.array([100.0, 10]), r=np.array([1.0]), target=np.array([1.0, 0]), dt=dt
    )
    X, U = cp.Variable((H + 1, 2)), cp.Variable((H, 1))
    J = cp.sum_squares((X[H] - cost.target) @ np.diag(np.sqrt(cost.q_terminal)))
    J += dt * cp.sum_squares((X[:H] - cost.target) @ np.diag(np.sqrt(cost.q))) + 0.5 * dt * cp.sum_squares(U)
    cp.Problem(cp.Minimize(J), [X[0] == 0, X[1:] == X[:H] @ dyn.A.T + U @ dyn.B.T]).solve(
        solver=cp.CLARABEL, canon_backend=cp.SCIPY_CANON_BACKEND
    )
    return dyn, cost, U.value[:, 0]


def test_temperature_follows_the_path_integral_relation():
    cost = QuadraticCost(q=np.ones(2), q_terminal=np.ones(2), r=np.array([10.0]), target=np.zeros(2), dt=0.01)
    assert temperature(cost, MppiSettings(noise_std=0.3)) == pytest.approx(10 * 0.3**2 * 0.01)  # lambda = r nu^2 dt
    bad = QuadraticCost(q=np.ones(2), q_terminal=np.ones(2), r=np.array([1.0, 2.0]), target=np.zeros(2), dt=0.01)
    with pytest.raises(ValueError, match="R = r I"):
        temperature(bad, MppiSettings())


def test_mppi_iterates_converge_to_the_lq_optimum():
    """Linear dynamics, quadratic cost, lambda Sigma^-1 = R dt: the path-integral optimum is the LQ optimum.

    Averaging 100 iterates (2000 samples each) leaves ~0.3 % sampling error; tolerance 2 % of max |u*|.
    """
    dyn, cost, u_opt = _lq()
    m = Mppi(
        dyn,
        cost,
        MppiSettings(horizon=20, n_samples=2000, noise_std=1.0, noise_correlation=0.0, rollout_dtype="float64"),
    )
    m.reset(np.random.default_rng(0))
    m.optimise(np.zeros(2), 60)
    avg = np.zeros(20)
    for _ in range(100):
        m.optimise(np.zeros(2), 1)
        avg += m.U[:, 0] / 100
    np.testing.assert_allclose(avg, u_opt, atol=0.02 * np.abs(u_opt).max())


def test_bounds_warm_start_and_seeding():
    dyn, cost, _ = _lq()
    dyn.u_max = np.array([2.0])  # the unconstrained optimum starts at 6.1: the bound is active
    s = MppiSettings(horizon=20, n_samples=500, noise_std=1.0, rollout_dtype="float64")
    a, b = Mppi(dyn, cost, s), Mppi(dyn, cost, s)
    a.reset(np.random.default_rng(4))
    b.reset(np.random.default_rng(4))
    x = np.zeros(2)
    for _ in range(5):
        before = a.U.copy()
        ua, ub = a.command(x), b.command(x)
        np.testing.assert_array_equal(ua, ub)  # same seed, same commands
        assert np.all(ua <= 2.0 + 1e-12) and np.all(a.U <= 2.0 + 1e-12)
        np.testing.assert_array_equal(a.U[-1], a.U[-2])  # shifted: the last entry repeated
        assert not np.array_equal(a.U, before)
        x = dyn.step(x, ua)
    assert ua[0] == pytest.approx(2.0, abs=0.05)  # pushes against the bound
    assert a.sample_steps == 5 * 500 * 20


def test_mppi_drives_the_finger_towards_the_target_on_a_reduced_problem():
    """256 samples, horizon 10, 30 warm-up iterations, 20 steps: the closed-loop cost is far below slack tendons'."""
    fin = TendonFinger()
    th0, thT = np.radians([150.0, 90.0, 18.0]), np.radians([210.0, 45.0, 15.0])
    x0, eta = np.concatenate([th0, np.zeros(10)]), np.concatenate([thT, np.zeros(10)])
    cost = QuadraticCost(
        q=np.r_[1e2, 5e2, 1e3, 0, 1, 10, np.ones(7)],
        q_terminal=np.r_[5e2, 2e3, 2.75e3, 1e2, 0, 1e2, np.ones(7)],
        r=10 * np.ones(7),
        target=eta,
        dt=0.01,
    )
    m = Mppi(DiscreteFinger(fin, 0.01), cost, MppiSettings(horizon=10, n_samples=256, warmup_iterations=30))
    m.reset(np.random.default_rng(0))
    res = simulate(fin, x0, lambda t, x: m.command(x)[None], 20, 0.01, np.random.default_rng(1))
    idle = simulate(fin, x0, lambda t, x: np.zeros((1, 7)), 20, 0.01, np.random.default_rng(1))
    # measured over seeds 0..3: ratios 0.35 .. 0.50, MCP 28 .. 51 % of the way left after 0.2 s
    assert cost.total(res.X[:, 0], res.U[:, 0]) < 0.6 * cost.total(idle.X[:, 0], idle.U[:, 0])
    assert abs(res.X[-1, 0, 0] - thT[0]) < 0.75 * abs(th0[0] - thT[0])  # the MCP is well on its way
