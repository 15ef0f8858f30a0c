"""Norm-optimal ILC: the closed form against a cvxpy QP of the same problem, and monotonic convergence."""

from __future__ import annotations

import itertools

import cvxpy as cp
import numpy as np
import pytest
from _support import simulate_state_space

from ilcframe.learning._validate import LearningInputError
from ilcframe.learning.convergence import analyze_convergence
from ilcframe.learning.lifted import lifted_matrix
from ilcframe.learning.norm_optimal import NormOptimalILC, norm_optimal_step

MIMO = (
    np.array([[0.5, 0.1, 0.0], [0.0, 0.3, 0.1], [0.05, 0.0, 0.4]]),
    np.array([[1.0, 0.2], [0.1, 1.0], [0.3, 0.3]]),
    np.array([[1.0, 0.0, 0.2], [0.0, 1.0, 0.1]]),
)
SISO_SLOW = (np.array([[0.9]]), np.array([[1.0]]), np.array([[1.0]]))


@pytest.mark.parametrize("with_r", [False, True])
def test_closed_form_matches_cvxpy_qp(with_r):
    # minimise (e_k - G du)^T Qe (e_k - G du) + du^T S du + u^T R u over u = u_k + du, solved by CLARABEL;
    # agreement to 1e-6 relative (solver tolerance ~1e-8)
    rng = np.random.default_rng(21)
    n = 8
    G = lifted_matrix(*MIMO, None, n, relative_degree_shift=1)
    X = rng.standard_normal((2 * n, 2 * n))
    Qe = X @ X.T / (2 * n) + 0.5 * np.eye(2 * n)
    S = rng.uniform(0.05, 0.5, 2 * n)
    R = rng.uniform(0.01, 0.1, 2 * n) if with_r else None
    u_k = rng.standard_normal((n, 2))
    e_k = rng.standard_normal((n, 2))
    ours = norm_optimal_step(u_k, e_k, G, Qe, S, R=R)

    u = cp.Variable(2 * n)
    uk, ek = u_k.reshape(-1), e_k.reshape(-1)
    e_next = ek - G @ (u - uk)
    obj = cp.quad_form(e_next, cp.psd_wrap(Qe)) + cp.sum(cp.multiply(S, cp.square(u - uk)))
    if with_r:
        obj = obj + cp.sum(cp.multiply(R, cp.square(u)))
    cp.Problem(cp.Minimize(obj)).solve(solver=cp.CLARABEL)
    np.testing.assert_allclose(ours.reshape(-1), u.value, rtol=1e-6, atol=1e-6 * np.abs(u.value).max())


@pytest.mark.parametrize(("plant", "n_ch"), [(SISO_SLOW, 1), (MIMO, 2)])
def test_simulated_campaign_converges_monotonically(plant, n_ch):
    # plant simulated sample by sample; records of N = 40 samples, the shifted model over N - 1 samples.
    # Qe = I, S = 0.01 I, R = 0: ||e_{k+1}|| <= ||e_k|| every trial (exact model), and the analysis agrees.
    A, B, C = plant
    N = 40
    t = np.arange(N)
    r = np.column_stack([1 - np.cos(2 * np.pi * t / N), np.sin(2 * np.pi * t / N) ** 2])[:, :n_ch]
    G = lifted_matrix(A, B, C, None, N - 1, relative_degree_shift=1)
    ilc = NormOptimalILC(G, Qe=1.0, S=0.01, shift=1)
    rep = analyze_convergence(G, ilc.learning_matrix)
    assert rep.converges and rep.error_monotonic
    u = np.zeros((N, n_ch))
    norms = []
    for _ in range(15):
        e = r - simulate_state_space(A, B, C, u)
        norms.append(np.linalg.norm(e))
        u = ilc.update(u, e)
    for a, b in itertools.pairwise(norms):
        assert b <= a * (1 + 1e-12) + 1e-12 * norms[0]  # down to rounding level
    assert norms[-1] < 1e-2 * norms[0]


def test_update_is_learning_matrix_and_tail_holds_the_last_increment():
    rng = np.random.default_rng(22)
    N = 12
    G = lifted_matrix(*MIMO, None, N - 1, relative_degree_shift=1)
    ilc = NormOptimalILC(G, Qe=2.0, S=np.full(2 * (N - 1), 0.1), shift=1)
    u, e = rng.standard_normal((N, 2)), rng.standard_normal((N, 2))
    out = ilc.update(u, e)
    du = (ilc.learning_matrix @ e[1:].reshape(-1)).reshape(N - 1, 2)
    np.testing.assert_allclose(out[:-1], u[:-1] + du, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out[-1], u[-1] + du[-1], rtol=1e-12, atol=1e-12)
    assert ilc.update(u[:, 0:1].repeat(2, axis=1), np.zeros((N, 2))).shape == (N, 2)


def test_bad_inputs():
    G = lifted_matrix(*MIMO, None, 5, relative_degree_shift=1)
    with pytest.raises(LearningInputError, match="needs G of shape"):
        NormOptimalILC(G, 1.0, 0.1).update(np.zeros((6, 2)), np.zeros((6, 2)))
    with pytest.raises(LearningInputError, match="not positive definite"):
        NormOptimalILC(np.zeros((4, 4)), 1.0, 0.0)
    with pytest.raises(LearningInputError, match="positive semidefinite"):
        NormOptimalILC(G, -1.0, 0.1)
