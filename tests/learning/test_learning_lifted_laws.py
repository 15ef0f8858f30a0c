"""The registry's model-based laws (ilcframe.learning.lifted_laws) on whole trial records, against references that
share none of their code: the closed-form error contraction of the exact inverse, a plain line-search step, and a
cvxpy QP of the constrained update."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from ilcframe.errors import ConfigError
from ilcframe.learning.registry import PlantModel, build_learner
from ilcframe.signals import TrialRecord

N, A_POLE, B_GAIN, DT = 60, 0.9, 0.1, 0.01


def _lifted() -> np.ndarray:
    """u(0..N-2) -> y(1..N-1) of y(t+1) = a y(t) + b u(t): h_j = b a^j below the diagonal, built by a loop."""
    G = np.zeros((N - 1, N - 1))
    for i in range(N - 1):
        for j in range(i + 1):
            G[i, j] = B_GAIN * A_POLE ** (i - j)
    return G


def _plant(realisation: bool = False) -> PlantModel:
    ss = (np.array([[A_POLE]]), np.array([[B_GAIN]]), np.eye(1), np.zeros((1, 1))) if realisation else None
    return PlantModel(n_samples=N, n_inputs=1, dt=DT, lifted=_lifted, shift=1, state_space=ss)


def _error(u: np.ndarray, r: np.ndarray) -> np.ndarray:
    y = np.zeros(N)
    for t in range(N - 1):
        y[t + 1] = A_POLE * y[t] + B_GAIN * u[t, 0]
    return (r - y)[:, None]


def _record(e: np.ndarray) -> TrialRecord:
    return TrialRecord(t=np.arange(N) * DT, signals={"error": e}, metrics={})


R = np.sin(np.linspace(0, np.pi, N)) ** 2


def test_the_exact_inverse_contracts_the_error_by_one_minus_gamma_every_trial():
    # regularisation 0, no Q: e_{k+1} = (1 - gamma) e_k on the model exactly (rounding: 1e-9 relative)
    learner = build_learner({"name": "inverse_model", "gamma": 0.6, "regularisation": 0.0,
                             "q_filter": {"cutoff_hz": None}}, _plant())
    memory = learner.initial()
    e_prev = _error(memory["feedforward"], R)
    for k in range(1, 4):
        memory = learner.update(memory, _record(e_prev), k)
        e = _error(memory["feedforward"], R)
        np.testing.assert_allclose(e[1:], 0.4 * e_prev[1:], rtol=1e-9, atol=1e-12)
        e_prev = e


def test_steepest_descent_takes_the_line_search_step_of_a_plain_computation():
    learner = build_learner({"name": "steepest_descent", "q_filter": {"cutoff_hz": None}}, _plant())
    G = _lifted()
    u = learner.initial()["feedforward"]
    e = _error(u, R)
    g = G.T @ e[1:, 0]
    beta = (g @ g) / ((G @ g) @ (G @ g))
    nxt = learner.update({"feedforward": u}, _record(e), 1)["feedforward"]
    np.testing.assert_allclose(nxt[:-1, 0], beta * g, rtol=1e-10)
    assert nxt[-1, 0] == pytest.approx(nxt[-2, 0], rel=1e-12)  # the tail continues the window's last change
    assert np.linalg.norm(_error(nxt, R)[1:]) < np.linalg.norm(e[1:])


@pytest.mark.parametrize("realisation", [False, True], ids=["dense", "state_space"])
def test_the_constrained_law_solves_the_bounded_qp_of_cvxpy(realisation):
    u_max, rate_max, s = 1.0, 20.0, 1e-3  # the unbounded update asks for ~10: both bounds bind
    learner = build_learner({"name": "constrained", "s": s, "u_min": -u_max, "u_max": u_max,
                             "rate_max": rate_max}, _plant(realisation))
    u0 = learner.initial()["feedforward"]
    e0 = _error(u0, R)
    u1 = learner.update({"feedforward": u0}, _record(e0), 1)["feedforward"]

    G, n = _lifted(), N - 1
    x = cp.Variable(n)
    cost = cp.sum_squares(e0[1:, 0] - G @ (x - u0[:n, 0])) + s * cp.sum_squares(x - u0[:n, 0])
    cp.Problem(cp.Minimize(cost), [cp.abs(x) <= u_max, cp.abs(cp.diff(x)) <= rate_max * DT]).solve(
        solver=cp.CLARABEL, tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11)
    # 1e-6 absolute on inputs of size 1: both interior-point solves stop at ~1e-10 duality gaps
    np.testing.assert_allclose(u1[:n, 0], x.value, atol=1e-6)
    assert np.max(np.abs(u1)) <= u_max + 1e-7 and np.max(np.abs(np.diff(u1[:, 0]))) <= rate_max * DT + 1e-7
    assert np.isclose(np.max(np.abs(u1)), u_max, atol=1e-6)  # the bound binds
    assert np.isclose(np.max(np.abs(np.diff(u1[:, 0]))), rate_max * DT, atol=1e-6)  # and so does the rate
    assert u1[-1, 0] == u1[-2, 0]  # the input that reaches no sample holds, inside the bounds


def test_the_constrained_laws_bounds_are_checked_naming_the_key():
    with pytest.raises(ConfigError, match=r"'learner.u_max': must be above u_min"):
        build_learner({"name": "constrained", "u_min": 1.0, "u_max": -1.0}, _plant())
    with pytest.raises(ConfigError, match=r"'learner.q_filter': is not a key of learner 'constrained'"):
        build_learner({"name": "constrained", "q_filter": {"cutoff_hz": 5.0}}, _plant())


def test_a_model_based_law_names_what_the_plant_lacks():
    only_linearised = PlantModel(n_samples=N, n_inputs=1, dt=DT, shift=1, linearised=lambda x: _lifted())
    with pytest.raises(ConfigError, match=r"'learner.name': steepest_descent works on the plant's lifted model G"):
        build_learner({"name": "steepest_descent"}, only_linearised)
    zero = PlantModel(n_samples=N, n_inputs=1, dt=DT, shift=1, lifted=np.zeros((N - 1, N - 1)))
    with pytest.raises(ConfigError, match=r"'learner.name': the plant's lifted model is zero"):
        build_learner({"name": "inverse_model"}, zero)
    singular = PlantModel(n_samples=N, n_inputs=1, dt=DT, shift=1, lifted=np.tril(np.ones((N - 1, N - 1)), -1))
    with pytest.raises(ConfigError, match=r"'learner.regularisation': 0.0 leaves the lifted inverse unusable"):
        build_learner({"name": "inverse_model", "regularisation": 0.0}, singular)
