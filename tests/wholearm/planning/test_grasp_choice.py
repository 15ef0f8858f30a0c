"""Grasps chosen for the object (ilcframe.wholearm.planning.grasp_choice, ``grasp: auto``), a fixed G_init that the
rig cannot take, and what ``python -m ilcframe.plan`` leaves for a task without a plan.

Independent checks: the links' rectangles are rebuilt from the rig config and tested for overlap with
matplotlib's point-in-polygon (not the separating-axis code the scan uses), and the holding torque is checked by
an LP of the object's force balance (scipy's linprog on the contact points and normals, not the statics module's
LP): compressive forces >= the force margin that, with gravity, balance the object.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from matplotlib.path import Path as MplPath
from scipy.optimize import linprog

from ilcframe.errors import ConfigError, InfeasiblePlanError
from ilcframe.wholearm.mechanics.geometry import rot
from ilcframe.wholearm.planning.config import GoalConfig, GraspConfig, PlannerConfig, SearchConfig, TaskConfig
from ilcframe.wholearm.planning.grasp_choice import NoGraspError
from ilcframe.wholearm.planning.mechanics import Mechanics
from ilcframe.wholearm.planning.planner import plan_task
from ilcframe.wholearm.planning.task import load_group, setup_task

#: a flat pentagon like the random suite's: 45 mm high, so at x = 0 both links touch it above,
#: where they cross
FLAT = {
    "name": "flat_pentagon",
    "vertices_m": [
        [0.04551, -0.0043],
        [0.011045, 0.031468],
        [-0.039617, 0.009683],
        [-0.028584, -0.015918],
        [0.011645, -0.025933],
    ],
    "mass_kg": 0.3,
    "markers_m": [[0.0, 0.0], [0.01, 0.005], [-0.01, 0.0]],
    "marker_radius_m": 0.004,
    "rest_edge": 3,
    "rest_x_m": 0.0,
}
#: a symmetric trapezoid on its long edge: the links cannot hold it tilted by 10 deg anywhere on the floor
TRAPEZOID = {
    "name": "trapezoid",
    "vertices_m": [[-0.05, -0.025], [0.05, -0.025], [0.03, 0.025], [-0.03, 0.025]],
    "mass_kg": 0.3,
    "markers_m": [[-0.015, -0.01], [0.02, -0.005], [0.0, 0.012]],
    "marker_radius_m": 0.005,
    "rest_edge": 0,
}


def _task(obj, initial, goal) -> TaskConfig:
    return TaskConfig(name="t", rig="two_finger", object=obj["name"], initial=initial, goal=goal)


def _link(rig_cfg: dict, finger: str, theta: float) -> np.ndarray:
    """The link rectangle from the rig config: joint, length, width (independent of the scene code)."""
    f = rig_cfg[finger]
    joint = np.array(f.get("joint_m", [-0.1, 0.0] if finger == "left" else [0.1, 0.0]), float)
    length, width = f.get("length_m", 0.15), f.get("width_m", 0.02)
    local = np.array([[0, -width / 2], [length, -width / 2], [length, width / 2], [0, width / 2]])
    return local @ rot(theta).T + joint


def _links_overlap(rig_cfg: dict, q: np.ndarray) -> bool:
    a, b = _link(rig_cfg, "left", q[0]), _link(rig_cfg, "right", q[1])
    dense = lambda p: np.concatenate([np.linspace(p[i], p[(i + 1) % 4], 40) for i in range(4)])  # noqa: E731
    return bool(MplPath(a).contains_points(dense(b)).any() or MplPath(b).contains_points(dense(a)).any())


def _held_by_some_force(mech: Mechanics, q: np.ndarray) -> bool:
    """Forces f_i >= margin along the touching contacts' normals balance gravity on the object (the torque
    finger's torque is then whatever its contacts' forces need; within the limit by the LP's own check)."""
    feats = mech.geo.touching(q, mech.rig.mechanics.contact_tol_m)
    cs = [mech.geo.contact(f, q) for f in feats]
    com = mech.geo.world_com(q)
    A = np.array(
        [[c.normal[0], c.normal[1], (c.point - com)[0] * c.normal[1] - (c.point - com)[1] * c.normal[0]] for c in cs]
    ).T
    weight = mech.obj.mass * np.asarray(mech.rig.gravity)
    res = linprog(
        np.zeros(len(cs)),
        A_eq=A,
        b_eq=-np.r_[weight, 0.0],
        bounds=[(mech.rig.mechanics.force_margin_N, None)] * len(cs),
    )
    return res.status == 0


