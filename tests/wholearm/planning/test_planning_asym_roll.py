"""The paper's whole manipulation planned (docs/wholearm_roll.md "The plan"): the asymmetric hexagon
rolled 63.8 deg about vertex 4 from edge 4 onto edge 3 (conf/task/asym_hexagon_roll.yaml, the stop rig moved 20 mm
left), with at least three control-mode swaps and quasi-static, dynamic and caging stretches.

One plan, made once: the default planner (a three-swap task: ``multi_swap``'s drawn ties and restarts), seed 0,
``max_time_s`` raised to 120 s so that the clock does not cut the search on a slow machine (measured here: 34
subgoals, one tree, 6 s). It is the plan of ``experiment=wholearm_asym_hexagon_roll``. Checked against references
that do not share the planner's code: the consistency checks of the tilt plans (``check_plan``), the resting edges
from the object's own vertices, and the open-loop run in the Pymunk rig configured like the model.
"""

from __future__ import annotations

import numpy as np
import pytest
from wholearm.planning.test_planning_plan import check_plan

from ilcframe.wholearm.mechanics.geometry import rot
from ilcframe.wholearm.planning.mechanics import Mechanics
from ilcframe.wholearm.planning.open_loop import run_open_loop
from ilcframe.wholearm.planning.task import load_group, setup_task

TASK = "asym_hexagon_roll"


@pytest.fixture(scope="module")
def setup(make_task):
    return setup_task(make_task(TASK))


@pytest.fixture(scope="module")
def bundle(make_task):
    from omegaconf import OmegaConf

    from ilcframe.experiment import typed_section
    from ilcframe.wholearm.planning.config import PlannerConfig
    from ilcframe.wholearm.planning.planner import plan_task

    over = {"search": {"seed": 0, "max_time_s": 120.0}}
    raw = OmegaConf.merge(load_group("planner", "default"), over)
    return plan_task(make_task(TASK), typed_section(raw, PlannerConfig, "planner"))


def _edge_heights(obj, pose: np.ndarray, edge: int) -> np.ndarray:
    n = len(obj.vertices)
    return (obj.vertices[[edge, (edge + 1) % n]] @ rot(pose[2]).T + pose[:2])[:, 1]


def test_the_plan_is_consistent_and_rolls_onto_edge_three(bundle, setup):
    check_plan(bundle, setup, Mechanics(setup.rig, setup.obj))
    phi = np.unwrap(bundle.plan.object_pose[:, 2])
    # 63.8 deg: edge 4 to edge 3 from the object's vertices (conf/task/asym_hexagon_roll.yaml); 2 deg: the goal
    # tolerance the planner's end obeys
    assert np.rad2deg(phi[-1] - phi[0]) == pytest.approx(63.8, abs=2.0)
    np.testing.assert_allclose(_edge_heights(setup.obj, bundle.plan.object_pose[0], 4), 0.0, atol=1e-9)
    np.testing.assert_allclose(_edge_heights(setup.obj, bundle.plan.object_pose[-1], 3), 0.0, atol=1e-9)


def test_three_swaps_and_all_three_manipulation_modes(bundle):
    assert bundle.info["n_swaps"] >= 3 and len(bundle.plan.switch_times) >= 3
    assert {"quasi-static", "dynamic", "caging"} <= set(bundle.plan.mode_names())


def test_open_loop_on_the_matched_rig_ends_at_the_goal(bundle, setup):
    r, g = run_open_loop(bundle, setup.rig, setup.obj), setup.task.goal
    assert r.final_position_error_m <= g.tol_position_m
    assert np.rad2deg(r.final_orientation_error_rad) <= g.tol_orientation_deg
    np.testing.assert_allclose(_edge_heights(setup.obj, r.pose[-1], 3), 0.0, atol=1e-3)  # Pymunk's own contacts
