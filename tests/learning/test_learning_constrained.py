"""Constrained norm-optimal ILC (Clarabel, dense and state-space forms): against the same QP written in cvxpy,
against the closed form when no bound binds, binding input and rate bounds respected, and updates that are pure
functions of their arguments (a fresh instance is bit-identical)."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
from _support import impulse_lifted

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
    # tolerance 1e-5 absolute on inputs of size ~1 (both interior-point solves at gap/feasibility tol <= 1e-10)
    G, Qe, S, R, u_k, e_k = problem(2, with_r)
    lo, hi, rate = np.array([-0.8, -0.5]), np.array([0.6, 0.9]), 0.4
    ours = ConstrainedILC(G, Qe, S, R, n_inputs=2, lo=lo, hi=hi, rate=rate).update(u_k, e_k)
    ref = cvxpy_reference(G, Qe, S, R, u_k, e_k, lo, hi, rate)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-5)
    unconstrained = NormOptimalILC(G, Qe, S, R).update(u_k, e_k)
    assert np.abs(unconstrained - ours).max() > 1e-2  # the bounds do bind here
    # bounds respected to the solver's feasibility tolerance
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


def test_reused_solver_campaign_follows_cvxpy_trial_by_trial():
    # 6 trials on the model with the solver object reused (set up once); each trial against cvxpy, 1e-5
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


# ---- the state-space form, and purity -------------------------------------------------------------------------


def ss_problem(seed, n=40):
    rng = np.random.default_rng(seed)
    e_k = np.column_stack([3 * np.sin(np.linspace(0, 2 * np.pi, n)), 2 * np.sign(np.sin(np.linspace(0, 6, n)))])
    return impulse_lifted(*MIMO, None, n, 1), rng.uniform(0.5, 2.0, 2 * n), rng.uniform(0.05, 0.3, 2 * n), \
        0.1 * rng.standard_normal((n, 2)), e_k + 0.1 * rng.standard_normal((n, 2))


@pytest.mark.parametrize(("with_r", "block_length"), [(False, None), (True, 1), (False, 7), (True, 64)])
def test_state_space_form_matches_cvxpy_with_binding_bounds_and_rates(with_r, block_length):
    # reference: the QP in u written in cvxpy on G simulated impulse by impulse (no code shared with the condensed
    # form), solved by Clarabel at tol 1e-10. Agreement to 1e-7 absolute on inputs of size ~1: both are interior-
    # point solutions at gap/feasibility tolerances ~1e-10 on an objective of size ~400 (differences <= 2e-9
    # seen); time-varying per-sample bounds, a per-channel rate bound; both kinds bind.
    n = 40
    G, qe, s, u_k, e_k = ss_problem(12, n)
    R = np.full(2 * n, 0.02) if with_r else None
    t = np.arange(n)[:, None]
    hi = np.where(t < n // 2, 0.9, 0.6) * np.ones((1, 2))
    lo = -np.array([0.7, 1.0])
    rate = np.array([0.15, 0.25])
    ilc = ConstrainedILC(None, qe, s, R, lo=lo, hi=hi, rate=rate, state_space=(*MIMO, None), shift=1, n_samples=n,
                         block_length=block_length)
    assert ilc.form == "state_space"
    ours = ilc.update(u_k, e_k)
    ref = cvxpy_reference(G, np.diag(qe), np.diag(s), None if R is None else np.diag(R), u_k, e_k, lo, hi,
                          np.tile(rate, n - 1))
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-7)
    at_bound = np.isclose(ours, hi, atol=1e-7) | np.isclose(ours, lo, atol=1e-7)
    at_rate = np.isclose(np.abs(np.diff(ours, axis=0)), rate, atol=1e-7)
    assert at_bound.sum() >= 5 and at_rate.sum() >= 5  # both kinds bind
    assert np.all(ours <= hi + 1e-8) and np.all(ours >= lo - 1e-8)
    assert np.all(np.abs(np.diff(ours, axis=0)) <= rate + 1e-8)
    # the dense form (on the same G) solves the same QP: 1e-7 (two interior-point solutions, ~1e-10 seen)
    dense = ConstrainedILC(G, qe, s, R, n_inputs=2, lo=lo, hi=hi, rate=rate)
    np.testing.assert_allclose(dense.update(u_k, e_k), ours, rtol=0, atol=1e-7)


def test_state_space_form_without_binding_bounds_is_the_closed_form():
    # no bound binds: the QP minimiser is the closed-form update, here the dense normal equations; 1e-7 absolute
    n = 30
    G, qe, s, u_k, e_k = ss_problem(13, n)
    H = G.T @ np.diag(qe) @ G + np.diag(s)
    closed = u_k + np.linalg.solve(H, G.T @ (qe * e_k.reshape(-1))).reshape(n, 2)
    wide = 10 * np.abs(closed).max()
    ilc = ConstrainedILC(None, qe, s, lo=-wide, hi=wide, rate=2 * wide, state_space=(*MIMO, None), shift=1,
                         n_samples=n)
    np.testing.assert_allclose(ilc.update(u_k, e_k), closed, rtol=0, atol=1e-7)


@pytest.mark.parametrize("form", ["dense", "state_space"])
def test_a_fresh_instance_returns_bit_identical_updates(form):
    # instance A runs updates 1..5 of a campaign on a mismatched, noisy plant (bounds and rates binding); a fresh
    # instance B, as a resumed campaign builds it, runs only update 5 on A's (u_5, e_5): np.array_equal
    A, B, C = MIMO
    n = 40
    kw = {"lo": -0.5, "hi": 0.5, "rate": 0.1}

    def make():
        if form == "dense":
            return ConstrainedILC(impulse_lifted(A, B, C, None, n, 1), 1.0, 0.05, 0.001, n_inputs=2, **kw)
        return ConstrainedILC(None, 1.0, 0.05, 0.001, state_space=(A, B, C, None), shift=1, n_samples=n, **kw)

    rng = np.random.default_rng(14)
    G_true = impulse_lifted(0.97 * A, 1.05 * B, C, None, n, 1)
    r = np.column_stack([np.sin(np.linspace(0, 2 * np.pi, n)), np.sign(np.sin(np.linspace(0, 9, n)))])
    a = make()
    u, records = np.zeros((n, 2)), []
    for _ in range(5):
        e = r - (G_true @ u.reshape(-1)).reshape(n, 2) + 1e-3 * rng.standard_normal((n, 2))
        records.append((u, e))
        u = a.update(u, e)
    assert np.isclose(np.abs(u), 0.5, atol=1e-7).sum() >= 5  # bounds bind
    assert np.isclose(np.abs(np.diff(u, axis=0)), 0.1, atol=1e-7).sum() >= 5  # and rates
    assert np.array_equal(make().update(*records[-1]), u)


def test_state_space_refusals():
    n = 10
    ss = (*MIMO, None)
    with pytest.raises(LearningInputError, match="needs n_samples"):
        ConstrainedILC(None, 1.0, 0.1, state_space=ss, shift=1)
    with pytest.raises(LearningInputError, match="n_inputs = 3"):
        ConstrainedILC(None, 1.0, 0.1, n_inputs=3, state_space=ss, shift=1, n_samples=n)
    with pytest.raises(LearningInputError, match="presolve_enable"):
        ConstrainedILC(None, 1.0, 0.1, state_space=ss, shift=1, n_samples=n, presolve_enable=True)
    with pytest.raises(LearningInputError, match="not a Clarabel setting"):
        ConstrainedILC(None, 1.0, 0.1, state_space=ss, shift=1, n_samples=n, eps_abs=1e-3)
    with pytest.raises(LearningInputError, match="positive definite"):
        ConstrainedILC(None, 1.0, 0.0, state_space=ss, shift=1, n_samples=n)
    with pytest.raises(LearningInputError, match="disagree"):
        ConstrainedILC(impulse_lifted(MIMO[0], MIMO[1], MIMO[2], None, n, 0), 1.0, 0.1, state_space=ss, shift=1)
    with pytest.raises(LearningInputError, match="shift is read only with state_space"):
        ConstrainedILC(impulse_lifted(*MIMO, None, n, 1), 1.0, 0.1, n_inputs=2, shift=1)
    ilc = ConstrainedILC(None, 1.0, 0.1, state_space=ss, shift=1, n_samples=n, lo=-1.0, hi=1.0)
    with pytest.raises(LearningInputError, match="need G of shape"):
        ilc.update(np.zeros((n + 1, 2)), np.zeros((n + 1, 2)))


def test_a_stalled_solve_is_repeated_at_clarabels_default_tolerances(monkeypatch):
    # A badly scaled plant (the hand's inverse inertias) can end the tight solve in InsufficientProgress: the update
    # then solves the same QP at RELAXED_TOLERANCES (a solver of its own), and says so in last_info.
    from types import SimpleNamespace

    from ilcframe.learning import constrained

    n = 40
    h = 0.1 * 0.9 ** np.arange(n)
    G = np.array([[h[i - j] if i >= j else 0.0 for j in range(n)] for i in range(n)])
    e = np.sin(np.linspace(0.0, 3.0, n))
    reference = constrained.ConstrainedILC(G, 1.0, 1e-3, lo=-0.5, hi=0.5, **constrained.RELAXED_TOLERANCES)
    expected = reference.update(np.zeros(n), e)

    ilc = constrained.ConstrainedILC(G, 1.0, 1e-3, lo=-0.5, hi=0.5)
    real_solve = constrained.ConstrainedILC._solve

    def stalling_tight_solve(self, solver, q, b):
        if solver is self._solver:
            return SimpleNamespace(status="InsufficientProgress", iterations=2, solve_time=0.0, obj_val=0.0, x=[])
        return real_solve(self, solver, q, b)

    monkeypatch.setattr(constrained.ConstrainedILC, "_solve", stalling_tight_solve)
    got = ilc.update(np.zeros(n), e)
    assert ilc.last_info.relaxed and ilc.last_info.status == "Solved"
    assert np.array_equal(got, expected)  # the same QP, the same settings: the same numbers


def test_the_state_space_form_is_solved_by_piqp_and_falls_back_to_clarabel():
    # PIQP solves the state-space QP (the input bounds as variable bounds); where it does not, Clarabel gets the
    # same QP: bounds that jump by more than the rate allows are infeasible for both, and the error says so.
    A, B, C = MIMO
    n = 30
    lo, hi = -0.5 * np.ones((n, 2)), 0.5 * np.ones((n, 2))
    ilc = ConstrainedILC(None, 1.0, 0.05, lo=lo, hi=hi, rate=0.2, state_space=(A, B, C, None), shift=1, n_samples=n)
    rng = np.random.default_rng(3)
    ilc.update(np.zeros((n, 2)), rng.standard_normal((n, 2)))
    assert ilc.last_info.solver == "piqp" and ilc.last_info.status == "PIQP_SOLVED"

    lo_jump = np.zeros((n, 2))
    lo_jump[n // 2:] = 1.0
    infeasible = ConstrainedILC(None, 1.0, 0.05, lo=lo_jump, hi=lo_jump + 0.01, rate=0.1,
                                state_space=(A, B, C, None), shift=1, n_samples=n)
    with pytest.raises(LearningInputError, match="Clarabel status 'PrimalInfeasible'"):
        infeasible.update(np.zeros((n, 2)), rng.standard_normal((n, 2)))
    assert infeasible.last_info.solver == "clarabel"
