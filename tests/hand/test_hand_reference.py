"""The hand's configuration, frames and joint references (SPEC §2 Tables 1–2, cubic paths, IK, joint limits)."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from ilcframe.config.store import compose_group
from ilcframe.errors import ConfigError, JointLimitError
from ilcframe.hand.config import load_hand
from ilcframe.hand.reference import cubic_path, finger_reference, hand_references


@pytest.fixture(scope="module")
def hand_cfg():
    return compose_group("hand", "chen_naidu2014")


@pytest.fixture(scope="module")
def hand(hand_cfg):
    return load_hand(hand_cfg)


def test_hand_has_spec_fingers(hand):
    assert hand.names == ["thumb", "index", "middle", "ring", "little"]
    assert hand.dof == 14
    mid = hand.fingers["middle"]
    assert mid.params.lengths == (0.044, 0.044, 0.033) and mid.params.masses == (0.050, 0.028, 0.017)
    np.testing.assert_allclose(np.degrees(hand.fingers["thumb"].q_min), [0, -80])
    np.testing.assert_allclose(np.degrees(hand.fingers["ring"].q_max), [90, 110, 80])


def test_local_to_global(hand):
    thumb = hand.fingers["thumb"]
    np.testing.assert_allclose(thumb.rotation @ thumb.rotation.T, np.eye(3), atol=1e-15)
    assert np.isclose(np.linalg.det(thumb.rotation), 1.0)
    # Rx(90) then Ry(45): the local x axis maps to (cos 45, 0, -sin 45)
    np.testing.assert_allclose(thumb.to_global(np.array([1.0, 0.0])), [np.sqrt(0.5), 0, -np.sqrt(0.5)], atol=1e-15)
    little = hand.fingers["little"]
    np.testing.assert_allclose(
        little.to_global(np.array([[0.0, 0.0], [0.01, 0.02]])), [[0.025, 0, -0.06], [0.035, 0.02, -0.06]]
    )


def test_cubic_path_boundary_conditions():
    t = np.linspace(0, 20, 2001)
    p, pd, pdd = cubic_path(np.array([0.065, 0.08]), np.array([0.01, 0.06]), 0.0, 20.0, t)
    np.testing.assert_allclose(p[0], [0.065, 0.08])
    np.testing.assert_allclose(p[-1], [0.01, 0.06])
    np.testing.assert_allclose(pd[[0, -1]], 0.0, atol=1e-15)
    # exact derivatives of the cubic vs central differences: error h^2/6 |p'''| = 1.4e-9 m/s at h = 0.01 s
    np.testing.assert_allclose(np.gradient(p, t, axis=0)[1:-1], pd[1:-1], atol=3e-9)
    np.testing.assert_allclose(np.gradient(pd, t, axis=0)[1:-1], pdd[1:-1], atol=1e-12)


def test_references_follow_ik_and_their_derivatives(hand):
    refs = hand_references(hand)
    # thumb start: the 2-link IK of (0.035, 0.060) with q2 < 0 (hand-computed: 89.484, -59.482 deg)
    np.testing.assert_allclose(np.degrees(refs["thumb"].q[0]), [89.4844, -59.4818], atol=1e-3)
    for name, ref in refs.items():
        chain = hand.fingers[name].chain()
        np.testing.assert_allclose(chain.tip(ref.q), ref.tip, atol=1e-12)
        # analytic qd, qdd vs second-order finite differences on the 5 ms grid: tolerance 1e-7 rad/s(^2)
        np.testing.assert_allclose(np.gradient(ref.q, ref.t, axis=0)[2:-2], ref.qd[2:-2], atol=1e-7)
        np.testing.assert_allclose(np.gradient(ref.qd, ref.t, axis=0)[2:-2], ref.qdd[2:-2], atol=1e-7)
        np.testing.assert_allclose(ref.qd[[0, -1]], 0.0, atol=1e-15)
        if hand.fingers[name].n == 3:
            np.testing.assert_allclose(ref.q[:, 2], 2.0 / 3.0 * ref.q[:, 1], rtol=1e-12)


def test_reference_leaving_limits_names_finger_joint_time(hand_cfg):
    cfg = copy.deepcopy(hand_cfg)
    cfg["fingers"]["index"]["q_max_deg"] = [90.0, 60.0, 80.0]  # q2 reaches 86 deg at the end of the path
    hand = load_hand(cfg)
    with pytest.raises(JointLimitError, match=r"finger index: joint 2 \(q2\) reference = 60\.0\d deg at t = 8\.5\d0 s"):
        finger_reference(hand.fingers["index"], 0.0, 20.0, 0.01)


def test_bad_config_names_the_key(hand_cfg):
    cfg = copy.deepcopy(hand_cfg)
    cfg["fingers"]["ring"]["masses"] = [0.04, 0.02]
    with pytest.raises(ConfigError, match=r"hand\.fingers\.ring\.masses"):
        load_hand(cfg)
    cfg = copy.deepcopy(hand_cfg)
    cfg["tf"] = -1.0
    with pytest.raises(ConfigError, match=r"hand\.tf"):
        load_hand(cfg)
    cfg = copy.deepcopy(hand_cfg)
    cfg["fingers"]["thumb"]["q_max_deg"] = [90.0, -70.0]  # no elbow branch inside the limits at the start
    with pytest.raises(ConfigError, match=r"hand\.fingers\.thumb\.tip_start"):
        load_hand(cfg)
