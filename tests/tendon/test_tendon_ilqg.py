"""iLQG with box-constrained controls: exact on linear-quadratic problems (against cvxpy), and on the tap."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from ilcframe.tendon.cost import QuadraticCost
from ilcframe.tendon.ilqg import IlqgSettings, ilqg
from ilcframe.tendon.model import DiscreteFinger, TendonFinger
from ilcframe.tendon.sim import simulate


class LinearDynamics:
    """x' = A x + B u with bounds: iLQG's model is then exact and the problem a convex QP."""

    def __init__(self, A, B, u_min, u_max):
        self.A, self.B = A, B
        self.nx, self.nu = B.shape
        self.u_min, self.u_max = u_min, u_max

    def step(self, x, u):
        return x @ self.A.T + u @ self.B.T

    def jacobians(self, x, u):
        lead = np.broadcast_shapes(np.shape(x)[:-1], np.shape(u)[:-1])
        return np.broadcast_to(self.A, (*lead, *self.A.shape)), np.broadcast_to(self.B, (*lead, *self.B.shape))


def _lq_problem(u_min):
    dt = 0.05
    A = np.eye(4) + dt * np.array([[0, 1, 0, 0], [-2, -0.5, 1, 0], [0, 0, 0, 1], [1, 0, -3, -0.2]])
    B = dt * np.array([[0, 0], [1, -0.5], [0, 0], [0.3, 1]])
    dyn = LinearDynamics(A, B, np.full(2, u_min), np.full(2, 1e6))
    cost = QuadraticCost(
        q=np.array([10.0, 1, 5, 1]),
        q_terminal=np.array([100.0, 10, 50, 10]),
        r=np.array([0.5, 1.0]),
        target=np.array([1.0, 0, -0.5, 0]),
        dt=dt,
    )
    return dyn, cost, np.zeros(4), 30


def _cvxpy_reference(dyn, cost, x0, N):
    X, U = cp.Variable((N + 1, dyn.nx)), cp.Variable((N, dyn.nu))
    J = cp.sum_squares((X[N] - cost.target) @ np.diag(np.sqrt(cost.q_terminal)))
    J += cost.dt * cp.sum_squares((X[:N] - cost.target) @ np.diag(np.sqrt(cost.q)))
    J += 0.5 * cost.dt * cp.sum_squares(U @ np.diag(np.sqrt(cost.r)))
    cons = [X[0] == x0, X[1:] == X[:N] @ dyn.A.T + U @ dyn.B.T, U >= dyn.u_min]
    prob = cp.Problem(cp.Minimize(J), cons)
    prob.solve(solver=cp.CLARABEL, canon_backend=cp.SCIPY_CANON_BACKEND)
    return U.value, prob.value


@pytest.mark.parametrize("u_min", [-1e6, 0.0])
def test_ilqg_solves_the_linear_quadratic_problem(u_min):
    dyn, cost, x0, N = _lq_problem(u_min)
    sol = ilqg(dyn, cost, x0, np.zeros((N, 2)), IlqgSettings(max_iter=50))
    U_ref, J_ref = _cvxpy_reference(dyn, cost, x0, N)
    if u_min == 0.0:
        assert (U_ref < -1e-6).sum() == 0 and (np.abs(U_ref) < 1e-6).sum() > 3  # the bound is active
    # same convex QP: cost to solver accuracy (~1e-8 relative), controls to ~1e-5 of their scale
    assert sol.cost == pytest.approx(J_ref, rel=1e-6)
    np.testing.assert_allclose(sol.U, U_ref, atol=1e-4 * np.abs(U_ref).max())
    assert sol.converged and np.all(sol.U >= u_min)
    assert all(b <= a + 1e-9 for a, b in zip(sol.costs, sol.costs[1:]))  # monotone decrease


@pytest.fixture(scope="module")
def tap():
    fin = TendonFinger()
    th0 = np.array([5 * np.pi / 6, np.pi / 2, np.pi / 10])
    thT = np.array([7 * np.pi / 6, np.pi / 4, np.pi / 12])
    eta = np.concatenate([thT, np.zeros(10)])
    # SPEC §3 iLQG weights
    cost = QuadraticCost(
        q=np.r_[6e4, 1e2, 6.0075e4, 0.1, 0.1, 14, np.zeros(7)],
        q_terminal=np.r_[6.8e4, 1.23e4, 5.04e4, 0, 10, 50, np.zeros(7)],
        r=2 * np.ones(7),
        target=eta,
        dt=0.01,
    )
    x0 = np.concatenate([th0, np.zeros(10)])
    sol = ilqg(DiscreteFinger(fin, 0.01), cost, x0, np.zeros((42, 7)))
    return fin, cost, x0, thT, sol


def test_ilqg_reaches_the_tap_target_within_bounds(tap):
    fin, _, _, thT, sol = tap
    assert sol.converged
    assert np.abs(sol.X[-1, :3] - thT).max() < 0.01  # deterministic nominal reaches the target
    assert np.all(sol.U >= fin.u_min) and np.all(sol.U <= fin.u_max)
    assert (sol.U < 1e-9).any()  # u >= 0 is active somewhere: the box QP, not an unconstrained solve
    # no clipping needed afterwards: the backward pass's last step keeps U + kff inside the box
    assert np.all(sol.U + sol.kff >= fin.u_min - 1e-9) and np.all(sol.U + sol.kff <= fin.u_max + 1e-9)


def test_ilqg_feedback_reduces_the_spread_under_noise(tap):
    fin, _, x0, _, sol = tap
    rng = np.random.default_rng(7)
    closed = simulate(
        fin, np.tile(x0, (64, 1)), lambda t, x: sol.command(round(t / 0.01), x, fin.u_min, fin.u_max), 42, 0.01, rng
    )
    rng = np.random.default_rng(7)
    opened = simulate(fin, np.tile(x0, (64, 1)), lambda t, x: sol.U[round(t / 0.01)], 42, 0.01, rng)
    sd_closed = closed.X[-1, :, :3].std(0)
    sd_open = opened.X[-1, :, :3].std(0)
    assert np.all(sd_closed < 0.5 * sd_open)
