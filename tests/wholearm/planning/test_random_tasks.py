"""The seeded random task generator (ilcframe.wholearm.random_tasks; docs/wholearm_roll.md "Other objects"):
the objects and tasks it promises, checked against their definitions with independent geometry."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ilcframe.wholearm.mechanics.geometry import rot
from ilcframe.wholearm.mechanics.grasp import resting_pose
from ilcframe.wholearm.mechanics.layout import ObjectConfig, object_layout
from ilcframe.wholearm.planning.diagnosis import why_line
from ilcframe.wholearm.planning.grasp_choice import NoGraspError
from ilcframe.wholearm.planning.task import goal_pose, setup_task
from ilcframe.wholearm.random_tasks import STOP_CORNER, random_suite


@pytest.fixture(scope="module")
def suite():
    return random_suite(3, 2, 2)


def _edge_distance(p, a, b):
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0, 1)
    return np.linalg.norm(a + t * (b - a) - p)


def test_objects_are_convex_sized_weighted_and_marked_inside(suite):
    for rt in suite:
        sec = rt.object_section
        v = np.array(sec["vertices_m"])
        assert 4 <= len(v) <= 8
        e = np.roll(v, -1, axis=0) - v
        cross = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
        assert np.all(cross > 0)  # strictly convex, counter-clockwise
        across = max(np.linalg.norm(a - b) for a in v for b in v)
        assert 0.080 - 1e-6 <= across <= 0.120 + 1e-6
        assert 0.2 <= sec["mass_kg"] <= 0.5
        for m in np.array(sec["markers_m"]):
            inside = all((b - a)[0] * (m - a)[1] - (b - a)[1] * (m - a)[0] > 0 for a, b in zip(v, np.roll(v, -1, 0)))
            clear = min(_edge_distance(m, a, b) for a, b in zip(v, np.roll(v, -1, 0)))
            assert inside and clear >= sec["marker_radius_m"]


def test_tasks_are_the_promised_tilts_and_rolls(suite):
    assert [rt.kind for rt in suite] == ["tilt"] * 2 + ["roll"] * 2
    for rt in suite:
        obj = object_layout(ObjectConfig(**rt.object_section))
        g = rt.task.goal
        task = rt.task
        if rt.kind == "tilt":  # a goal no placement holds is kept (the planner reports it): G_init alone then
            assert task.initial.grasp == "auto" and g.grasp == "auto"
            try:
                setup_task(task, None, rt.object_section)
            except NoGraspError as e:
                assert e.which == "goal"
                task = dataclasses.replace(task, goal=dataclasses.replace(g, grasp="fixed"))
        setup = setup_task(task, None, rt.object_section)  # G_init exists on the rig
        if rt.kind == "tilt":
            assert rt.rig == "two_finger" and 8.0 <= abs(g.tilt_deg) <= 15.0
            assert g.rest_edge == rt.task.initial.rest_edge
            # the pivot vertex stays on the floor at the goal
            pose = goal_pose(obj, g)
            k = g.rest_edge if g.tilt_deg > 0 else (g.rest_edge + 1) % len(obj.vertices)
            assert abs((rot(pose[2]) @ obj.vertices[k] + pose[:2])[1]) < 1e-9
        else:
            n = len(obj.vertices)
            assert rt.rig == "two_finger_stop_left" and g.rest_edge == (rt.task.initial.rest_edge - 1) % n
            pose = resting_pose(obj, g.rest_edge, g.x_m)
            w = obj.vertices @ rot(pose[2]).T + pose[:2]
            before = (g.rest_edge - 1) % n
            assert _edge_distance(STOP_CORNER, w[before], w[g.rest_edge]) < 1e-6  # against the stop's corner
        assert np.all(np.isfinite(setup.q_init))


def test_the_suite_is_seeded():
    a, b, c = random_suite(5, 1, 1), random_suite(5, 1, 1), random_suite(6, 1, 1)
    assert [x.object_section for x in a] == [x.object_section for x in b]
    assert [x.object_section for x in a] != [x.object_section for x in c]


def test_why_line_is_the_planners_named_reason():
    msg = "no plan ...\nexplored: ...\nwhy: no motion turns the object clockwise; stopped by joint_limit x2.\nraise ..."
    assert why_line(msg) == "no motion turns the object clockwise; stopped by joint_limit x2."
    assert why_line("no plan") is None
