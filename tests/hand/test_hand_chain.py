"""Planar chain kinematics and dynamics (ilcframe.hand.planar_chain), checked independently.

References: a symbolic Lagrangian derivation (sympy) of the same chain; finite differences of M and of the
kinematics; the textbook 2-link inertia matrix (Spong, Hutchinson & Vidyasagar, Robot Modeling and Control,
eq. 7.87); energy conservation of the unforced chain under a tight ODE integration.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from ilcframe.errors import ConfigError
from ilcframe.hand.planar_chain import (
    ChainParams,
    KinematicsError,
    PlanarChain,
    ik_three_link_coupled,
    ik_two_link,
)

INDEX = ChainParams(lengths=(0.040, 0.040, 0.030), masses=(0.045, 0.025, 0.017), name="index")
THUMB = ChainParams(lengths=(0.040, 0.040), masses=(0.043, 0.031), name="thumb")
angles = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3)


@pytest.fixture(scope="module")
def sympy_inverse_dynamics():
    """tau(q, qd, qdd) of a 3-link chain from L = T - V, derived symbolically (independent of the module)."""
    n = 3
    q, qd, qdd = sp.symbols("q1:4"), sp.symbols("qd1:4"), sp.symbols("qdd1:4")
    length, mass, inertia, lc = sp.symbols("L1:4"), sp.symbols("m1:4"), sp.symbols("I1:4"), sp.symbols("lc1:4")
    gx, gy = sp.symbols("gx gy")
    th = [sum(q[: k + 1]) for k in range(n)]
    thd = [sum(qd[: k + 1]) for k in range(n)]
    kin, pot = 0, 0
    for k in range(n):
        px = sum(length[a] * sp.cos(th[a]) for a in range(k)) + lc[k] * sp.cos(th[k])
        py = sum(length[a] * sp.sin(th[a]) for a in range(k)) + lc[k] * sp.sin(th[k])
        vx = sum(sp.diff(px, q[j]) * qd[j] for j in range(n))
        vy = sum(sp.diff(py, q[j]) * qd[j] for j in range(n))
        kin += sp.Rational(1, 2) * mass[k] * (vx**2 + vy**2) + sp.Rational(1, 2) * inertia[k] * thd[k] ** 2
        pot += -mass[k] * (gx * px + gy * py)
    lag = kin - pot
    tau = []
    for i in range(n):
        p_i = sp.diff(lag, qd[i])
        ddt = sum(sp.diff(p_i, q[j]) * qd[j] + sp.diff(p_i, qd[j]) * qdd[j] for j in range(n))
        tau.append(ddt - sp.diff(lag, q[i]))
    return sp.lambdify([q, qd, qdd, length, mass, inertia, lc, gx, gy], tau, "numpy")


def test_inverse_dynamics_matches_symbolic_lagrangian(sympy_inverse_dynamics):
    # tolerance 1e-12 N m absolute (torques ~1e-3 N m): both are exact expressions of the same Lagrangian
    rng = np.random.default_rng(1)
    params = ChainParams(lengths=(0.040, 0.040, 0.030), masses=(0.045, 0.025, 0.017), gravity=(1.5, -9.81))
    chain = PlanarChain(params)
    for _ in range(20):
        q, qd, qdd = rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3), rng.uniform(-5, 5, 3)
        ref = sympy_inverse_dynamics(q, qd, qdd, chain.L, chain.m, chain.I_com, chain.lc, chain.g[0], chain.g[1])
        np.testing.assert_allclose(chain.inverse_dynamics(q, qd, qdd), ref, rtol=0, atol=1e-12)
        mm, nn = chain.bias(q, qd)
        np.testing.assert_allclose(mm @ qdd + nn, ref, rtol=0, atol=1e-12)


def test_two_link_mass_matrix_textbook():
    # Spong et al. eq. 7.87 for a 2-link arm; exact up to rounding (tol 1e-15 kg m^2)
    chain = PlanarChain(THUMB)
    m1, m2 = chain.m
    l1 = chain.L[0]
    c1, c2 = chain.lc
    i1, i2 = chain.I_com
    for q2 in np.linspace(-2, 2, 7):
        q = np.array([0.3, q2])
        d11 = m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * np.cos(q2)) + i1 + i2
        d12 = m2 * (c2**2 + l1 * c2 * np.cos(q2)) + i2
        d22 = m2 * c2**2 + i2
        np.testing.assert_allclose(chain.mass_matrix(q), [[d11, d12], [d12, d22]], rtol=0, atol=1e-15)


@settings(max_examples=40, deadline=None)
@given(angles)
def test_mass_matrix_symmetric_positive_definite(q):
    m = PlanarChain(INDEX).mass_matrix(np.array(q))
    np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-18)
    assert np.linalg.eigvalsh(m).min() > 1e-8  # kg m^2; smallest link inertia is ~3e-6


def _fd_dM(chain: PlanarChain, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    cols = []
    for k in range(chain.n):
        dq = np.zeros(chain.n)
        dq[k] = h
        cols.append((chain.mass_matrix(q + dq) - chain.mass_matrix(q - dq)) / (2 * h))
    return np.stack(cols, axis=-1)


@settings(max_examples=30, deadline=None)
@given(angles, angles)
def test_coriolis_christoffel_vs_finite_differences(q, qd):
    # C from the closed form (absolute angles) vs Christoffel symbols of a central-difference dM/dq;
    # FD truncation error O(h^2) ~ 1e-12 relative: tolerance 1e-7 relative to |C| + 1e-12
    chain = PlanarChain(INDEX)
    q, qd = np.array(q), np.array(qd)
    dm_fd = _fd_dM(chain, q)
    np.testing.assert_allclose(chain.mass_matrix_derivative(q), dm_fd, rtol=1e-6, atol=1e-12)
    c_fd = np.einsum("ijk,j,k->i", chain.christoffel(q, dM=dm_fd), qd, qd)
    c = chain.coriolis(q, qd)
    np.testing.assert_allclose(c, c_fd, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(chain.coriolis_matrix(q, qd) @ qd, c, rtol=1e-10, atol=1e-15)


@settings(max_examples=20, deadline=None)
@given(angles, angles)
def test_mdot_minus_2c_is_skew(q, qd):
    chain = PlanarChain(INDEX)
    q, qd = np.array(q), np.array(qd)
    mdot = np.einsum("ijk,k->ij", chain.mass_matrix_derivative(q), qd)
    s = mdot - 2 * chain.coriolis_matrix(q, qd)
    np.testing.assert_allclose(s, -s.T, rtol=0, atol=1e-14)


@pytest.mark.parametrize("params", [INDEX, THUMB])
def test_unforced_chain_conserves_energy(params):
    # DOP853 at rtol 1e-11: energy drift over 2 s of free swinging under gravity below 1e-7 relative
    chain = PlanarChain(params)
    n = chain.n

    def rhs(_t, y):
        return np.concatenate([y[n:], chain.forward_dynamics(y[:n], y[n:], np.zeros(n))])

    y0 = np.concatenate([np.full(n, 0.4), np.full(n, 1.0)])
    sol = solve_ivp(rhs, (0, 2.0), y0, method="DOP853", rtol=1e-11, atol=1e-13, dense_output=True)
    ts = np.linspace(0, 2.0, 201)
    ys = sol.sol(ts).T
    energy = chain.energy(ys[:, :n], ys[:, n:])
    swing = np.ptp(chain.energy(ys[:, :n], np.zeros_like(ys[:, n:])))  # potential energy exchanged
    assert swing > 1e-4  # the test is not vacuous: energy really moves between kinetic and potential
    assert np.max(np.abs(energy - energy[0])) < 1e-7 * swing


def test_gravity_is_gradient_of_potential():
    # central differences of V = E(q, 0): tolerance 1e-8 relative
    chain = PlanarChain(ChainParams(lengths=(0.04, 0.04, 0.03), masses=(0.045, 0.025, 0.017), gravity=(2.0, -9.0)))
    q = np.array([0.3, -0.5, 0.8])
    h = 1e-6
    grad = [(chain.energy(q + h * e, np.zeros(3)) - chain.energy(q - h * e, np.zeros(3))) / (2 * h) for e in np.eye(3)]
    np.testing.assert_allclose(chain.gravity(q), grad, rtol=1e-8)


def test_inertia_reading_joint_vs_com():
    # eq. 21 about the joint: centroidal = m R^2/4 + m L^2/12 (uniform cylinder); "com" keeps eq. 21 as is
    joint = PlanarChain(THUMB)
    com = PlanarChain(ChainParams(lengths=THUMB.lengths, masses=THUMB.masses, inertia_about="com"))
    m, length, r = np.array(THUMB.masses), np.array(THUMB.lengths), THUMB.radius
    np.testing.assert_allclose(joint.I_com, m * r**2 / 4 + m * length**2 / 12, rtol=1e-14)
    np.testing.assert_allclose(com.I_com, m * r**2 / 4 + m * length**2 / 3, rtol=1e-14)


@settings(max_examples=20, deadline=None)
@given(angles, angles)
def test_tip_jacobian_and_bias_vs_finite_differences(q, qd):
    chain = PlanarChain(INDEX)
    q, qd = np.array(q), np.array(qd)
    h = 1e-6
    jac_fd = np.stack([(chain.tip(q + h * e) - chain.tip(q - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
    np.testing.assert_allclose(chain.tip_jacobian(q), jac_fd, rtol=1e-6, atol=1e-10)
    # Jdot qd = d/dt (J qd) along q + qd t
    jd_fd = (chain.tip_jacobian(q + h * qd) @ qd - chain.tip_jacobian(q - h * qd) @ qd) / (2 * h)
    np.testing.assert_allclose(chain.tip_bias_acceleration(q, qd), jd_fd, rtol=1e-5, atol=1e-9)
    pts = chain.joint_positions(q)
    np.testing.assert_allclose(pts[-1], chain.tip(q), atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(np.diff(pts, axis=0), axis=1), INDEX.lengths, rtol=1e-12)


def test_ik_two_link_round_trip_and_branches():
    chain = PlanarChain(THUMB)
    tips = np.array([[0.035, 0.060], [0.0495, 0.060], [0.05, -0.02]])
    for elbow in (1.0, -1.0):
        q = ik_two_link(tips, chain.L, elbow)
        np.testing.assert_allclose(chain.tip(q), tips, atol=1e-14)
        assert np.all(np.sign(q[:, 1]) == elbow)
    with pytest.raises(KinematicsError, match="out of reach"):
        ik_two_link(np.array([[0.1, 0.0]]), chain.L, 1.0)


def test_ik_three_link_coupled_round_trip():
    chain = PlanarChain(INDEX)
    tips = np.array([[0.065, 0.080], [0.010, 0.060], [0.04, 0.07]])
    q = ik_three_link_coupled(tips, chain.L, 2.0 / 3.0, np.radians(110))
    np.testing.assert_allclose(chain.tip(q), tips, atol=1e-13)
    np.testing.assert_allclose(q[:, 2], 2.0 / 3.0 * q[:, 1], rtol=1e-14)
    with pytest.raises(KinematicsError, match="outside the distances"):
        ik_three_link_coupled(np.array([[0.2, 0.0]]), chain.L, 2.0 / 3.0, np.radians(110))


def test_bad_parameters_name_the_key():
    with pytest.raises(ConfigError, match=r"index\.masses"):
        ChainParams(lengths=(0.04, 0.04), masses=(0.1,), name="index")
    with pytest.raises(ConfigError, match="inertia_about"):
        ChainParams(lengths=(0.04,), masses=(0.1,), inertia_about="tip")
    with pytest.raises(ConfigError, match="lengths"):
        ChainParams(lengths=(0.04, -0.01), masses=(0.1, 0.1))
