"""Eqs. 2-3: the torque range by LP (cvxpy reference, direct Clarabel), against an analytic case and scipy linprog."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from ilcframe.errors import ConfigError
from ilcframe.wholearm.mechanics.contacts import detect_contacts
from ilcframe.wholearm.mechanics.grasp import held_configuration
from ilcframe.wholearm.mechanics.scene import scene_of
from ilcframe.wholearm.mechanics.statics import (
    StaticsProblem,
    equilibrium_forces,
    finger_gravity_term,
    object_gravity_wrench,
    statics_problem,
)
from ilcframe.wholearm.mechanics.statics_lp import ClarabelTorqueRange, CvxpyTorqueRange, torque_range_solver

MARGIN, CAP, LIM = 0.01, 1000.0, 7.0


def solvers(**kw):
    return {
        "cvxpy-CLARABEL": CvxpyTorqueRange(LIM, solver="CLARABEL", force_margin=MARGIN, force_cap=CAP, **kw),
        "cvxpy-HIGHS": CvxpyTorqueRange(LIM, solver="HIGHS", force_margin=MARGIN, force_cap=CAP, **kw),
        "clarabel": ClarabelTorqueRange(LIM, force_margin=MARGIN, force_cap=CAP, **kw),
    }


def linprog_range(p: StaticsProblem) -> tuple[float, float] | None:
    """Independent reference: eq. 2 as two scipy HiGHS LPs over x = [f, tau]."""
    n = p.n
    A = np.vstack([np.hstack([p.G, np.zeros((3, 1))]), np.r_[-p.J_T, 1.0][None, :]])
    b = np.r_[-p.g_O, p.g_T]
    bounds = [(MARGIN, CAP)] * n + [(-LIM, LIM)]
    out = []
    for sign in (1.0, -1.0):
        r = linprog(np.r_[np.zeros(n), sign], A_eq=A, b_eq=b, bounds=bounds, method="highs")
        if r.status == 2:
            return None
        out.append(r.x[-1])
    return out[0], out[1]


def block_problem(a, h_T, h_V, lever_T, m=0.353, g=9.5, g_T=0.02, g_V=-0.03, J_V=0.08) -> StaticsProblem:
    """A block on two floor contacts at x = -a, +a (normals up) with its centre of mass at the origin, pushed
    horizontally by the torque finger from the left at height h_T (normal +x) and held from the right at height
    h_V (normal -x); the torque finger's normal Jacobian at its contact is ``lever_T``."""
    G = np.array([[0.0, 0.0, 1.0, -1.0], [1.0, 1.0, 0.0, 0.0], [-a, a, -h_T, h_V]])
    return StaticsProblem(
        G, np.array([0.0, 0.0, lever_T, 0.0]), np.array([0.0, 0.0, 0.0, J_V]), np.array([0.0, -m * g, 0.0]), g_T, g_V
    )


def test_analytic_block():
    # Hand solution: f3 = f4 = f, f1 + f2 = m g, a (f2 - f1) = (h_T - h_V) f, tau = g_T + lever_T f.
    # f >= margin and f1 >= margin give f in [margin, a (m g - 2 margin) / (h_T - h_V)].
    a, hT, hV, lever, m, g, gT = 0.03, 0.05, 0.02, 0.12, 0.353, 9.5, 0.02
    p = block_problem(a, hT, hV, lever, m, g, gT)
    f_max = a * (m * g - 2 * MARGIN) / (hT - hV)
    for name, s in solvers().items():
        r = s.solve(p)
        assert r.feasible, name
        assert r.tau_min == pytest.approx(gT + lever * MARGIN, abs=1e-7), name
        assert r.tau_max == pytest.approx(gT + lever * f_max, abs=1e-7), name
        np.testing.assert_allclose(r.f_at_max, [MARGIN, m * g - MARGIN, f_max, f_max], atol=1e-6)
    # with the velocity finger's torque g_V + J_V f limited to 7 N m: f <= (7 - g_V) / J_V
    p2 = block_problem(a, hT, hV, lever, m, g, gT, J_V=0.3)
    s = ClarabelTorqueRange(LIM, force_margin=MARGIN, force_cap=1e6, limit_velocity_finger=True)
    r = s.solve(StaticsProblem(p2.G, p2.J_T, p2.J_V, p2.g_O, p2.g_T, p2.g_V))
    f_lim = min(f_max, (LIM - p2.g_V) / 0.3)
    assert r.tau_max == pytest.approx(gT + lever * f_lim, abs=1e-6)
    c = CvxpyTorqueRange(LIM, force_margin=MARGIN, force_cap=1e6, limit_velocity_finger=True).solve(p2)
    assert c.tau_max == pytest.approx(r.tau_max, abs=1e-6)


def test_tau_limit_bounds_the_range(rig, regular):
    # symmetric grasp of the regular hexagon: squeezing never tips it, so the bound is the actuator limit
    theta, pose = held_configuration(rig, regular)
    cs = detect_contacts(scene_of(rig, regular, theta, pose), 5e-4)
    r = torque_range_solver(rig).solve(statics_problem(rig, regular, cs, theta, pose, 1))
    assert r.tau_max == pytest.approx(rig.tau_limit, abs=1e-6)


