"""Contact detection and classification (vertex-edge, edge-edge as two end points), independent of Pymunk."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ilcframe.wholearm.mechanics.contacts import contact_state, contacts_of, detect_contacts
from ilcframe.wholearm.mechanics.geometry import rot, transform
from ilcframe.wholearm.mechanics.grasp import resting_pose
from ilcframe.wholearm.mechanics.scene import Scene, scene_of

TOL = 5e-4


def bare_scene(obj: np.ndarray, env: np.ndarray) -> Scene:
    """Object and one environment polygon; the fingers parked far away."""
    far = np.array([[10.0, 10.0], [10.1, 10.0], [10.1, 10.1]])
    return Scene(
        obj,
        (far, far + 1.0),
        (env,),
        ("floor",),
        np.zeros(3),
        np.zeros(2),
        np.zeros((0, 2)),
        np.zeros(2),
        np.zeros((2, 2)),
    )


SQ = np.array([[0.0, 0.0], [0.04, 0.0], [0.04, 0.04], [0.0, 0.04]])
FLOOR = np.array([[-0.09, -0.02], [0.09, -0.02], [0.09, 0.0], [-0.09, 0.0]])


def test_held_grasp_contacts(rig, asym, asym_held):
    theta, pose = asym_held
    sc = scene_of(rig, asym, theta, pose)
    cs = detect_contacts(sc, TOL)
    assert [c.body for c in cs] == ["floor", "floor", "left", "right"]
    # the resting edge (object vertices 4 and 5) lies on the floor's top edge (edge 2): one edge-edge contact
    assert [(c.kind, c.vertex_owner, c.vertex, c.edge_pair) for c in cs[:2]] == [
        ("edge-edge", "object", 4, (4, 2)),
        ("edge-edge", "object", 5, (4, 2)),
    ]
    for c in cs[:2]:
        np.testing.assert_allclose(c.normal, [0.0, 1.0], atol=1e-15)
    # each finger touches with its inner face: the normal is perpendicular to the link
    for c, th in zip(cs[2:], theta):
        assert c.kind == "vertex-edge" and c.vertex_owner == "object"
        assert abs(c.normal @ [np.cos(th), np.sin(th)]) < 1e-12
    for c in cs:
        assert np.linalg.norm(c.normal) == pytest.approx(1.0)
        assert c.normal @ (sc.com - c.point) > 0  # points into the (convex) object
    assert contacts_of(cs, None) == [0, 1] and contacts_of(cs, 0) == [2] and contacts_of(cs, 1) == [3]


def test_partial_edge_overlap_gives_two_endpoint_contacts():
    # a 40 mm square on a 30 mm block, overlapping over 20 mm: end points are one vertex of each body
    block = np.array([[0.02, -0.03], [0.05, -0.03], [0.05, 0.0], [0.02, 0.0]])
    cs = detect_contacts(bare_scene(SQ, block), TOL)
    assert len(cs) == 2
    assert {(c.vertex_owner, c.vertex) for c in cs} == {("object", 1), ("other", 3)}
    assert all(c.kind == "edge-edge" and c.edge_pair == (0, 2) for c in cs)
    for c in cs:
        np.testing.assert_allclose(c.normal, [0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(sorted(c.point[0] for c in cs), [0.02, 0.04])


def test_vertex_vertex_touch_is_one_contact():
    diamond = np.array([[0.0, -0.02], [0.02, 0.0], [0.0, 0.02], [-0.02, 0.0]])
    cs = detect_contacts(bare_scene(SQ + np.array([0.02, 0.0]), diamond), TOL)  # square corner on the diamond's corner
    assert len(cs) == 1 and cs[0].kind == "vertex-edge"


def test_tolerance_band():
    for dy, n in ((0.9 * TOL, 2), (-0.9 * TOL, 2), (1.1 * TOL, 0)):
        assert len(detect_contacts(bare_scene(SQ + np.array([0.0, dy]), FLOOR), TOL)) == n
    # a tilted square touches with one vertex only
    tilted = transform(SQ, [0.0, 0.0, 0.2])
    tilted[:, 1] -= tilted[:, 1].min()
    cs = detect_contacts(bare_scene(tilted, FLOOR), TOL)
    assert len(cs) == 1 and cs[0].kind == "vertex-edge" and cs[0].vertex == 0


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 5), st.floats(-0.03, 0.03), st.floats(-2 * TOL / 3, 2 * TOL / 3))
def test_resting_on_any_edge_is_one_edge_edge_contact(edge, x, lift):
    from ilcframe.wholearm.mechanics.layout import object_layout

    obj = object_layout({"name": "h", "vertices_m": _ASYM.tolist(), "rest_edge": 0})
    pose = resting_pose(obj, edge, x, 0.0, lift)
    cs = detect_contacts(bare_scene(transform(obj.vertices, pose), FLOOR), TOL)
    assert len(cs) == 2
    assert {c.vertex for c in cs} == {edge, (edge + 1) % 6}
    assert all(c.kind == "edge-edge" and c.edge_pair == (edge, 2) for c in cs)
    for c in cs:
        assert c.gap == pytest.approx(lift, abs=1e-12)


_ASYM = np.array([[0.060, 0.0], [0.035, 0.045], [-0.025, 0.050], [-0.055, 0.010], [-0.040, -0.040], [0.020, -0.050]])


def test_contact_state_key(rig, asym, asym_held):
    theta, pose = asym_held
    key = contact_state(detect_contacts(scene_of(rig, asym, theta, pose), TOL))
    assert ("floor", "edge-edge", 4, 2) in key and len(key) == 3
    # a sub-tolerance shift keeps the state; opening the right finger breaks its contact
    shifted = contact_state(detect_contacts(scene_of(rig, asym, theta, pose + np.array([0.0, 1e-4, 0.0])), TOL))
    assert shifted == key
    opened = contact_state(detect_contacts(scene_of(rig, asym, theta - [0.0, 0.05], pose), TOL))
    assert len(opened) == 2 and all(k[0] != "right" for k in opened)


def test_finger_edge_on_object_edge(rig, regular, leaning):
    # Fig. 2(a)-like: the left finger's face flush with an object edge gives two edge-edge contacts
    theta, pose = leaning(rig, regular, -np.deg2rad(15), 2)
    cs = detect_contacts(scene_of(rig, regular, theta, pose), TOL)
    left = [c for c in cs if c.body == "left"]
    assert len(left) == 2 and all(c.kind == "edge-edge" for c in left)
    d = rot(theta[0]) @ [0.0, -1.0]  # the link's inner face normal, out of the finger = into the object
    for c in left:
        np.testing.assert_allclose(c.normal, d, atol=1e-12)
    assert sum(c.body == "floor" for c in cs) == 1
    assert sum(c.body == "right" for c in cs) == 1
