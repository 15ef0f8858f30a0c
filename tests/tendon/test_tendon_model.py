"""The 13-state tendon-driven finger model against an independent derivation and data/index_finger.md.

References: the inertia of a point-mass chain is I = sum_i m_i J_i^T J_i with J_i the Jacobian of mass i's
position (written here from the forward kinematics, independently of the mu-formulas in the model);
h_i = sum_jk (dI_ij/dtheta_k - 1/2 dI_jk/dtheta_i) d_j d_k (Christoffel symbols of that I, by finite differences);
moment-arm tables and the smallest eigenvalue of I(theta_0) ~ 3e-6 kg m^2 from data/index_finger.md.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from omegaconf import OmegaConf
from scipy.integrate import solve_ivp

from ilcframe.config.store import compose_group
from ilcframe.errors import ConfigError
from ilcframe.experiment import typed_section
from ilcframe.tendon.model import TendonFinger
from ilcframe.tendon.params import DAMPING_NMS_PER_RAD, DATA_NOTE_DAMPING_NMS_PER_RAD, FingerParams

ROOT = Path(__file__).resolve().parents[2]
THETA0 = np.array([5 * np.pi / 6, np.pi / 2, np.pi / 10])


def chain_inertia_reference(theta: np.ndarray, lengths, masses) -> np.ndarray:
    """sum_i m_i J_i^T J_i for point masses at the link ends; J_i[:, k] = sum_{k<=j<=i} l_j (-sin phi_j, cos phi_j)."""
    phi = np.cumsum(theta)
    I = np.zeros((3, 3))
    for i in range(3):
        J = np.zeros((2, 3))
        for k in range(i + 1):
            for j in range(k, i + 1):
                J[:, k] += lengths[j] * np.array([-np.sin(phi[j]), np.cos(phi[j])])
        I += masses[i] * J.T @ J
    return I


def coriolis_reference(theta: np.ndarray, dtheta: np.ndarray, lengths, masses) -> np.ndarray:
    """Christoffel form of the Lagrangian's velocity terms, dI/dtheta by central differences (h = 1e-6)."""
    eps = 1e-6
    dI = np.stack(
        [
            (
                chain_inertia_reference(theta + eps * e, lengths, masses)
                - chain_inertia_reference(theta - eps * e, lengths, masses)
            )
            / (2 * eps)
            for e in np.eye(3)
        ],
        -1,
    )  # [i, j, k] = dI_ij / dtheta_k
    gamma = dI - 0.5 * np.transpose(dI, (2, 0, 1))  # dI_ij/dth_k - 1/2 dI_jk/dth_i
    return np.einsum("ijk,j,k->i", gamma, dtheta, dtheta)


angles = st.lists(st.floats(-np.pi, np.pi), min_size=3, max_size=3).map(np.array)
rates = st.lists(st.floats(-20, 20), min_size=3, max_size=3).map(np.array)


@settings(max_examples=40, deadline=None)
@given(angles)
def test_inertia_equals_point_mass_chain_and_is_spd(theta):
    p = FingerParams()
    m = TendonFinger(p)
    I = m.inertia(theta)
    ref = chain_inertia_reference(theta, p.link_lengths_m, p.masses_kg)
    np.testing.assert_allclose(I, ref, rtol=1e-12, atol=1e-16)  # same quantity, float64 round-off
    np.testing.assert_array_equal(I, I.T)
    assert np.linalg.eigvalsh(I).min() > 0


def test_inertia_smallest_eigenvalue_at_start_matches_data_note():
    # data/index_finger.md: "the smallest eigenvalue of I(theta) is about 3e-6 kg m^2 (at theta_0)"
    lam = np.linalg.eigvalsh(TendonFinger().inertia(THETA0))
    assert 2.5e-6 < lam.min() < 3.5e-6


@settings(max_examples=30, deadline=None)
@given(angles, rates)
def test_coriolis_equals_christoffel_form_of_the_lagrangian(theta, dtheta):
    p = FingerParams()
    h = TendonFinger(p).coriolis(theta, dtheta)
    ref = coriolis_reference(theta, dtheta, p.link_lengths_m, p.masses_kg)
    # natural scale of the terms: |I| |thetadot|^2; central differences leave ~1e-9 of it (round-off / h)
    scale = np.abs(chain_inertia_reference(theta, p.link_lengths_m, p.masses_kg)).max() * (dtheta @ dtheta)
    np.testing.assert_allclose(h, ref, rtol=0, atol=1e-7 * scale + 1e-18)


@pytest.mark.parametrize("damping", [[0.0, 0.0, 0.0], list(DAMPING_NMS_PER_RAD), list(DATA_NOTE_DAMPING_NMS_PER_RAD)])
def test_energy_balance_of_the_unforced_damped_chain(damping):
    """E(t) + int_0^t thetadot^T b thetadot = E(0) for F = u = 0 (solve_ivp Radau, rtol 1e-10)."""
    m = TendonFinger(FingerParams(damping_nms_per_rad=damping))
    b = np.asarray(damping)
    x0 = np.concatenate([THETA0, [3.0, -4.0, 6.0], np.zeros(7)])

    def rhs(t, y):
        x = y[:13]
        return np.concatenate([m.f(x, np.zeros(7)), [x[3:6] @ (b * x[3:6])]])

    sol = solve_ivp(rhs, (0, 0.3), np.concatenate([x0, [0.0]]), method="Radau", rtol=1e-10, atol=1e-13)
    E = m.kinetic_energy(sol.y[:13].T)
    balance = E + sol.y[13]
    np.testing.assert_allclose(balance, E[0], rtol=1e-7)
    if b.any():  # the damping really dissipates: at half the rate of the slowest mode of I^-1 b at theta_0
        slowest = np.linalg.eigvals(np.linalg.solve(m.inertia(THETA0), np.diag(b))).real.min()
        assert E[-1] < np.exp(-slowest * 0.3) * E[0]


