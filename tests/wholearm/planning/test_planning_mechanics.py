"""The planner's model: feature gaps and their Jacobian (eq. 1 rows), the Newton projection, eq. 1 rates, the
3-contact equilibrium and its stability, on the asymmetric hexagon task's G_init.

Independent references: central finite differences (h = 1e-7; tolerance 1e-6 relative to the entries), a cvxpy
LP of eq. 2 with the three contacts (solver CLARABEL, tolerance 1e-6 N m), and the potential energy of gravity
and of the applied torque along the contact family (its first derivative vanishes at the equilibrium torque,
tolerance 1e-6 J/rad; its second derivative equals the stiffness within 1 %).
"""

from __future__ import annotations

import itertools

import cvxpy as cp
import numpy as np
import pytest

from ilcframe.wholearm.mechanics.statics import statics_problem
from ilcframe.wholearm.planning.features import split


def _touching(mech, q):
    return mech.geo.touching(q, mech.rig.mechanics.contact_tol_m)


def test_initial_grasp_contacts(setups, asym_mech):
    q0 = setups["asym_hexagon"].q_init
    C = _touching(asym_mech, q0)
    labels = sorted(f.label() for f in C)
    # the object rests on its edge 4 (vertices 4 and 5 on the floor), each finger touches one object vertex
    assert labels == sorted(
        ["obj v4 on floor e2", "obj v5 on floor e2", "obj v2 on left e0", "obj v0 on right e2"]
    )
    assert np.all(np.abs(asym_mech.geo.gaps(C, q0)) <= 1.1e-5)  # held_configuration leaves a 1e-5 m gap


def test_gap_jacobian_matches_finite_differences(setups, asym_mech, rng):
    q0 = setups["asym_hexagon"].q_init
    C = _touching(asym_mech, q0)
    for _ in range(5):
        q = q0 + rng.normal(0, [0.02, 0.02, 0.002, 0.002, 0.02])
        J = asym_mech.geo.gap_jacobian(C, q)
        # the rows are exact at g = 0; away from contact the analytic row omits omega * gap, O(|gap|)
        gaps = asym_mech.geo.gaps(C, q)
        h = 1e-7
        Jn = np.zeros_like(J)
        order = [2, 3, 4, 0, 1]  # jacobian columns: x, y, phi, theta_left, theta_right
        for c, i in enumerate(order):
            d = np.zeros(5)
            d[i] = h
            Jn[:, c] = (asym_mech.geo.gaps(C, q + d) - asym_mech.geo.gaps(C, q - d)) / (2 * h)
        bound = 1e-6 + np.abs(gaps)[:, None] * 1.0  # |omega| = 1 per unit rate
        assert np.all(np.abs(J - Jn) <= bound)


def test_projection_closes_the_kept_contacts_and_eq1_rates_match_the_path(setups, asym_mech):
    q0 = setups["asym_hexagon"].q_init
    S = _touching(asym_mech, q0)
    V = 0
    p = asym_mech.project(S, q0, V)
    assert p.ok and np.max(np.abs(asym_mech.geo.gaps(S, p.q))) <= 1e-10
    # eq. 1 velocity vs the finite difference of projected configurations along theta_V
    h = 1e-6
    qa, qb = p.q.copy(), p.q.copy()
    qa[V] -= h
    qb[V] += h
    dq = (asym_mech.project(S, qb, V).q - asym_mech.project(S, qa, V).q) / (2 * h)
    np.testing.assert_allclose(asym_mech.qdot(S, p.q, V, 1.0), dq, atol=1e-5)
    # sliding on the floor: y and phi stay, the object moves right when the left finger turns clockwise
    assert abs(dq[3]) < 1e-9 and abs(dq[4]) < 1e-9 and dq[2] < 0


