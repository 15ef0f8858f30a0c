"""The one-call analysis agrees with its parts (contacts, eq. 1, eqs. 2-5)."""

from __future__ import annotations

import numpy as np
import pytest

from ilcframe.wholearm.mechanics.contacts import detect_contacts
from ilcframe.wholearm.mechanics.kinematics import grasp_matrix, normal_jacobians, solve_motion
from ilcframe.wholearm.mechanics.quasistatic import analyse_grasp, motion
from ilcframe.wholearm.mechanics.scene import scene_of
from ilcframe.wholearm.mechanics.statics import statics_problem
from ilcframe.wholearm.mechanics.statics_lp import torque_range_solver


def test_analysis_matches_parts(rig, regular, leaning):
    theta, pose = leaning(rig, regular, -np.deg2rad(15), 2)
    solver = torque_range_solver(rig)
    a = analyse_grasp(rig, regular, theta, pose, solver)
    cs = detect_contacts(scene_of(rig, regular, theta, pose), rig.mechanics.contact_tol_m)
    assert [(c.body, c.vertex, c.edge) for c in a.contacts] == [(c.body, c.vertex, c.edge) for c in cs]
    np.testing.assert_array_equal(a.G, grasp_matrix(cs, pose))
    np.testing.assert_array_equal(a.J, normal_jacobians(cs, rig.joints))
    assert a.velocity_finger == 1 and a.modes.ranks == (3, 2)  # Fig. 2(a): the rank rule
    ref = solver.solve(statics_problem(rig, regular, cs, theta, pose, 0))
    assert a.torque_range.feasible == ref.feasible
    m = motion(a, 0.05)
    ref_m = solve_motion(a.G, a.J[:, 1], a.J[:, 0], 0.05)
    np.testing.assert_array_equal(m.xdot_O, ref_m.xdot_O)
    forced = analyse_grasp(rig, regular, theta, pose, solver, velocity_finger=0)
    assert forced.velocity_finger == 0 and forced.modes.strategy == "given" and forced.modes.ranks == (3, 2)


def test_analysis_of_held_grasp(rig, asym, asym_held):
    theta, pose = asym_held
    a = analyse_grasp(rig, asym, theta, pose, torque_range_solver(rig), tie_break="keep", current=0)
    assert a.modes.tie and a.velocity_finger == 0
    assert a.torque_range.feasible and a.torque_range.tau_min < 0 < a.torque_range.tau_max
    m = motion(a, 0.1)  # left finger opening: the object follows it leftwards along the floor
    assert m.xdot_O[0] < 0 and m.xdot_O[1] == pytest.approx(0.0, abs=1e-12)