def _fd(fn, z, eps=1e-6):
    return np.stack([(fn(z + eps * e) - fn(z - eps * e)) / (2 * eps) for e in np.eye(z.size)], -1)


states = st.tuples(
    st.lists(st.floats(-1.2, 1.2), min_size=3, max_size=3),
    st.lists(st.floats(-10, 10), min_size=3, max_size=3),
    st.lists(st.floats(0, 20), min_size=7, max_size=7),
    st.lists(st.floats(0, 20), min_size=7, max_size=7),
)


@settings(max_examples=25, deadline=None)
@given(states, st.sampled_from(["constant", "posture"]))
def test_jacobians_match_finite_differences(s, arms):
    th, dth, F, u = (np.asarray(v) for v in s)
    x = np.concatenate([THETA0 + th, dth, F])
    u = np.asarray(u)
    m = TendonFinger(FingerParams(moment_arms=arms))
    for f, jac in (
        (m.f, m.f_jacobians),
        (lambda x, u: m.step(x, u, 0.01), lambda x, u: m.step_jacobians(x, u, 0.01)),
    ):
        A, B = jac(x, u)
        A_fd = _fd(lambda z, f=f: f(z, u), x)
        B_fd = _fd(lambda z, f=f: f(x, z), u)
        # central differences with eps = 1e-6: truncation ~1e-12 relative, round-off ~1e-10 relative
        np.testing.assert_allclose(A, A_fd, atol=1e-6 * np.abs(A_fd).max())
        np.testing.assert_allclose(B, B_fd, atol=1e-6 * np.abs(B_fd).max())


def test_batched_evaluation_equals_row_by_row():
    rng = np.random.default_rng(3)
    m = TendonFinger(FingerParams(moment_arms="posture"))
    X = np.concatenate([THETA0 + rng.normal(0, 0.5, (64, 3)), rng.normal(0, 5, (64, 3)), rng.uniform(0, 9, (64, 7))], 1)
    U = rng.uniform(0, 9, (64, 7))
    fb, sb = m.f(X, U), m.step(X, U, 0.01)
    Ab, Bb = m.step_jacobians(X, U, 0.01)
    for i in (0, 17, 63):
        np.testing.assert_allclose(fb[i], m.f(X[i], U[i]), rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(sb[i], m.step(X[i], U[i], 0.01), rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(Ab[i], m.step_jacobians(X[i], U[i], 0.01)[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(m.step_dense(X, U, 0.01), sb, rtol=1e-12, atol=1e-12)  # dense form = same map
    assert Bb.shape == (64, 13, 7)


def test_step_is_consistent_with_the_continuous_drift():
    """(phi(x, u, dt) - x) / dt -> f(x, u) as dt -> 0, first order: relative error ~ dt / tau_v with the DIP's
    velocity time constant tau_v = I/b ~ 1.5 ms (data/index_finger.md), i.e. ~7e-4 at dt = 1e-6 s."""
    m = TendonFinger()
    x = np.concatenate([THETA0, [1.0, -2.0, 0.5], np.linspace(0.5, 3, 7)])
    u = np.linspace(3, 0, 7)
    f = m.f(x, u)
    errs = [np.abs((m.step(x, u, dt) - x) / dt - f).max() / np.abs(f).max() for dt in (1e-5, 1e-6)]
    assert errs[1] < 1.5e-3 and 8 < errs[0] / errs[1] < 12  # error ratio 10 for dt ratio 10


def test_moment_arms_reproduce_the_data_note_tables():
    # data/index_finger.md, "Moment arms, default: ACC 2011 at theta = 0" (mm)
    table = np.array(
        [
            [8.32, 9.56, -8.30, -8.82, 5.62, 18.76, 4.21],
            [5.76, 4.13, -2.52, -2.52, 0.00, -1.70, -8.30],
            [3.96, 0.00, -0.94, -0.94, 0.00, -1.88, -5.84],
        ]
    )
    const = TendonFinger().moment_arms(THETA0)
    np.testing.assert_allclose(const * 1e3, table, atol=1e-12)
    # "At theta = 0 this gives the default table" (MCP evaluated at theta1 - pi)
    post = TendonFinger(FingerParams(moment_arms="posture")).moment_arms(np.array([np.pi, 0.0, 0.0]))
    np.testing.assert_allclose(post * 1e3, table, atol=1e-12)
    scaled = TendonFinger(FingerParams(moment_arm_scale=1.2)).moment_arms(THETA0)
    np.testing.assert_allclose(scaled, 1.2 * const, rtol=1e-14)


def test_default_config_is_the_schema_defaults():
    # the dataclass is the one home of the defaults: conf/tendon_finger/default.yaml names the schema, nothing more
    assert typed_section(compose_group("tendon_finger", "default"), FingerParams, "tendon_finger") == FingerParams()


@pytest.mark.parametrize(
    "override, key",
    [
        ({"masses_kg": [0.05, 0.04]}, "tendon_finger.masses_kg"),
        ({"moment_arms": "spline"}, "tendon_finger.moment_arms"),
        ({"u_max_n": [1.0] * 6}, "tendon_finger.u_max_n"),
        ({"tau_s": 0.0}, "tendon_finger.tau_s"),
        ({"moment_arms_mm": [[1.0] * 7] * 2}, "tendon_finger.moment_arms_mm"),
    ],
)
def test_bad_finger_config_names_the_key(override, key):
    with pytest.raises(ConfigError) as e:
        typed_section(OmegaConf.create(override), FingerParams, "tendon_finger")
    assert e.value.key == key
