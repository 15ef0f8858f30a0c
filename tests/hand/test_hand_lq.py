"""Finite-time LQ tracking (ilcframe.hand.lq) against independent solutions.

References: the closed-form finite-horizon Riccati solution built from the ARE (scipy) and a Lyapunov equation;
the identity gt = P z for a reference that is an exact Brunovsky trajectory; the discretised tracking problem solved
as a QP with cvxpy (ilcframe.hand.lq_qp); SPEC §2's claims on closed-loop decay rate and convergence time.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm, solve_continuous_are, solve_continuous_lyapunov

from ilcframe.hand.compare import convergence_times, overshoot, run_controller
from ilcframe.hand.config import load_controller
from ilcframe.hand.lq import brunovsky, solve_tracking, spec_q, spec_weights
from ilcframe.hand.lq_qp import solve_tracking_qp
from ilcframe.hand.signal import UniformSignal


def test_spec_q_is_symmetric_positive_definite():
    for n in (2, 3):
        q = spec_q(n)
        np.testing.assert_array_equal(q, q.T)
        assert np.linalg.eigvalsh(q).min() > 0
        # the per-joint layout is the same matrix with rows/columns permuted
        np.testing.assert_allclose(np.linalg.eigvalsh(spec_q(n, "per_joint")), np.linalg.eigvalsh(q), rtol=1e-12)
    assert spec_q(2)[0, 2] == 4 and spec_q(2)[3, 1] == 6  # Q12 = [[4, 4], [3, 6]] sits at rows 0-1, cols 2-3


def _riccati_closed_form(a, b, q, r, alpha, tau):
    """P at time-to-go tau for F = 0: P = P_inf + e^{Acl' tau} [(-P_inf)^-1 - X + e^{Acl tau} X e^{Acl' tau}]^-1
    e^{Acl tau}, Acl = A + alpha I - S P_inf, Acl X + X Acl' = S (derived from the Bernoulli equation of P - P_inf)."""
    aa = a + alpha * np.eye(a.shape[0])
    p_inf = solve_continuous_are(aa, b, q, r)
    s = b @ np.linalg.solve(r, b.T)
    acl = aa - s @ p_inf
    x = solve_continuous_lyapunov(acl, s)
    e = expm(acl * tau)
    return p_inf + e.T @ np.linalg.inv(np.linalg.inv(-p_inf) - x + e @ x @ e.T) @ e


@pytest.mark.parametrize("alpha", [0.0, 1.0, 10.0])
def test_dre_matches_closed_form(alpha):
    # backward integration (DOP853, rtol 1e-10) vs the closed form: tolerance 1e-7 relative to |P_inf|
    n = 3
    w = spec_weights(n)
    a, b = brunovsky(n)
    t = np.linspace(0.0, 2.0, 401)
    sol = solve_tracking(w, alpha, t, np.zeros((t.size, 2 * n)), method="DOP853", rtol=1e-10, atol=1e-12)
    scale = np.abs(sol.P[0]).max()
    for k in (0, 200, 380, 395, 399, 400):
        ref = _riccati_closed_form(a, b, w.Q, w.R, alpha, t[-1] - t[k]) if k < 400 else np.zeros((6, 6))
        np.testing.assert_allclose(sol.P[k], ref, rtol=0, atol=1e-7 * scale)


def test_alpha10_tf20_no_overflow_and_exact_costate(refs):
    # SPEC's numerical warning: e^{alpha tf} = e^200. The scaled costate stays O(|P z|); with u_r = qdd_d the
    # exact solution is gt = P z (module docstring of lq), reproduced to 1e-5 relative after 20 s backwards.
    ref = refs["index"]
    with np.errstate(over="raise", invalid="raise"):
        sol = solve_tracking(
            spec_weights(3), 10.0, ref.t, ref.z(), u_ref=ref.qdd, method="DOP853", rtol=1e-10, atol=1e-12
        )
    pz = np.einsum("tij,tj->ti", sol.P, ref.z())
    assert np.all(np.isfinite(sol.g))
    np.testing.assert_allclose(sol.g, pz, rtol=0, atol=1e-5 * np.abs(pz).max())
    literal = solve_tracking(spec_weights(3), 10.0, ref.t, ref.z())
    assert np.all(np.isfinite(literal.g)) and np.abs(literal.g).max() < 1e6


