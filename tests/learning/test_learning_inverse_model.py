"""Inverse-model ILC: the (1 - gamma) contraction on the exact model, and monotone convergence under a 20 % gain
error for gamma below the stated bound 2 / (1 + delta) (and growth above it)."""

from __future__ import annotations

import numpy as np
import pytest
from _support import simulate_state_space

from ilcframe.learning._validate import LearningInputError
from ilcframe.learning.inverse_model import (
    InverseModelILC,
    error_iteration_matrix,
    inverse_model_step,
    monotone_gamma_bound,
)
from ilcframe.learning.lifted import lifted_matrix

MIMO = (
    np.array([[0.5, 0.1, 0.0], [0.0, 0.3, 0.1], [0.05, 0.0, 0.4]]),
    np.array([[1.0, 0.2], [0.1, 1.0], [0.3, 0.3]]),
    np.array([[1.0, 0.0, 0.2], [0.0, 1.0, 0.1]]),
)
N = 40


def outputs(A, B, C, u):
    """y(1..N) by the loop of tests/_support (x(0) = 0), aligned with the shifted lifted model."""
    return simulate_state_space(A, B, C, np.vstack([u, np.zeros((1, u.shape[1]))]))[1:]


def ref() -> np.ndarray:
    t = np.arange(1, N + 1) / N
    return np.column_stack([np.sin(2 * np.pi * t), t**2])


@pytest.mark.parametrize("gamma", [0.4, 1.0, 1.8])
def test_exact_model_contracts_by_one_minus_gamma(gamma):
    # closed form e_k = (1 - gamma)^k e_0; reference: loop simulation; tolerance 1e-9 relative to ||e_0||
    A, B, C = MIMO
    G = lifted_matrix(A, B, C, None, N, relative_degree_shift=1)
    ilc = InverseModelILC(G, gamma)
    r = ref()
    u = np.zeros((N, 2))
    e0 = r - outputs(A, B, C, u)
    e = e0
    for k in range(1, 8):
        u = ilc.update(u, e)
        e = r - outputs(A, B, C, u)
        np.testing.assert_allclose(e, (1 - gamma) ** k * e0, rtol=0, atol=1e-9 * np.linalg.norm(e0))


def run_trials(G_true, G_hat, gamma, r, n_trials):
    u = np.zeros(G_hat.shape[1])
    norms = []
    for _ in range(n_trials):
        e = r - G_true @ u
        norms.append(np.linalg.norm(e))
        u = inverse_model_step(u, e, G_hat, gamma)
    return np.array(norms)


@pytest.mark.parametrize("delta", [0.2, -0.2])
def test_twenty_percent_gain_error_bound(delta):
    # true plant (1 + delta) G_hat: bound 2/(1+delta) (closed form, 1e-10); factor |1 - gamma(1+delta)| exactly
    A, B, C = MIMO
    G_hat = lifted_matrix(A, B, C, None, N, relative_degree_shift=1)
    G = (1 + delta) * G_hat
    assert monotone_gamma_bound(G, G_hat) == pytest.approx(2 / (1 + delta), rel=1e-10)
    r = ref().reshape(-1)
    # the bound for the whole uncertainty set |delta| <= 0.2 is 2 / 1.2 = 5/3; 1.6 lies below it
    norms = run_trials(G, G_hat, 1.6, r, 15)  # 0.28^15 ~ 5e-9: stays above rounding
    factor = abs(1 - 1.6 * (1 + delta))
    np.testing.assert_allclose(norms[1:] / norms[:-1], factor, rtol=1e-8)
    assert np.all(np.diff(norms) < 0)
    if delta > 0:  # gamma = 1.7 > 5/3: |1 - 1.7 * 1.2| = 1.04, the error grows every trial
        grow = run_trials(G, G_hat, 1.7, r, 40)
        assert np.all(np.diff(grow) > 0)
        assert np.linalg.norm(error_iteration_matrix(G, G_hat, 1.7), 2) > 1


def test_dynamic_model_error_converges_monotonically_below_the_sufficient_bound():
    # true: 20 % more gain and a slower pole (0.85 vs 0.8); bound 2 mu / s^2 (module docstring)
    n = 80
    G_hat = lifted_matrix([[0.8]], [[1.0]], [[1.0]], None, n, relative_degree_shift=1)
    G = lifted_matrix([[0.85]], [[1.2]], [[1.0]], None, n, relative_degree_shift=1)
    bound = monotone_gamma_bound(G, G_hat)
    assert 0 < bound < 2 / 1.2
    gamma = 0.95 * bound
    assert np.linalg.norm(error_iteration_matrix(G, G_hat, gamma), 2) < 1
    rng = np.random.default_rng(5)
    norms = run_trials(G, G_hat, gamma, rng.standard_normal(n), 60)
    assert np.all(np.diff(norms) <= 1e-13 * norms[0])  # strict decrease down to rounding (~1e-15 here)
    assert norms[-1] < 1e-12 * norms[0]


def test_regularised_model_and_refusals():
    A, B, C = MIMO
    G_hat = lifted_matrix(A, B, C, None, 6, relative_degree_shift=1)
    rng = np.random.default_rng(1)
    u, e = rng.standard_normal((6, 2)), rng.standard_normal((6, 2))
    lam = 1e-3
    ref_inv = np.linalg.solve(G_hat.T @ G_hat + lam * np.eye(12), G_hat.T)
    np.testing.assert_allclose(
        inverse_model_step(u, e, G_hat, 0.5, lam=lam), u + 0.5 * (ref_inv @ e.reshape(-1)).reshape(6, 2),
        rtol=1e-10, atol=1e-12,
    )
    with pytest.raises(LearningInputError, match="gamma"):
        InverseModelILC(G_hat, 0.0)
    with pytest.raises(LearningInputError, match="ill-conditioned"):
        InverseModelILC(lifted_matrix(A, B, C, None, 6, relative_degree_shift=0), 0.5)  # singular, unshifted
