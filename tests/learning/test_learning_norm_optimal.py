"""Norm-optimal ILC: the closed form against a cvxpy QP of the same problem, and monotonic convergence."""

from __future__ import annotations

import itertools

import cvxpy as cp
import numpy as np
import pytest
from _support import impulse_lifted, simulate_state_space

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


# ---- the state-space form, and purity -------------------------------------------------------------------------

MIMO_D = (*MIMO, np.array([[0.5, 0.0], [0.1, 0.4]]))  # D != 0: relative degree 0, read with shift 0


def closed_form(G, Qe, S, R, u, e):
    """(G^T Qe G + S + R)^-1 (G^T Qe e - R u), dense weights, numpy's solve."""
    H = G.T @ Qe @ G + S + (0 if R is None else R)
    return np.linalg.solve(H, G.T @ Qe @ e - (0 if R is None else R @ u))


@pytest.mark.parametrize(("plant", "shift", "block_length", "with_r"), [
    (MIMO, 1, None, False), (MIMO, 1, 1, True), (MIMO, 1, 7, False), (MIMO, 1, 100, True),
    (MIMO_D, 0, None, True), (MIMO_D, 0, 3, False),
])
def test_state_space_form_matches_the_closed_form(plant, shift, block_length, with_r):
    # reference: G simulated impulse by impulse, the normal equations solved densely by numpy. Both are direct
    # solves of a system with cond(H) ~ 10..100 in float64 (differences ~1e-15 relative seen): 1e-9 relative
    # leaves wide margin; per-sample (2, 2) blocks in Qe, diagonal S and R; blocks of 1, 3, 7, default, > n
    rng = np.random.default_rng(31)
    A, B, C, D = (*plant, None)[:4]
    N = 30
    n = N - shift
    G = impulse_lifted(A, B, C, D, n, shift)
    blocks = rng.standard_normal((n, 2, 2))
    Qe_blocks = blocks @ blocks.transpose(0, 2, 1) + 0.3 * np.eye(2)
    Qe = np.zeros((2 * n, 2 * n))
    for t in range(n):
        Qe[2 * t:2 * t + 2, 2 * t:2 * t + 2] = Qe_blocks[t]
    S = rng.uniform(0.05, 0.5, 2 * n)
    R = rng.uniform(0.01, 0.1, 2 * n) if with_r else None
    u, e = rng.standard_normal((N, 2)), rng.standard_normal((N, 2))
    ilc = NormOptimalILC(None, Qe, S, R, shift=shift, state_space=(A, B, C, D), n_samples=N, block_length=block_length)
    assert ilc.form == "state_space"
    out = ilc.update(u, e)
    du = closed_form(G, Qe, np.diag(S), None if R is None else np.diag(R), u[:n].reshape(-1), e[shift:].reshape(-1))
    scale = np.abs(du).max()
    np.testing.assert_allclose(out[:n].reshape(-1) - u[:n].reshape(-1), du, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(out[n:] - u[n:], np.broadcast_to(du.reshape(n, 2)[-1], (shift, 2)), atol=1e-9 * scale)
    # the learning matrix (built from the realisation) agrees with the dense form's, to 1e-9 relative
    dense = NormOptimalILC(G, Qe, S, R, shift=shift)
    np.testing.assert_allclose(ilc.learning_matrix, dense.learning_matrix, rtol=0,
                               atol=1e-9 * np.abs(dense.learning_matrix).max())
    np.testing.assert_allclose(dense.update(u, e), out, rtol=0, atol=1e-9 * scale)


def campaign_records(update, A, B, C, N, n_trials, seed):
    """(u_k, e_k) for k = 1..n_trials of a campaign on a mismatched plant (A, B scaled) with measurement noise,
    u_{k+1} = update(u_k, e_k): the records a resumed campaign would hand a fresh learner."""
    rng = np.random.default_rng(seed)
    t = np.arange(N)
    r = np.column_stack([np.sin(2 * np.pi * t / N), np.sign(np.sin(6 * np.pi * t / N))])
    u, out = np.zeros((N, 2)), []
    for _ in range(n_trials):
        e = r - simulate_state_space(0.97 * A, 1.05 * B, C, u) + 1e-3 * rng.standard_normal((N, 2))
        out.append((u, e))
        u = update(u, e)
    return out


@pytest.mark.parametrize("form", ["dense", "state_space"])
def test_a_fresh_instance_returns_bit_identical_updates(form):
    # instance A runs updates 1..5 of a campaign; a fresh instance B (a resumed campaign) runs only update 5 on
    # A's (u_5, e_5): np.array_equal, not a tolerance (nothing carries between updates but the arguments)
    A, B, C = MIMO
    N = 50

    def make():
        if form == "dense":
            return NormOptimalILC(lifted_matrix(A, B, C, None, N - 1, 1), 1.0, 0.05, 0.001, shift=1)
        return NormOptimalILC.from_state_space(A, B, C, None, N, 1.0, 0.05, 0.001, shift=1)

    a = make()
    records = campaign_records(a.update, A, B, C, N, 5, seed=3)
    last_a = a.update(*records[-1])
    assert np.array_equal(make().update(*records[-1]), last_a)
    assert not np.array_equal(records[-1][0], last_a)


def test_state_space_form_refusals():
    A, B, C = MIMO
    N = 12
    ss = (A, B, C, None)
    with pytest.raises(LearningInputError, match="needs n_samples"):
        NormOptimalILC(None, 1.0, 0.1, shift=1, state_space=ss)
    with pytest.raises(LearningInputError, match="lifted G or state_space"):
        NormOptimalILC(None, 1.0, 0.1)
    with pytest.raises(LearningInputError, match="h_0 of the realisation is nonzero"):
        NormOptimalILC(None, 1.0, 0.1, shift=1, state_space=MIMO_D, n_samples=N)
    full = np.eye(2 * (N - 1)) + 0.1 * np.eye(2 * (N - 1), k=2) + 0.1 * np.eye(2 * (N - 1), k=-2)
    with pytest.raises(LearningInputError, match="block diagonal per sample"):
        NormOptimalILC(None, full, 0.1, shift=1, state_space=ss, n_samples=N)
    with pytest.raises(LearningInputError, match="S \\+ R must be positive definite"):
        NormOptimalILC(None, 1.0, 0.0, shift=1, state_space=ss, n_samples=N)
    with pytest.raises(LearningInputError, match="disagree"):
        NormOptimalILC(lifted_matrix(A, 1.1 * B, C, None, N - 1, 1), 1.0, 0.1, shift=1, state_space=ss)
    with pytest.raises(LearningInputError, match="needs G of shape"):
        NormOptimalILC(None, 1.0, 0.1, shift=1, state_space=ss, n_samples=N).update(np.zeros((N + 1, 2)),
                                                                                    np.zeros((N + 1, 2)))
    with pytest.raises(LearningInputError, match="diagonal vector needs"):
        NormOptimalILC(None, np.ones(3), 0.1, shift=1, state_space=ss, n_samples=N)
