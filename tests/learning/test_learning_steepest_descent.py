"""Steepest-descent lifted ILC: the gradient against finite differences, monotone decrease for both step rules
on a random stable plant, and divergence beyond 2 / s_max^2."""

from __future__ import annotations

import numpy as np
import pytest

from ilcframe.learning._validate import LearningInputError
from ilcframe.learning.lifted import lifted_matrix
from ilcframe.learning.steepest_descent import (
    cost_gradient,
    max_fixed_step,
    optimal_step,
    steepest_descent_step,
)

N = 30


def random_stable_plant(seed: int, n_x: int = 4, m: int = 2, p: int = 2):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n_x, n_x))
    A *= 0.8 / np.abs(np.linalg.eigvals(A)).max()  # spectral radius 0.8
    return A, rng.standard_normal((n_x, m)), rng.standard_normal((p, n_x)), rng


def test_gradient_equals_central_finite_differences():
    # reference: central differences of E(u) = 1/2 ||r - G u||^2, step 1e-6; tolerance 1e-7 relative
    A, B, C, rng = random_stable_plant(0)
    G = lifted_matrix(A, B, C, None, N, relative_degree_shift=1)
    r = rng.standard_normal(2 * N)
    u = rng.standard_normal(2 * N)

    def E(v):
        return 0.5 * np.sum((r - G @ v) ** 2)

    h = 1e-6
    fd = np.array([(E(u + h * d) - E(u - h * d)) / (2 * h) for d in np.eye(2 * N)])
    grad = cost_gradient(G, r - G @ u)
    np.testing.assert_allclose(grad, fd, rtol=0, atol=1e-7 * np.abs(fd).max())


def run(G, r, beta, n_trials):
    u = np.zeros((N, 2))
    norms = []
    for _ in range(n_trials):
        e = (r - G @ u.reshape(-1)).reshape(N, 2)
        norms.append(np.linalg.norm(e))
        u = steepest_descent_step(u, e, G, beta)
    return np.array(norms)


@pytest.mark.parametrize("rule", ["fixed", "optimal"])
def test_monotone_decrease_for_both_step_rules(rule):
    # strict decrease of ||e_k||_2 every trial (no tolerance needed: far from rounding over 100 trials)
    A, B, C, rng = random_stable_plant(1)
    G = lifted_matrix(A, B, C, None, N, relative_degree_shift=1)
    r = rng.standard_normal(2 * N)
    beta = 0.9 * max_fixed_step(G) if rule == "fixed" else "optimal"
    norms = run(G, r, beta, 100)
    assert np.all(np.diff(norms) < 0)
    assert norms[-1] < 0.9 * norms[0]


def test_optimal_step_is_the_exact_line_search():
    # reference: a dense grid search of ||e - beta G G^T e|| over beta in [0, 2 beta*]; tolerance: grid spacing
    A, B, C, rng = random_stable_plant(2)
    G = lifted_matrix(A, B, C, None, N, relative_degree_shift=1)
    e = rng.standard_normal(2 * N)
    d = G @ G.T @ e
    beta_star = optimal_step(G, e)
    grid = np.linspace(0, 2 * beta_star, 20001)
    best = grid[np.argmin([np.linalg.norm(e - b * d) for b in grid])]
    assert best == pytest.approx(beta_star, abs=2 * grid[1])


def test_step_beyond_the_bound_diverges():
    # beta = 1.1 * 2/s_max^2: |1 - beta s_max^2| = 1.2 on the top singular direction, so ||e_k|| grows
    A, B, C, rng = random_stable_plant(3)
    G = lifted_matrix(A, B, C, None, N, relative_degree_shift=1)
    r = rng.standard_normal(2 * N)
    norms = run(G, r, 1.1 * max_fixed_step(G), 200)
    assert norms[-1] > 1e3 * norms[0]
    assert np.all(np.diff(norms[-50:]) > 0)  # once the top direction dominates, growth every trial
    # just inside the bound it still decreases monotonically
    assert np.all(np.diff(run(G, r, 0.99 * max_fixed_step(G), 200)) <= 1e-12 * np.linalg.norm(r))


def test_refusals():
    G = np.eye(4)
    with pytest.raises(LearningInputError, match="beta"):
        steepest_descent_step(np.zeros(4), np.ones(4), G, -1.0)
    with pytest.raises(LearningInputError, match="optimal"):
        steepest_descent_step(np.zeros(4), np.ones(4), G, "best")
    with pytest.raises(LearningInputError, match="zero"):
        max_fixed_step(np.zeros((4, 4)))
    assert optimal_step(G, np.zeros(4)) == 0.0
