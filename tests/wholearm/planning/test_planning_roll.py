"""The roll task (docs/planner_roll.md): the regular hexagon rolled 60 deg about a floor vertex onto its next
edge, on the rig with a 10 mm stop on the floor (conf/rig/two_finger_stop.yaml, conf/task/regular_hexagon_roll.yaml).

One plan, made once: the default planner (conf/planner/default.yaml) with seed 4 and ``max_time_s`` raised to
120 s, so the budget that ends the search is the subgoal / expansion count and the network is the same on any
machine (seed 4 reaches the goal after 264 subgoals, about 17 s here; most seeds need more than the default
budget, see the doc). Checked:

- the plan passes the same consistency checks as the tilt tasks (``check_plan`` of test_planning_plan.py:
  every quasi-static sample keeps its contacts (|gap| <= 1e-9 m), satisfies eq. 1 (1e-8 m/s) and has trial 1's
  torque inside a non-empty torque range; holds after control-mode swaps; the end within the goal tolerance);
- it is a roll: the planned orientation turns by >= 50 deg (60 deg planned, 2 deg goal tolerance); the object's
  centre of mass passes to the left of the pivot vertex 4 (gravity turns it on: the condition of caging); the
  final pose rests on edge 3 (both its vertices within 1e-9 m of the floor in the model);
- at least one control-mode swap, and the path uses a simulated dynamic push and a caging release;
- open loop in the Pymunk rig configured like the model (trial-1 references, no learning), the object ends
  within the goal tolerance (5 mm, 2 deg; measured 0.07 mm / 0.01 deg) with both vertices of edge 3 on the floor
  (within 1 mm, Pymunk's own contact geometry, independent of the planner's model); >= 95 % of the quasi-static
  samples keep their planned contacts (measured 99.7 %);
- the stop is what makes it roll: the same references run open loop on the default rig (no stop) end more than
  20 deg short of the goal (measured: the object never rolls over).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from wholearm.planning.test_planning_plan import check_plan

from ilcframe.wholearm.mechanics.geometry import rot
from ilcframe.wholearm.planning.mechanics import Mechanics
from ilcframe.wholearm.planning.open_loop import run_open_loop
from ilcframe.wholearm.planning.planner import plan_task
from ilcframe.wholearm.planning.task import load_group, setup_task

TASK = "regular_hexagon_roll"
SEED = 4


@pytest.fixture(scope="module")
def roll_setup(make_task):
    return setup_task(make_task(TASK))


@pytest.fixture(scope="module")
def roll_plan(make_task):
    from omegaconf import OmegaConf

    from ilcframe.experiment import typed_section
    from ilcframe.wholearm.planning.config import PlannerConfig

    raw = OmegaConf.merge(load_group("planner", "default"), {"search": {"seed": SEED, "max_time_s": 120.0}})
    return plan_task(make_task(TASK), typed_section(raw, PlannerConfig, "planner"))


@pytest.fixture(scope="module")
def roll_open_loop(roll_plan, roll_setup):
    return run_open_loop(roll_plan, roll_setup.rig, roll_setup.obj)


def _edge_heights(obj, pose: np.ndarray, edge: int) -> np.ndarray:
    """World y (2,) of the two vertices of ``edge`` at object pose (3,)."""
    n = len(obj.vertices)
    v = obj.vertices[[edge, (edge + 1) % n]] @ rot(pose[2]).T + pose[:2]
    return v[:, 1]


@pytest.mark.slow
def test_roll_plan_is_consistent(roll_plan, roll_setup):
    check_plan(roll_plan, roll_setup, Mechanics(roll_setup.rig, roll_setup.obj))


def test_roll_turns_the_object_onto_its_next_edge(roll_plan, roll_setup):
    plan = roll_plan.plan
    phi = np.unwrap(plan.object_pose[:, 2])
    assert np.rad2deg(phi[-1] - phi[0]) >= 50.0
    assert roll_setup.task.initial.rest_edge == 4 and roll_setup.task.goal.rest_edge == 3
    # rests on edge 3 at the end, on edge 4 at the start (model configurations, contacts closed to 1e-9 m)
    np.testing.assert_allclose(_edge_heights(roll_setup.obj, plan.object_pose[-1], 3), 0.0, atol=1e-9)
    np.testing.assert_allclose(_edge_heights(roll_setup.obj, plan.object_pose[0], 4), 0.0, atol=1e-9)
    # the centre of mass crosses over the pivot (vertex 4): gravity turns the object on past ~30 deg
    com = roll_setup.obj.com
    com_x = np.array([(rot(p[2]) @ com)[0] + p[0] for p in plan.object_pose])
    pivot_x = np.array([(rot(p[2]) @ roll_setup.obj.vertices[4])[0] + p[0] for p in plan.object_pose])
    assert (com_x[0] > pivot_x[0]) and np.any(com_x < pivot_x - 1e-3)


def test_roll_switches_modes_and_uses_dynamic_and_caging(roll_plan):
    plan = roll_plan.plan
    assert len(plan.switch_times) >= 1 and roll_plan.info["n_swaps"] >= 1
    used = set(plan.mode_names())
    assert {"quasi-static", "dynamic", "caging"} <= used
    kinds = {s.get("motion", {}).get("kind") for s in roll_plan.info["subgoals"]}
    assert {"dynamic", "caging"} <= kinds  # simulated push and release on the path


def test_roll_open_loop_ends_on_the_next_edge(roll_open_loop, roll_setup):
    r, g = roll_open_loop, roll_setup.task.goal
    assert r.final_position_error_m <= g.tol_position_m
    assert np.rad2deg(r.final_orientation_error_rad) <= g.tol_orientation_deg
    assert r.sample_agreement >= 0.95
    np.testing.assert_allclose(_edge_heights(roll_setup.obj, r.pose[-1], 3), 0.0, atol=1e-3)


def test_without_the_stop_the_same_references_do_not_roll(roll_plan, roll_setup):
    env = tuple((n, p) for n, p in roll_setup.rig.environment if n != "stop")
    assert len(env) == len(roll_setup.rig.environment) - 1
    no_stop = dataclasses.replace(roll_setup.rig, environment=env)
    r = run_open_loop(roll_plan, no_stop, roll_setup.obj)
    assert np.rad2deg(r.final_orientation_error_rad) > 20.0
