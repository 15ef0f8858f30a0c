"""Projected-Newton box QP against cvxpy (CLARABEL) on random problems, and its special cases."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ilcframe.tendon.box_qp import box_qp


def _random_problem(seed: int, n: int = 7):
    rng = np.random.default_rng(seed)
    L = rng.normal(size=(n, n))
    H = L @ L.T + 0.1 * np.eye(n)
    g = rng.normal(0, 3, n)
    lower = rng.uniform(-2, 0, n)
    upper = lower + rng.uniform(0.1, 3, n)
    return H, g, lower, upper


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_box_qp_matches_cvxpy(seed):
    H, g, lower, upper = _random_problem(seed)
    res = box_qp(H, g, lower, upper)
    x = cp.Variable(g.size)
    prob = cp.Problem(cp.Minimize(0.5 * cp.quad_form(x, cp.psd_wrap(H)) + g @ x), [x >= lower, x <= upper])
    prob.solve(solver=cp.CLARABEL)
    # the interior-point reference stops at ~1e-8 in the objective; with cond(H) up to ~1e3 that leaves ~1e-5 in x
    np.testing.assert_allclose(res.x, x.value, atol=1e-4)
    value = 0.5 * res.x @ H @ res.x + g @ res.x
    assert value <= prob.value + 1e-8
    # KKT of the box QP, independently of any solver: feasible, zero gradient on the free set, signs at bounds
    assert np.all(res.x >= lower) and np.all(res.x <= upper)
    grad = g + H @ res.x
    at_lo, at_hi = res.x <= lower, res.x >= upper
    assert np.all(grad[at_lo] >= -1e-9) and np.all(grad[at_hi] <= 1e-9)
    np.testing.assert_allclose(grad[~at_lo & ~at_hi], 0.0, atol=1e-8)


def test_free_set_factor_and_interior_solution():
    H, g, _, _ = _random_problem(1)
    res = box_qp(H, g, np.full(7, -1e9), np.full(7, 1e9))
    np.testing.assert_allclose(res.x, -np.linalg.solve(H, g), rtol=1e-10)  # unconstrained Newton step
    assert res.free.all() and res.status == "converged"
    np.testing.assert_allclose(res.chol_free @ res.chol_free.T, H, rtol=1e-12)


def test_all_clamped_and_partially_clamped():
    H = np.diag([1.0, 2.0, 3.0])
    res = box_qp(H, np.array([5.0, 5.0, 5.0]), np.zeros(3), np.full(3, 10.0))
    assert res.status == "all_clamped" and not res.free.any() and res.chol_free is None
    np.testing.assert_array_equal(res.x, 0.0)
    res = box_qp(H, np.array([5.0, -4.0, 5.0]), np.zeros(3), np.full(3, 10.0))
    np.testing.assert_allclose(res.x, [0.0, 2.0, 0.0], atol=1e-12)  # analytic: x2 = 4 / 2
    np.testing.assert_array_equal(res.free, [False, True, False])
    np.testing.assert_allclose(res.chol_free, [[np.sqrt(2.0)]])


def test_indefinite_hessian_is_reported():
    res = box_qp(np.diag([1.0, -1.0]), np.array([0.1, 0.1]), -np.ones(2), np.ones(2))
    assert res.status == "not_pd" and not res.ok