def test_literal_costate_is_pz_for_a_resting_reference():
    # u_r = 0 and zdot = 0 with A z = 0: gt = P z solves the g-equation exactly (derivation in docs/hand.md)
    t = np.linspace(0, 3, 601)
    z = np.tile([0.4, -0.3, 0.0, 0.0], (t.size, 1))
    sol = solve_tracking(spec_weights(2), 10.0, t, z, method="DOP853", rtol=1e-10, atol=1e-12)
    pz = np.einsum("tij,tj->ti", sol.P, z)
    np.testing.assert_allclose(sol.g, pz, rtol=0, atol=1e-6 * np.abs(pz).max())


@pytest.mark.parametrize("alpha", [0.1, 1.0, 10.0])
def test_closed_loop_decays_faster_than_alpha(alpha):
    # SPEC: the closed loop has eigenvalues with real parts below -alpha
    n = 2
    a, b = brunovsky(n)
    t = np.linspace(0, 5, 501)
    sol = solve_tracking(spec_weights(n), alpha, t, np.zeros((t.size, 2 * n)))
    assert np.linalg.eigvals(a - b @ sol.K[0]).real.max() < -alpha


def _sine_problem(tf: float, dt: float):
    t = np.arange(round(tf / dt) + 1) * dt
    om = 2 * np.pi / tf
    q = np.stack([0.3 * np.sin(om * t), 0.2 * np.cos(om * t)], 1)
    qd = np.stack([0.3 * om * np.cos(om * t), -0.2 * om * np.sin(om * t)], 1)
    qdd = -(om**2) * q
    return t, np.concatenate([q, qd], 1), qdd


def _dre_closed_loop(alpha, tf, use_ur, t_out, x0):
    tf_, z, qdd = _sine_problem(tf, 1e-4)
    sol = solve_tracking(
        spec_weights(2), alpha, tf_, z, u_ref=qdd if use_ur else None, method="DOP853", rtol=1e-10, atol=1e-12
    )
    kk, kv = UniformSignal(0, 1e-4, sol.K), UniformSignal(0, 1e-4, sol.k)
    a, b = brunovsky(2)
    res = solve_ivp(
        lambda s, x: a @ x + b @ (kv(s) - kk(s) @ x), (0, tf), x0, t_eval=t_out, method="DOP853", rtol=1e-10, atol=1e-12
    )
    return res.y.T


@pytest.mark.parametrize(("alpha", "tf"), [(0.0, 1.0), (2.0, 1.0), (10.0, 0.5)])
@pytest.mark.parametrize("use_ur", [False, True])
def test_dre_matches_cvxpy_qp(alpha, tf, use_ur):
    """The DRE/g solution driving the Brunovsky system vs the ZOH-discretised QP of the same problem.

    The QP's error is first order in dt (measured: 1.1e-3 .. 1.6e-2 rad at dt = 1 ms); Richardson extrapolation
    2 x(dt) - x(2 dt) removes it, leaving <= 1e-4 of max|x| (measured 1e-5 .. 1e-4). Tolerances: the first-order
    ratio err(2 dt)/err(dt) in [1.7, 2.3] and the extrapolated error <= 3e-4 max|x|.
    """
    x0 = np.array([0.5, -0.4, 0.0, 0.0])
    w = spec_weights(2)
    xs = {}
    for dt in (0.002, 0.001):
        t, z, qdd = _sine_problem(tf, dt)
        xs[dt] = solve_tracking_qp(w, alpha, t, z, x0, u_ref=qdd if use_ur else None).x
    t_coarse = np.arange(xs[0.002].shape[0]) * 0.002
    x_dre = _dre_closed_loop(alpha, tf, use_ur, t_coarse, x0)
    err_coarse = np.abs(xs[0.002] - x_dre).max()
    err_fine = np.abs(xs[0.001][::2] - x_dre).max()
    assert 1.7 < err_coarse / err_fine < 2.3
    extrapolated = 2 * xs[0.001][::2] - xs[0.002]
    assert np.abs(extrapolated - x_dre).max() <= 3e-4 * np.abs(x_dre).max()


def test_thumb_convergence_times(hand, refs):
    """SPEC §2: the thumb converges in <= 0.4 s at alpha = 10 and takes >= 5 s at alpha = 0 (2 % band)."""
    t = np.arange(0, 20001) * 0.001
    fast = run_controller(hand, refs, load_controller({"alpha": 10.0}), t, fingers=["thumb"])["thumb"]
    slow = run_controller(hand, refs, load_controller({"alpha": 0.0}), t, fingers=["thumb"])["thumb"]
    assert np.all(convergence_times(t, fast.error) <= 0.4)
    assert np.all(convergence_times(t, slow.error) >= 5.0)
    assert np.all(overshoot(fast.error) < 1e-3) and np.all(overshoot(slow.error) < 1e-3)