def test_a_fixed_grasp_whose_links_overlap_is_refused_with_the_way_out():
    task = _task(FLAT, GraspConfig(rest_edge=3, x_m=0.0), GoalConfig(rest_edge=3, x_m=0.0, tilt_deg=9.0))
    with pytest.raises(ConfigError) as e:
        setup_task(task, None, FLAT)
    assert "task.initial" in str(e.value) and "overlap" in str(e.value) and "grasp: auto" in str(e.value)


def test_grasp_auto_places_the_object_where_the_links_hold_it_apart():
    rig_cfg = load_group("rig", "two_finger")
    task = _task(FLAT, GraspConfig(rest_edge=3, x_m=0.0, grasp="auto"), GoalConfig(rest_edge=3, x_m=0.0, tilt_deg=9.0))
    setup = setup_task(task, None, FLAT)
    q = setup.q_init
    assert _links_overlap(rig_cfg, np.array([np.pi / 2 - 0.8, np.pi / 2 + 0.8]))  # the check can fail (crossed)
    assert not _links_overlap(rig_cfg, q)
    lo, hi = np.deg2rad(rig_cfg["left"]["limits_deg"]), np.deg2rad(rig_cfg["right"]["limits_deg"])
    assert lo[0] <= q[0] <= lo[1] and hi[0] <= q[1] <= hi[1]
    mech = Mechanics(setup.rig, setup.obj)
    touching = mech.geo.touching(q, setup.rig.mechanics.contact_tol_m)
    assert {f.finger for f in touching} == {None, 0, 1}  # the floor and both links touch it
    assert _held_by_some_force(mech, q)
    assert setup.chosen_x_m["initial"] == pytest.approx(q[2], abs=1e-3) and abs(q[2]) > 0.01  # moved off x = 0


def test_a_goal_no_placement_holds_is_a_no_grasp_error_that_says_what_the_scan_found():
    task = _task(
        TRAPEZOID, GraspConfig(rest_edge=0, grasp="auto"), GoalConfig(rest_edge=0, tilt_deg=10.0, grasp="auto")
    )
    with pytest.raises(NoGraspError) as e:
        setup_task(task, None, TRAPEZOID)
    assert e.value.which == "goal" and isinstance(e.value, InfeasiblePlanError)
    assert "origin positions tried" in str(e.value) and "no torque holds it" in str(e.value)


def test_a_tilted_goal_chosen_auto_is_held_and_keeps_its_pivot_on_the_floor():
    hexagon = load_group("object", "asym_hexagon")
    task = typed_task("asym_hexagon")
    auto = dataclasses.replace(task, goal=dataclasses.replace(task.goal, grasp="auto"))
    setup = setup_task(auto, None, hexagon)
    assert setup.chosen_x_m["goal"] == pytest.approx(task.goal.x_m, abs=0.004)  # the shipped goal is held there
    mech = Mechanics(setup.rig, setup.obj)
    from ilcframe.wholearm.planning.grasp_choice import placement_q

    q, why = placement_q(mech, setup.goal_pose)
    assert why == "" and _held_by_some_force(mech, q)


def typed_task(name: str) -> TaskConfig:
    from ilcframe.experiment import typed_section

    return typed_section(load_group("task", name), TaskConfig, "task")


def test_a_failed_search_leaves_plan_failed_json_and_its_figures(tmp_path):
    from ilcframe.wholearm.plan_cli import PLAN_FAILED_JSON, write_failure

    task = typed_task("asym_hexagon")
    planner = PlannerConfig(search=SearchConfig(max_expansions=15))
    with pytest.raises(InfeasiblePlanError) as e:
        plan_task(task, planner)
    write_failure(e.value, task, planner, tmp_path, figures=True)
    info = json.loads((tmp_path / PLAN_FAILED_JSON).read_text())
    assert info["failed"] and info["why"] and info["search"]["expansions"] == 15
    assert (
        info["subgoals"][0]["network_index"] == 0
        and info["subgoals"][-1]["network_index"] == info["closest"]["network_index"]
    )
    assert len(info["network"]) == info["search"]["subgoals"]
    assert (tmp_path / "network.png").stat().st_size > 10_000 and (tmp_path / "contact_states.png").exists()
