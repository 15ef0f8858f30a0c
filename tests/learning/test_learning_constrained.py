"""Constrained norm-optimal ILC (OSQP): against the same QP in cvxpy solved by Clarabel, against the closed form
when no bound binds, and binding input and rate bounds respected."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from ilcframe.learning._validate import LearningInputError
from ilcframe.learning.constrained import ConstrainedILC, constrained_qp_data
from ilcframe.learning.lifted import lifted_matrix
from ilcframe.learning.norm_optimal import NormOptimalILC

MIMO = (
    np.array([[0.5, 0.1, 0.0], [0.0, 0.3, 0.1], [0.05, 0.0, 0.4]]),
    np.array([[1.0, 0.2], [0.1, 1.0], [0.3, 0.3]]),
    np.array([[1.0, 0.0, 0.2], [0.0, 1.0, 0.1]]),
)
N = 12


def cvxpy_reference(G, Qe, S, R, u_k, e_k, lo, hi, rate):
    """The same QP written out in cvxpy (independent of constrained.py's matrices), solved by CLARABEL."""
    n, m = u_k.shape
    x = cp.Variable(n * m)  # time-first lifted: x[t m + c] = u(t)_c
    du = x - u_k.reshape(-1)
    e_next = e_k.reshape(-1) - G @ du
    cost = cp.quad_form(e_next, Qe) + cp.quad_form(du, S)
    if R is not None:
        cost = cost + cp.quad_form(x, R)
    cons = []
    if lo is not None:
        cons.append(x >= np.broadcast_to(lo, (n, m)).reshape(-1))
    if hi is not None:
        cons.append(x <= np.broadcast_to(hi, (n, m)).reshape(-1))
    if rate is not None:
        cons.append(cp.abs(x[m:] - x[:-m]) <= rate)
    cp.Problem(cp.Minimize(cost), cons).solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10,
                                              tol_feas=1e-10)
    return x.value.reshape(n, m)


def problem(seed, with_r=False):
    rng = np.random.default_rng(seed)
    G = lifted_matrix(*MIMO, None, N, relative_degree_shift=1)
    X = rng.standard_normal((2 * N, 2 * N))
    Qe = X @ X.T / (2 * N) + 0.5 * np.eye(2 * N)
    S = np.diag(rng.uniform(0.05, 0.5, 2 * N))
    R = np.diag(rng.uniform(0.01, 0.1, 2 * N)) if with_r else None
    return G, Qe, S, R, rng.standard_normal((N, 2)), rng.standard_normal((N, 2))


@pytest.mark.parametrize("with_r", [False, True])
def test_matches_cvxpy_clarabel_with_binding_bounds(with_r):
    # tolerance 1e-5 absolute on inputs of size ~1 (OSQP eps 1e-9 + polish; Clarabel tol 1e-10)
    G, Qe, S, R, u_k, e_k = problem(2, with_r)
    lo, hi, rate = np.array([-0.8, -0.5]), np.array([0.6, 0.9]), 0.4
    ours = ConstrainedILC(G, Qe, S, R, n_inputs=2, lo=lo, hi=hi, rate=rate).update(u_k, e_k)
    ref = cvxpy_reference(G, Qe, S, R, u_k, e_k, lo, hi, rate)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-5)
    unconstrained = NormOptimalILC(G, Qe, S, R).update(u_k, e_k)
    assert np.abs(unconstrained - ours).max() > 1e-2  # the bounds do bind here
    # bounds respected to OSQP's feasibility tolerance
    assert np.all(ours >= lo - 1e-7) and np.all(ours <= hi + 1e-7)
    assert np.abs(np.diff(ours, axis=0)).max() <= rate + 1e-7
    assert np.any(np.isclose(ours, lo, atol=1e-7) | np.isclose(ours, hi, atol=1e-7))


@pytest.mark.parametrize("with_r", [False, True])
def test_non_binding_bounds_give_the_closed_form_update(with_r):
    # reference: norm_optimal.NormOptimalILC (Cholesky closed form); tolerance 1e-7 absolute
    G, Qe, S, R, u_k, e_k = problem(4, with_r)
    closed = NormOptimalILC(G, Qe, S, R).update(u_k, e_k)
    wide = 10 * np.abs(closed).max()
    ilc = ConstrainedILC(G, Qe, S, R, n_inputs=2, lo=-wide, hi=wide, rate=2 * wide)
    np.testing.assert_allclose(ilc.update(u_k, e_k), closed, rtol=0, atol=1e-7)
    np.testing.assert_allclose(ConstrainedILC(G, Qe, S, R, n_inputs=2).update(u_k, e_k), closed, atol=1e-7)


def test_warm_started_campaign_follows_cvxpy_trial_by_trial():
    # 6 trials on the model with the solver object reused (warm start); each trial against cvxpy, 1e-5
    G, Qe, S, _, _, _ = problem(7)
    rng = np.random.default_rng(8)
    r = 2.0 * rng.standard_normal(2 * N)
    lo, hi, rate = -1.0, 1.0, 0.5
    ilc = ConstrainedILC(G, Qe, S, n_inputs=2, lo=lo, hi=hi, rate=rate)
    u = np.zeros((N, 2))
    for _ in range(6):
        e = (r - G @ u.reshape(-1)).reshape(N, 2)
        u_next = ilc.update(u, e)
        np.testing.assert_allclose(u_next, cvxpy_reference(G, Qe, S, None, u, e, lo, hi, rate), atol=1e-5)
        u = u_next
    assert ilc.last_info.iter >= 1


def test_qp_data_objective_equals_the_cost():
    # 1/2 x^T P x + q^T x + c = J(x) for the constant c = J(0): checked at random x to 1e-9 relative
    G, Qe, S, R, u_k, e_k = problem(9, True)
    d = constrained_qp_data(G, Qe, S, R, u_k, e_k)
    rng = np.random.default_rng(10)

    def J(x):
        du, en = x - u_k.reshape(-1), e_k.reshape(-1) - G @ (x - u_k.reshape(-1))
        return en @ Qe @ en + du @ S @ du + x @ R @ x

    c = J(np.zeros(2 * N))
    for _ in range(3):
        x = rng.standard_normal(2 * N)
        assert 0.5 * x @ d.P @ x + d.q @ x + c == pytest.approx(J(x), rel=1e-9)


def test_refusals():
    G, Qe, S, _, u_k, e_k = problem(11)
    with pytest.raises(LearningInputError, match="lo > hi"):
        ConstrainedILC(G, Qe, S, n_inputs=2, lo=1.0, hi=0.0)
    with pytest.raises(LearningInputError, match="rate"):
        ConstrainedILC(G, Qe, S, n_inputs=2, rate=-1.0)
    with pytest.raises(LearningInputError, match="positive definite"):
        ConstrainedILC(G, Qe, 0.0, n_inputs=2)
    # bounds that jump by more than the rate bound allows: infeasible
    lo = np.zeros((N, 2))
    hi = np.zeros((N, 2))
    lo[N // 2:], hi[N // 2:] = 5.0, 5.0
    with pytest.raises(LearningInputError, match="not solved"):
        ConstrainedILC(G, Qe, S, n_inputs=2, lo=lo, hi=hi, rate=0.1).update(u_k, e_k)
