"""Eqs. 4-5: control-mode assignment by rank(G_C), on the two grasp situations of the paper's Fig. 2."""

from __future__ import annotations

import numpy as np
import pytest

from ilcframe.errors import ConfigError
from ilcframe.wholearm.mechanics.contacts import detect_contacts
from ilcframe.wholearm.mechanics.kinematics import grasp_matrix
from ilcframe.wholearm.mechanics.layout import FINGERS
from ilcframe.wholearm.mechanics.modes import (
    TIE_BREAKS,
    ControlMode,
    ManipulationMode,
    assign_modes,
    constraint_matrix,
    numerical_rank,
)
from ilcframe.wholearm.mechanics.scene import scene_of


def grasp(rig, obj, theta, pose):
    cs = detect_contacts(scene_of(rig, obj, theta, pose), 5e-4)
    return grasp_matrix(cs, pose), cs


@pytest.mark.parametrize("phi_deg", [-15.0, -10.0])
def test_fig2a_velocity_finger_is_the_one_that_leaves_rotation_free(rig, regular, leaning, phi_deg):
    # Fig. 2(a) as SPEC §1 describes it: the object touches the environment at a vertex, the left finger along an
    # edge (two contacts), the right finger at one point. Left velocity-controlled: environment + left normals span
    # all three object motions (rank 3, the object is pinned); right velocity-controlled: rank 2, it can rotate.
    # The rule picks the smaller rank: the right finger is velocity-controlled (the paper's conclusion).
    theta, pose = leaning(rig, regular, np.deg2rad(phi_deg), 2)
    G, cs = grasp(rig, regular, theta, pose)
    assert [c.body for c in cs] == ["floor", "left", "left", "right"]
    m = assign_modes(G, cs)
    assert m.ranks == (3, 2)
    assert m.velocity_finger == 1 and m.torque_finger == 0 and not m.tie and m.strategy == "rank"
    # G_C's rows are the unit normal wrenches of the environment and velocity-finger contacts
    np.testing.assert_array_equal(constraint_matrix(G, cs, 1), G[:, [0, 3]].T)
    # the remaining free motion of the object (null space of G_C) is a rotation about the floor vertex
    _, _, vt = np.linalg.svd(constraint_matrix(G, cs, 1))
    free = vt[-1]
    p = cs[0].point
    v_at_vertex = free[:2] + free[2] * np.array([-(p[1] - pose[1]), p[0] - pose[0]])
    assert abs(free[2]) > 0.1 and abs(v_at_vertex[1]) < 1e-12


def test_fig2b_equal_ranks_are_decided_by_the_named_strategy(rig, asym, asym_held):
    # Fig. 2(b): both assignments give the same rank - here the object lies on an edge (two floor contacts) and
    # each finger touches it once, rank 3 either way.
    theta, pose = asym_held
    G, cs = grasp(rig, asym, theta, pose)
    assert assign_modes(G, cs).ranks == (3, 3)
    assert assign_modes(G, cs, "keep", current=1).velocity_finger == 1
    assert assign_modes(G, cs, "keep", current=None).velocity_finger == 0
    assert assign_modes(G, cs, "left").velocity_finger == 0
    assert assign_modes(G, cs, "right", current=0).velocity_finger == 1
    m = assign_modes(G, cs, "more_contacts", current=1)
    assert m.tie and m.strategy == "more_contacts" and m.velocity_finger == 1
    with pytest.raises(ConfigError, match="tie_break"):
        assign_modes(G, cs, "coin")
    assert set(TIE_BREAKS) == {"keep", "left", "right", "more_contacts"}


def test_more_contacts_strategy(rig, asym, asym_held):
    # a tie (rank 3 both ways) where the left finger touches at two points and the right at one
    theta, pose = asym_held
    _, cs = grasp(rig, asym, theta, pose)
    two_left = (*cs[:3], cs[2], cs[3])
    G = grasp_matrix(two_left, pose)
    for current in (None, 0, 1):
        m = assign_modes(G, two_left, "more_contacts", current=current)
        assert m.tie and m.velocity_finger == 0
    assert numerical_rank(np.zeros((0, 3))) == 0


def test_the_mode_enums_keep_their_stored_ints_and_read_their_labels():
    # plan files and logs store the ints; configs and logs show the labels
    assert [int(m) for m in ManipulationMode] == [0, 1, 2]
    assert ManipulationMode.labels() == ("quasi-static", "dynamic", "caging")
    assert [int(m) for m in ControlMode] == [0, 1] and ControlMode.labels() == ("velocity", "torque")
    assert str(ManipulationMode.QUASI_STATIC) == f"{ManipulationMode.QUASI_STATIC}" == "quasi-static"
    for spelling in ("quasi-static", "quasi_static", "QUASI_STATIC", 0, np.int8(0), ManipulationMode.QUASI_STATIC):
        assert ManipulationMode.parse(spelling) is ManipulationMode.QUASI_STATIC
    assert ControlMode.parse("torque") is ControlMode.TORQUE
    assert np.array_equal(np.array([0, 2, 1]) == ManipulationMode.CAGING, [False, True, False])
    for bad in ("position", 2, True, None):
        with pytest.raises(ValueError, match="velocity"):
            ControlMode.parse(bad)


def test_the_fingers_are_named_once():
    assert FINGERS == ("left", "right")
    assert FINGERS.index("right") == 1
