"""Property test over seeds: every accepted subgoal and every sample of the references
satisfies equilibrium and contact consistency, on the grid the learning campaign expects.

Per plan (both tasks, seeds drawn by hypothesis, the reduced planner budget):
- grid: N = 602 samples of dt = 0.01 s for T = 6.01 s; shapes as documented in ``Plan``;
- subgoals: their touching contacts are closed (|gap| <= 1e-9 m after projection, <= contact tolerance as
  detected), nothing penetrates deeper than the planner's penetration tolerance (1e-5 m), and the motion
  leaving each subgoal starts in equilibrium (non-empty torque range, eqs. 2-3);
- quasi-static samples: the kept contacts are closed (|gap| <= 1e-9 m), nothing penetrates (>= -1e-5 m), the
  torque range is non-empty and trial 1's torque lies inside it; eq. 1 holds (G^T xdot - J thetadot = 0 within
  1e-8 m/s on the kept contacts);
- references: theta_v is the planned angle of whichever finger is velocity-controlled, still for the
  configured hold after every switch and at the end; trials 1 and 2 differ at every sample; the switch times
  are where velocity_finger changes; the final object pose lies within the task's goal tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ilcframe.wholearm.mechanics.modes import ManipulationMode
from ilcframe.wholearm.planning.plan_file import features_from_rows
from ilcframe.wholearm.planning.planner import plan_task
from ilcframe.wholearm.planning.primitives import CLOSED_TOL_M


def check_plan(bundle, setup, mech):
    plan, info, det = bundle.plan, bundle.info, bundle.details
    N = 602
    assert plan.t.shape == (N,) and abs(plan.dt - 0.01) < 1e-12 and abs(plan.duration - 6.01) < 1e-9
    for name, shape in (
        ("velocity_finger", (N,)),
        ("theta_v", (N,)),
        ("thetadot_v", (N,)),
        ("tau_trial1", (N,)),
        ("tau_trial2", (N,)),
        ("tau_range", (N, 2)),
        ("manipulation_mode", (N,)),
        ("object_pose", (N, 3)),
    ):
        assert getattr(plan, name).shape == shape, name
    tol = mech.rig.mechanics.contact_tol_m
    # subgoals
    for k, s in enumerate(info["subgoals"]):
        q = np.asarray(s["q"])
        touching = features_from_rows(s["touching_features"])
        assert np.max(np.abs(mech.geo.gaps(touching, q))) <= tol
        assert min(v for b, v in mech.geo.separations(q).items() if b != "links") >= -1.01e-5
        if k + 1 < len(info["subgoals"]) and info["subgoals"][k + 1]["kept_features"]:
            kept = features_from_rows(info["subgoals"][k + 1]["kept_features"])
            V = 0 if info["subgoals"][k + 1]["velocity_finger"] == "left" else 1
            # a motion keeps only features closed at its start: |gap| <= CLOSED_TOL_M (1e-8 m, Newton's tolerance
            # with room for rounding; a subgoal whose contacts cannot all be closed at once keeps its gaps)
            assert np.max(np.abs(mech.geo.gaps(kept, q))) <= CLOSED_TOL_M
            m = info["subgoals"][k + 1]["motion"]
            if m["kind"] == "kinematic":
                assert mech.torque_range(kept, q, 1 - V).feasible
    # quasi-static samples
    theta, qdot, edge = det["theta"], det["qdot"], det["edge"].astype(int)
    qs = np.flatnonzero(plan.manipulation_mode == ManipulationMode.QUASI_STATIC)
    assert len(qs) > N // 4  # enough samples checked below (a roll spends much of its time caging or pushed)
    for i in qs:
        kept = features_from_rows(info["subgoals"][edge[i]]["kept_features"])
        if not kept:
            continue  # a hold in front of a simulated part
        q = np.r_[theta[i], plan.object_pose[i]]
        assert np.max(np.abs(mech.geo.gaps(kept, q))) <= 1e-9, i
        assert min(v for b, v in mech.geo.separations(q).items() if b != "links") >= -1.01e-5, i
        lo, hi = plan.tau_range[i]
        assert lo <= plan.tau_trial1[i] + 1e-9 and plan.tau_trial1[i] <= hi + 1e-9, i
        J = mech.geo.gap_jacobian(kept, q)
        assert np.max(np.abs(J @ np.r_[qdot[i, 2:5], qdot[i, :2]])) <= 1e-8, i
    # references
    V = plan.velocity_finger
    sim = np.isin(plan.manipulation_mode, (ManipulationMode.DYNAMIC, ManipulationMode.CAGING)) & (det["kind_code"] > 1)
    planned_v = theta[np.arange(N), V]
    np.testing.assert_allclose(planned_v[~sim], plan.theta_v[~sim], atol=1e-12)
    # in a simulated part theta_v is the command; the simulated angle lags it by the servo's compliance
    assert np.all(np.abs(planned_v[sim] - plan.theta_v[sim]) < np.deg2rad(2.0))
    switch_idx = np.flatnonzero(np.diff(V) != 0) + 1
    np.testing.assert_allclose(plan.switch_times, plan.t[switch_idx])
    assert len(plan.switch_times) >= setup.task.goal.min_swaps
    hold = round(bundle.info["planner"]["reference"]["hold_after_switch_s"] / plan.dt)
    final = round(bundle.info["planner"]["reference"]["final_hold_s"] / plan.dt)
    for i in switch_idx:  # the new velocity finger stays still after a switch
        assert not plan.thetadot_v[i : i + hold].any() and np.ptp(plan.theta_v[i : i + hold]) == 0.0
    assert not plan.thetadot_v[N - final :].any()
    assert np.all(plan.tau_trial1 != plan.tau_trial2)
    goal = setup.goal_pose
    end = plan.object_pose[-1]
    assert np.hypot(*(end[:2] - goal[:2])) <= setup.task.goal.tol_position_m
    assert abs((end[2] - goal[2] + np.pi) % (2 * np.pi) - np.pi) <= np.deg2rad(
        setup.task.goal.tol_orientation_deg
    )


@pytest.mark.parametrize("name", ["asym_hexagon", "regular_hexagon"])
def test_fixture_plans_are_consistent(plans, setups, name):
    from ilcframe.wholearm.planning.mechanics import Mechanics

    s = setups[name]
    check_plan(plans[name], s, Mechanics(s.rig, s.obj))


@pytest.mark.slow
@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(1, 10**6), which=st.sampled_from(["asym_hexagon", "regular_hexagon"]))
def test_plans_over_seeds_are_consistent(setups, make_task, make_planner, seed, which):
    from ilcframe.wholearm.planning.mechanics import Mechanics

    s = setups[which]
    bundle = plan_task(make_task(which), make_planner(seed))
    check_plan(bundle, s, Mechanics(s.rig, s.obj))


def test_a_plan_with_a_dynamic_push(dynamic_plan, setups):
    """A plan whose path contains a simulated push (found among a few seeds with a push-friendly search)."""
    from ilcframe.wholearm.planning.mechanics import Mechanics

    s = setups["asym_hexagon"]
    b = dynamic_plan
    check_plan(b, s, Mechanics(s.rig, s.obj))
    plan = b.plan
    pushes = [
        (k, x["motion"])
        for k, x in enumerate(b.info["subgoals"])
        if x.get("motion", {}).get("kind") == "dynamic"
    ]
    assert pushes
    for k, m in pushes:
        t1 = b.info["subgoals"][k]["time_s"]
        sel = (plan.t >= t1 - m["duration_s"] - 1e-9) & (plan.t < t1 - 1e-9)
        assert sel.sum() == round(m["duration_s"] / plan.dt)
        # constant beyond the range during the push (the paper's dynamic manipulation), trial 2 further out
        np.testing.assert_allclose(plan.tau_trial1[sel], m["tau_Nm"])
        assert np.all(plan.manipulation_mode[sel] == ManipulationMode.DYNAMIC)
        sign = np.sign(plan.tau_trial2[sel] - plan.tau_trial1[sel])
        assert np.all(sign == sign[0]) and np.all(sign != 0)