@pytest.mark.parametrize("obj_name", ["asym", "regular"])
@pytest.mark.parametrize("torque_finger", [0, 1])
def test_backends_agree_on_configured_grasps(request, rig, obj_name, torque_finger):
    obj = request.getfixturevalue(obj_name)
    theta, pose = held_configuration(rig, obj)
    cs = detect_contacts(scene_of(rig, obj, theta, pose), 5e-4)
    p = statics_problem(rig, obj, cs, theta, pose, torque_finger)
    ref = linprog_range(p)
    for name, s in solvers().items():
        r = s.solve(p)
        assert r.feasible, name
        assert r.tau_min == pytest.approx(ref[0], abs=1e-6), name
        assert r.tau_max == pytest.approx(ref[1], abs=1e-6), name
        for f, tau in ((r.f_at_min, r.tau_min), (r.f_at_max, r.tau_max)):  # the returned forces are in equilibrium
            np.testing.assert_allclose(p.G @ f, -p.g_O, atol=1e-6)
            assert -p.J_T @ f == pytest.approx(p.g_T - tau, abs=1e-6)
            assert np.all(f >= MARGIN - 1e-7)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 7))
def test_backends_agree_on_random_problems(seed, n):
    rng = np.random.default_rng(seed)
    p = StaticsProblem(
        rng.normal(size=(3, n)),
        rng.normal(size=n) * 0.1,
        rng.normal(size=n) * 0.1,
        rng.normal(size=3),
        float(rng.normal()) * 0.1,
        0.0,
    )
    ref = linprog_range(p)
    for name, s in solvers().items():
        r = s.solve(p)
        assert r.feasible == (ref is not None), name
        if ref is not None:
            assert r.tau_min == pytest.approx(ref[0], abs=1e-5), name
            assert r.tau_max == pytest.approx(ref[1], abs=1e-5), name
        else:
            assert np.isnan(r.tau_min) and np.isnan(r.tau_max) and not r.contains(0.0)


def test_infeasible_is_an_empty_range_not_an_exception(rig, asym, asym_held):
    theta, pose = asym_held
    # no contact at all: nothing holds the object up
    p0 = statics_problem(rig, asym, (), theta, pose + np.array([0.0, 0.05, 0.0]), 1)
    # only the left finger and the floor, right finger opened: it cannot balance anything
    cs = detect_contacts(scene_of(rig, asym, theta - [0.0, 0.05], pose), 5e-4)
    p1 = statics_problem(rig, asym, cs, theta, pose, 1)
    for p in (p0, p1):
        for name, s in solvers().items():
            r = s.solve(p)
            assert not r.feasible and np.isnan(r.tau_min) and np.isnan(r.tau_max), name
    f, res = equilibrium_forces(p0, 0.0)  # an empty contact set must not reach scipy's nnls
    assert f.shape == (0,) and res == pytest.approx(np.linalg.norm(np.r_[p0.g_O, p0.g_T]), rel=1e-12)


def test_equilibrium_forces_unique_case(rig, asym, asym_held):
    theta, pose = asym_held
    cs = detect_contacts(scene_of(rig, asym, theta, pose), 5e-4)
    p = statics_problem(rig, asym, cs, theta, pose, 1)
    r = torque_range_solver(rig).solve(p)
    tau = 0.5 * (r.tau_min + r.tau_max)
    f, res = equilibrium_forces(p, tau)
    A = np.vstack([p.G, -p.J_T[None, :]])
    np.testing.assert_allclose(f, np.linalg.solve(A, np.r_[-p.g_O, p.g_T - tau]), rtol=1e-10)
    assert res < 1e-12
    # the forces vary linearly between the LP's end points
    np.testing.assert_allclose(f, 0.5 * (r.f_at_min + r.f_at_max), rtol=1e-5)
    _, res_out = equilibrium_forces(p, r.tau_max + 0.5)
    assert res_out > 1e-3


def test_gravity_terms(rig, asym):
    # g_O: weight at the centre of mass; its moment about the origin is r x F
    pose = np.array([0.01, 0.05, 0.4])
    gO = object_gravity_wrench(asym, pose, rig.gravity)
    r = np.array([[np.cos(0.4), -np.sin(0.4)], [np.sin(0.4), np.cos(0.4)]]) @ asym.com
    np.testing.assert_allclose(gO, [0.0, asym.mass * rig.gravity[1], r[0] * asym.mass * rig.gravity[1]], atol=1e-15)
    # g(theta) = m |g| d cos(theta) for a link with its centre of mass on its axis (d = 0.075 m)
    for th in (0.3, np.pi / 2, 2.5):
        assert finger_gravity_term(rig, 0, th) == pytest.approx(0.08 * -rig.gravity[1] * 0.075 * np.cos(th), abs=1e-15)


def test_parametrised_problem_is_reused_and_sized(rig, asym, asym_held):
    theta, pose = asym_held
    s = torque_range_solver(rig, "cvxpy")
    problem_object = s.problem
    assert s.problem.is_dpp() and s.solver == "CLARABEL"
    cs = detect_contacts(scene_of(rig, asym, theta, pose), 5e-4)
    ps = [statics_problem(rig, asym, cs, theta + np.array([0.0, dt]), pose, 1) for dt in (0.0, 1e-4, 2e-4)]
    out = s.solve_many(ps)
    assert s.problem is problem_object and all(r.feasible for r in out)
    with pytest.raises(ConfigError, match="max_contacts"):
        CvxpyTorqueRange(LIM, max_contacts=3).solve(ps[0])
    with pytest.raises(ConfigError, match="lp_backend"):
        torque_range_solver(rig, "simplex")