def test_torque_range_brackets_the_equilibrium_forces(setups, asym_mech):
    q0 = asym_mech.project(
        _touching(asym_mech, setups["asym_hexagon"].q_init), setups["asym_hexagon"].q_init, 0
    ).q
    S = _touching(asym_mech, q0)
    tr = asym_mech.torque_range(S, q0, 1)
    assert tr.feasible and tr.tau_min < tr.tau_max
    theta, pose = split(q0)
    prob = statics_problem(asym_mech.rig, asym_mech.obj, asym_mech.geo.contacts_at(S, q0), theta, pose, 1)
    A = np.vstack([prob.G, -prob.J_T[None, :]])
    for tau, f in ((tr.tau_min, tr.f_at_min), (tr.tau_max, tr.f_at_max)):
        np.testing.assert_allclose(A @ f, np.r_[-prob.g_O, prob.g_T - tau], atol=1e-6)


def _three_contact_cases(setups, mech):
    q0 = setups["asym_hexagon"].q_init
    C = _touching(mech, q0)
    for S in itertools.combinations(C, 3):
        S = mech.geo.ordered(S)
        for V in (0, 1):
            if any(f.finger == 1 - V for f in S):
                yield q0, S, V


def test_three_contact_equilibrium_torque_matches_an_lp(setups, asym_mech):
    n = 0
    for q, S, V in _three_contact_cases(setups, asym_mech):
        T = 1 - V
        tau, f, _ = asym_mech.equilibrium_torque(S, q, T)
        theta, pose = split(q)
        p = statics_problem(asym_mech.rig, asym_mech.obj, asym_mech.geo.contacts_at(S, q), theta, pose, T)
        fv, tv = cp.Variable(3), cp.Variable()
        cons = [p.G @ fv == -p.g_O, -p.J_T @ fv == p.g_T - tv, fv >= -1e3]
        lo = cp.Problem(cp.Minimize(tv), cons)
        lo.solve(solver="CLARABEL")
        hi = cp.Problem(cp.Maximize(tv), cons)
        hi.solve(solver="CLARABEL")
        assert lo.value == pytest.approx(tau, abs=1e-6) and hi.value == pytest.approx(tau, abs=1e-6)
        np.testing.assert_allclose(fv.value, f, atol=1e-5)
        n += 1
    assert n >= 4


def _potential(mech, q, T, tau):
    """Gravity potential of object and torque finger minus the work of the constant torque tau (J)."""
    g = mech.rig.gravity
    com = mech.geo.world_com(q)
    f = mech.rig.fingers[T]
    link_com = np.array([[np.cos(q[T]), -np.sin(q[T])], [np.sin(q[T]), np.cos(q[T])]]) @ f.com + f.joint
    return -(mech.obj.mass * g @ com + f.mass * g @ link_com) - tau * q[T]


def _on_family(mech, S, q, T, dth):
    """The configuration of the 3-contact family at theta_T + dth (theta_V fixed): the contacts re-closed."""
    guess = q.copy()
    guess[T] += dth
    for _ in range(20):
        A = mech.geo.gap_jacobian(S, guess)[:, [0, 1, 2]]
        guess[2:5] -= np.linalg.solve(A, mech.geo.gaps(S, guess))
    return guess


def test_family_stiffness_is_the_curvature_of_the_potential(setups, asym_mech):
    checked = 0
    for q0, S, V in _three_contact_cases(setups, asym_mech):
        T = 1 - V
        q = asym_mech.project(S, q0, V).q
        tau = asym_mech.equilibrium_torque(S, q, T)[0]
        k = asym_mech.family_stiffness(S, q, V)
        if not np.isfinite(k) or abs(k) < 1e-3:
            continue
        h = 1e-5
        U = [_potential(asym_mech, _on_family(asym_mech, S, q, T, d), T, tau) for d in (-h, 0.0, h)]
        dU = (U[2] - U[0]) / (2 * h)
        d2U = (U[2] - 2 * U[1] + U[0]) / h**2
        assert abs(dU) < 1e-6  # equilibrium: the potential is stationary along the family
        assert d2U == pytest.approx(k, rel=1e-2)  # its curvature is the stiffness (its sign: stability)
        checked += 1
    assert checked >= 2
