"""Open-loop execution in the Pymunk rig.

Configured like the planner's model, each task's plan passes through every planned contact state (each path
subgoal's contacts touch within 1 mm at some sample within +-0.1 s of its planned time; every quasi-static
sample keeps its planned contacts in at least 95 % of the samples) and ends inside the goal's tolerance (5 mm,
2 deg; measured on these seed-0 plans: asymmetric 0.6 mm / 0.2 deg, regular 1.8 mm / 1.6 deg, where the
velocity finger's servo lags ~0.6 deg under load). With the object twice as heavy the trial-1 torques no
longer hold it: it falls back onto its edge and misses the goal by more than 10 deg (measured 13.3 / 13.4 deg)
- the error the learning campaign has to remove.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ilcframe.wholearm.planning.open_loop import run_open_loop


@pytest.mark.parametrize("name", ["asym_hexagon", "regular_hexagon"])
def test_matched_rig_follows_the_plan_to_the_goal(plans, setups, name):
    s = setups[name]
    r = run_open_loop(plans[name], s.rig, s.obj)
    assert r.all_subgoals_passed, r.subgoals_passed
    assert r.sample_agreement >= 0.95
    assert r.final_position_error_m <= s.task.goal.tol_position_m
    assert np.rad2deg(r.final_orientation_error_rad) <= s.task.goal.tol_orientation_deg
    assert r.pose.shape == (602, 3) and r.theta.shape == (602, 2)


@pytest.mark.parametrize("name", ["asym_hexagon", "regular_hexagon"])
def test_heavier_object_measurably_misses(plans, setups, name):
    s = setups[name]
    heavy = dataclasses.replace(s.obj, mass=2 * s.obj.mass, inertia_com=2 * s.obj.inertia_com)
    matched = run_open_loop(plans[name], s.rig, s.obj)
    r = run_open_loop(plans[name], s.rig, heavy)
    assert np.rad2deg(r.final_orientation_error_rad) > 10.0
    assert r.rms_orientation_error_rad > 3 * matched.rms_orientation_error_rad
    assert not r.all_subgoals_passed


@pytest.mark.slow
def test_plan_with_a_dynamic_push_executes(dynamic_plan, setups):
    s = setups["asym_hexagon"]
    r = run_open_loop(dynamic_plan, s.rig, s.obj)
    assert r.all_subgoals_passed, r.subgoals_passed
    assert r.final_position_error_m <= s.task.goal.tol_position_m
    assert np.rad2deg(r.final_orientation_error_rad) <= s.task.goal.tol_orientation_deg
