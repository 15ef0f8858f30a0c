"""Lifted convergence analysis predicting what simulated LTI plants under P/PD-type ILC actually do.

Plants are simulated sample by sample (x(t+1) = A x + B u, y = C x, x(0) = 0), independent of the lifted code.
A record holds t = 0 .. N-1; the learner sees e(0..N-1); u(0..N-2) -> e(1..N-1) is the shifted lifted model of
N-1 samples, and with e(0) = 0 the recorded errors follow e+_{k+1} = (I - G L) e+_k exactly.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from _support import simulate_state_space

from ilcframe.learning.convergence import (
    analyze_convergence,
    p_type_learning_matrix,
    pd_type_learning_matrix,
    spectral_radius,
)
from ilcframe.learning.laws import p_type, pd_type
from ilcframe.learning.lifted import lifted_matrix
from ilcframe.learning.qfilter import ZeroPhaseLowPass

N = 40
T = np.arange(N)


def run_campaign(A, B, C, r, law, n_trials=15):
    u = np.zeros((r.shape[0], B.shape[1]))
    errors = []
    for _ in range(n_trials):
        e = r - simulate_state_space(A, B, C, u)
        errors.append(e)
        u = law(u, e)
    return errors


SISO_FAST = (np.array([[0.2]]), np.array([[1.0]]), np.array([[1.0]]))  # CB = 1, h_i = 0.2^(i-1)
SISO_SLOW = (np.array([[0.9]]), np.array([[1.0]]), np.array([[1.0]]))  # CB = 1, long impulse response
SISO_2ND = (np.array([[0.6, 0.1], [0.0, 0.5]]), np.array([[1.0], [0.5]]), np.array([[0.5, 0.2]]))  # CB = 0.6
MIMO = (
    np.array([[0.5, 0.1, 0.0], [0.0, 0.3, 0.1], [0.05, 0.0, 0.4]]),
    np.array([[1.0, 0.2], [0.1, 1.0], [0.3, 0.3]]),
    np.array([[1.0, 0.0, 0.2], [0.0, 1.0, 0.1]]),
)  # CB = [[1.06, 0.26], [0.13, 1.03]]
R1 = (1.0 - np.cos(2 * np.pi * T / N))[:, None]
R2 = np.column_stack([1.0 - np.cos(2 * np.pi * T / N), np.sin(2 * np.pi * T / N) ** 2])


def check_prediction(plant, errors, L):
    """Recorded e(1..N-1) over the trials equals (I - G L)^k e_1 (rounding 1e-9 relative)."""
    A, B, C = plant
    G = lifted_matrix(A, B, C, None, N - 1, relative_degree_shift=1)
    M = np.eye(G.shape[0]) - G @ L
    e = errors[0][1:].reshape(-1)
    for rec in errors[1:]:
        e = M @ e
        np.testing.assert_allclose(rec[1:].reshape(-1), e, rtol=0, atol=1e-9 * (1 + np.abs(e).max()))
    return analyze_convergence(G, L)


@pytest.mark.parametrize(
    ("plant", "r", "law", "L", "rho"),
    [
        # P-type, kLP = 0.5: rho = |1 - 0.5 * 1| = 0.5
        (SISO_FAST, R1, lambda u, e: p_type(u, e, 0.5), p_type_learning_matrix(N - 1, 0.5), 0.5),
        # PD-type with the paper's gains kLP = 0.5, kLD = 1.0: rho = |1 - 1.5 * 0.6| = 0.1
        (SISO_2ND, R1, lambda u, e: pd_type(u, e, 0.5, 1.0), pd_type_learning_matrix(N - 1, 0.5, 1.0), 0.1),
        # MIMO P-type, per-channel gains: rho = rho(I - diag(0.6, 0.5) CB) = 0.54197 (eigvals of the 2 x 2)
        (
            MIMO,
            R2,
            lambda u, e: p_type(u, e, [0.6, 0.5]),
            p_type_learning_matrix(N - 1, [0.6, 0.5], n_channels=2),
            0.541974465,
        ),
        # MIMO PD-type: rho = rho(I - diag(0.5, 0.5) CB)
        (
            MIMO,
            R2,
            lambda u, e: pd_type(u, e, [0.3, 0.3], [0.2, 0.2]),
            pd_type_learning_matrix(N - 1, [0.3, 0.3], [0.2, 0.2], n_channels=2),
            0.569729334,
        ),
    ],
)
def test_convergent_gains_error_falls_monotonically(plant, r, law, L, rho):
    errors = run_campaign(*plant, r, law)
    rep = check_prediction(plant, errors, L)
    assert rep.spectral_radius == pytest.approx(rho, abs=1e-8)
    assert rep.converges and rep.error_monotonic
    norms = [np.linalg.norm(e) for e in errors]
    # ||e_{k+1}|| <= ||I - G L||_2 ||e_k||: monotonic, with the predicted contraction (1e-12 slack)
    for a, b in itertools.pairwise(norms):
        assert b <= rep.error_norm_2 * a + 1e-12
    assert norms[-1] < 1e-3 * norms[0]


def test_divergent_gain_diverges():
    # kLP = 2.5: rho = |1 - 2.5| = 1.5 > 1 -> the error grows by ~1.5 per trial (factor 3.7e4 after 14 trials)
    errors = run_campaign(*SISO_FAST, R1, lambda u, e: p_type(u, e, 2.5))
    rep = check_prediction(SISO_FAST, errors, p_type_learning_matrix(N - 1, 2.5))
    assert rep.spectral_radius == pytest.approx(1.5, abs=1e-12)
    assert not rep.converges
    norms = [np.linalg.norm(e) for e in errors]
    assert norms[-1] > 1e3 * norms[0]


def test_rho_below_one_but_large_norm_warns_of_transient_growth():
    # slow plant (a = 0.9), kLP = 1.5: rho = 0.5 yet ||I - G L||_2 ~ 11.8: not monotonic; the simulated error
    # indeed grows over the first trials (learning transient of a non-normal iteration)
    errors = run_campaign(*SISO_SLOW, R1, lambda u, e: p_type(u, e, 1.5))
    rep = check_prediction(SISO_SLOW, errors, p_type_learning_matrix(N - 1, 1.5))
    assert rep.converges and not rep.monotonic and not rep.error_monotonic
    assert rep.error_norm_2 > 10
    norms = [np.linalg.norm(e) for e in errors]
    assert norms[3] > 100 * norms[0]


def test_the_shift_matters():
    # L = K_P I on the unshifted model (D = 0): I - L G is unit lower triangular -> rho = 1 for any gain
    A, B, C = SISO_FAST
    G0 = lifted_matrix(A, B, C, None, N)
    for k in (0.1, 0.5, 1.0):
        rep = analyze_convergence(G0, k * np.eye(N))
        assert rep.spectral_radius == pytest.approx(1.0, abs=1e-14)
        assert not rep.converges


@pytest.mark.parametrize("pad", ["hold", "zero"])
def test_record_frame_matrix_is_exactly_the_law(pad):
    rng = np.random.default_rng(5)
    n, m = 9, 2
    kp = np.array([[1.0, 0.5], [0.5, 2.0]])
    kd = np.array([0.1, 0.3])
    u, e = rng.standard_normal((n, m)), rng.standard_normal((n, m))
    L0 = pd_type_learning_matrix(n, kp, kd, n_channels=m, shift=0, pad=pad)
    np.testing.assert_allclose(
        pd_type(u, e, kp, kd, pad=pad).reshape(-1), u.reshape(-1) + L0 @ e.reshape(-1), rtol=0, atol=1e-13
    )
    # restricted to u(0..n-2) <- e(1..n-1) it is the shifted-frame matrix over n - 1 samples
    np.testing.assert_array_equal(
        L0[: (n - 1) * m, m:], pd_type_learning_matrix(n - 1, kp, kd, n_channels=m, shift=1)
    )


def test_block_triangular_spectral_radius_is_exact_where_dense_eig_is_not():
    # MIMO I - L G over 60 samples, L = I (x) K: every diagonal block is I - K CB, so rho = rho(I - K CB)
    # (reference: eigenvalues of that 2 x 2 block); a dense solver on the 120 x 120 matrix is off by > 1e-3.
    rng = np.random.default_rng(1)
    A = np.diag([0.9, 0.7, 0.5, 0.3])
    B, C = rng.standard_normal((4, 2)), rng.standard_normal((2, 4))
    K = 0.5 * np.linalg.inv(C @ B) + np.array([[0.05, 0.0], [0.02, 0.05]])
    G = lifted_matrix(A, B, C, None, 60, relative_degree_shift=1)
    M = np.eye(120) - np.kron(np.eye(60), K) @ G
    expected = np.abs(np.linalg.eigvals(np.eye(2) - K @ C @ B)).max()
    rho, method = spectral_radius(M)
    assert rho == pytest.approx(expected, abs=1e-12)
    assert method == "block-triangular(2)"
    assert abs(np.abs(np.linalg.eigvals(M)).max() - expected) > 1e-3  # what a dense solver would have said


@pytest.mark.parametrize(("k", "ok"), [(0.5, True), (1.9, False)])
def test_q_filtered_law_input_contraction(k, ok):
    # u_{k+1}(0..N-1) = Q[u_k + k e_k(1..N)] on a record of N + 1 samples, Q = 2nd-order 5 Hz at 100 Hz.
    # k = 0.5: ||Q(I - LG)||_2 = 0.76 < 1 -> ||u_k - u_inf|| falls by at least that factor per trial;
    # k = 1.9: rho = 1.34 > 1 -> diverges, growing by rho per trial.
    A, B, C = SISO_FAST
    q = ZeroPhaseLowPass(order=2, cutoff_hz=5.0, fs_hz=100.0)
    G = lifted_matrix(A, B, C, None, N, relative_degree_shift=1)
    L = p_type_learning_matrix(N, k)
    Q = q.lifted(N)
    rep = analyze_convergence(G, L, Q)
    assert rep.converges is ok and rep.monotonic is ok
    r = (1.0 - np.cos(2 * np.pi * np.arange(N + 1) / N))[:, None]
    u_inf = np.linalg.solve(np.eye(N) - Q @ (np.eye(N) - L @ G), Q @ L @ r[1:, 0])
    u = np.zeros((N + 1, 1))
    dist = []
    for _ in range(15):
        e = r - simulate_state_space(A, B, C, u)
        dist.append(np.linalg.norm(u[:N, 0] - u_inf))
        u[:N] = q(p_type(u, e, k)[:N])
    if ok:
        for a, b in itertools.pairwise(dist):
            assert b <= rep.norm_2 * a + 1e-12
        assert dist[-1] < 1e-3 * dist[0]
    else:
        # the growth per trial tends to rho (a complex dominant pair: the ratio oscillates around it), so the
        # geometric-mean growth over the last 8 trials matches rho within 5 %
        assert dist[-1] > 20 * dist[0]
        assert (dist[-1] / dist[-9]) ** (1 / 8) == pytest.approx(rep.spectral_radius, rel=0.05)


def test_analysis_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match="transpose shape"):
        analyze_convergence(np.eye(4), np.eye(3))
    with pytest.raises(ValueError, match="shift"):
        p_type_learning_matrix(4, 0.5, shift=2)
