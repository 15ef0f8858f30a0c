"""Heuristic designed-inverse ILC: the lifted inverse of a first-order plant in closed form, the (1 - alpha)^k
contraction, the regularised inverse on a non-minimum-phase plant, and the zero-phase Q-filter in the loop."""

from __future__ import annotations

import numpy as np
import pytest

from ilcframe.learning._validate import LearningInputError
from ilcframe.learning.design import (
    design_learning_matrix,
    heuristic_update,
    lifted_from_tf,
    regularized_inverse,
)
from ilcframe.learning.qfilter import ZeroPhaseLowPass

A_POLE, B_GAIN, N = 0.8, 0.5, 60


def first_order_outputs(u: np.ndarray, a: float = A_POLE, b: float = B_GAIN) -> np.ndarray:
    """y(1..N) of y(t+1) = a y(t) + b u(t), y(0) = 0: a plain loop, the reference for the lifted model."""
    y, out = 0.0, []
    for ut in u:
        y = a * y + b * ut
        out.append(y)
    return np.array(out)


def reference() -> np.ndarray:
    t = np.arange(1, N + 1)
    return np.sin(2 * np.pi * t / N) + 0.3 * np.sin(6 * np.pi * t / N)


def test_lifted_from_tf_and_exact_inverse_closed_form():
    # H(z) = b / (z - a), shifted: G[i, j] = b a^(i-j) (i >= j); G^-1 = (1/b) I - (a/b) S_sub (bidiagonal)
    G = lifted_from_tf([B_GAIN], [1.0, -A_POLE], N, relative_degree_shift=1)
    i, j = np.indices((N, N))
    closed = np.where(i >= j, B_GAIN * A_POLE ** np.clip(i - j, 0, None), 0.0)
    np.testing.assert_allclose(G, closed, rtol=0, atol=1e-14)
    inv_closed = np.eye(N) / B_GAIN - A_POLE / B_GAIN * np.eye(N, k=-1)
    np.testing.assert_allclose(regularized_inverse(G), inv_closed, rtol=0, atol=1e-10)


def test_alpha_one_removes_the_error_in_one_trial():
    # reference: the loop simulation; tolerance 1e-10 (rounding of an exact inverse with cond ~ 20)
    G = lifted_from_tf([B_GAIN], [1.0, -A_POLE], N, relative_degree_shift=1)
    r = reference()
    u0 = np.zeros(N)
    e0 = r - first_order_outputs(u0)
    u1 = heuristic_update(u0, e0, G, design_learning_matrix(G, 1.0))
    assert np.abs(r - first_order_outputs(u1)).max() < 1e-10


@pytest.mark.parametrize("alpha", [0.3, 0.7, 1.5])
def test_error_decays_as_one_minus_alpha_to_the_k(alpha):
    # closed form e_k = (1 - alpha)^k e_0 on the exact model; tolerance 1e-10 relative to ||e_0||
    G = lifted_from_tf([B_GAIN], [1.0, -A_POLE], N, relative_degree_shift=1)
    L = design_learning_matrix(G, alpha)
    r = reference()
    u = np.zeros(N)
    e0 = r - first_order_outputs(u)
    e = e0
    for k in range(1, 11):
        u = heuristic_update(u, e, G, L)
        e = r - first_order_outputs(u)
        np.testing.assert_allclose(e, (1 - alpha) ** k * e0, rtol=0, atol=1e-10 * np.linalg.norm(e0))


def test_non_minimum_phase_plant_needs_regularisation_and_then_converges_monotonically():
    # H(z) = (z - 1.5) / (z (z - 0.5)): zero outside the unit circle, exact lifted inverse grows like 1.5^n
    n = 120
    G = lifted_from_tf([1.0, -1.5], [1.0, -0.5, 0.0], n, relative_degree_shift=1)
    with pytest.raises(LearningInputError, match="ill-conditioned"):
        regularized_inverse(G)
    L = design_learning_matrix(G, 1.0, lam=1e-2)
    # ||I - G L||_2 <= 1 (eigenvalues 1 - s^2/(s^2+lam) in (0, 1]); 1e-12 for rounding
    assert np.linalg.norm(np.eye(n) - G @ L, 2) <= 1 + 1e-12
    r = np.sin(2 * np.pi * np.arange(1, n + 1) / n)
    u = np.zeros(n)
    norms = []
    for _ in range(30):
        e = r - G @ u
        norms.append(np.linalg.norm(e))
        u = heuristic_update(u, e, G, L)
    assert np.all(np.diff(norms) <= 1e-12 * norms[0])
    assert norms[-1] < 0.05 * norms[0]


def test_q_filter_in_the_loop_equals_the_lifted_iteration_and_converges_to_its_fixed_point():
    # reference: lifted Q from filtering unit impulses (qfilter.lifted); u_inf = (I - Q(I - LG))^-1 Q L r
    G = lifted_from_tf([B_GAIN], [1.0, -A_POLE], N, relative_degree_shift=1)
    L = design_learning_matrix(G, 0.8)
    qf = ZeroPhaseLowPass(order=2, cutoff_hz=10.0, fs_hz=100.0)
    Qm = qf.lifted(N)
    r = reference()
    u = np.zeros(N)
    for _ in range(80):
        e = r - G @ u
        u_next = heuristic_update(u, e, G, L, q_filter=qf)
        np.testing.assert_allclose(u_next, Qm @ (u + L @ e), rtol=0, atol=1e-10)
        u = u_next
    M = Qm @ (np.eye(N) - L @ G)
    u_inf = np.linalg.solve(np.eye(N) - M, Qm @ L @ r)
    assert np.abs(u - u_inf).max() < 1e-8 * np.abs(u_inf).max()


def test_mimo_shapes_and_refusals():
    rng = np.random.default_rng(3)
    n, m = 5, 2
    G = np.kron(np.tril(np.ones((n, n))), np.eye(m)) + 0.1 * rng.standard_normal((n * m, n * m))
    L = design_learning_matrix(G, 0.5, lam=1e-3)
    u = rng.standard_normal((n, m))
    e = rng.standard_normal((n, m))
    np.testing.assert_allclose(heuristic_update(u, e, G, L), (u.reshape(-1) + L @ e.reshape(-1)).reshape(n, m))
    with pytest.raises(LearningInputError, match="alpha"):
        design_learning_matrix(G, -1.0)
    with pytest.raises(LearningInputError, match="need G of shape"):
        heuristic_update(u[:-1], e[:-1], G, L)
    with pytest.raises(LearningInputError, match="improper"):
        lifted_from_tf([1.0, 0.0, 0.0], [1.0, 0.5], 4)
