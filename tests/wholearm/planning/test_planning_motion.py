"""Planner motions on the asymmetric hexagon's G_init: a kinematic slide keeps its contacts and equilibrium,
events are located by bisection, the planned motion agrees with the Pymunk rig, simulated pushes are
repeatable.

Tolerances: kept gaps <= 1e-9 m (Newton tolerance 1e-10 plus rounding); the event lies within the configured
bisection tolerance (1e-4 deg of theta_V) of the first penetration deeper than ``penetration_tol_m``; Pymunk
vs plan: object within 0.5 mm and 0.2 deg after the slide (the servo's tracking error under load is ~0.1 deg).
"""

from __future__ import annotations

import numpy as np

from ilcframe.wholearm.planning.dynamic import SimAction, SimSettings, TransitionSimulator
from ilcframe.wholearm.planning.motion import Follower, Kept, MotionSettings
from ilcframe.wholearm.sim.motor import FingerCommand
from ilcframe.wholearm.sim.rig import WholeArmRig

SETTINGS = MotionSettings(step_rad=np.deg2rad(0.5), event_tol_rad=np.deg2rad(1e-4), penetration_tol_m=1e-5)


def _start(setups, mech):
    q0 = setups["asym_hexagon"].q_init
    S = mech.geo.touching(q0, mech.rig.mechanics.contact_tol_m)
    return mech.project(S, q0, 0).q, S


def test_kinematic_slide_keeps_contacts_and_equilibrium(setups, asym_mech):
    q0, S = _start(setups, asym_mech)
    fo = Follower(asym_mech, SETTINGS)
    m = fo.follow(Kept(S, 0), q0, -1, np.deg2rad(3.0))
    assert m.event == "travel" and abs(m.travel - np.deg2rad(3.0)) < 1e-12
    assert len(m.path_q) == 7
    for q in m.path_q:
        assert np.max(np.abs(asym_mech.geo.gaps(S, q))) <= 1e-9
        assert asym_mech.torque_range(S, q, 1).feasible
        sep = asym_mech.geo.separations(q)
        assert min(sep.values()) >= -1e-9
    # pushing with the left finger (clockwise) slides the object right on the floor, without turning it
    assert m.q_end[2] > q0[2] + 1e-3
    assert abs(m.q_end[4] - q0[4]) < 1e-9


def test_contact_event_is_located_by_bisection(setups, asym_mech):
    q0, S = _start(setups, asym_mech)
    fo = Follower(asym_mech, SETTINGS)
    m = fo.follow(Kept(S, 0), q0, +1, np.deg2rad(30.0))
    assert m.event == "contact_made" and m.detail == "left"
    q = m.q_end
    assert asym_mech.geo.separations(q)["left"] >= -SETTINGS.penetration_tol_m
    # the new contact: the object's upper-left edge lands on the left link (an edge-edge contact)
    labels = {f.label() for f in asym_mech.geo.touching(q, 5e-4)}
    assert {"obj v2 on left e0", "obj v3 on left e0"} <= labels
    beyond = fo._advance(Kept(S, 0), q, q[0] + 2 * SETTINGS.event_tol_rad)
    assert asym_mech.geo.separations(beyond)["left"] < -SETTINGS.penetration_tol_m


def test_planned_slide_agrees_with_pymunk(setups, asym_mech):
    q0, S = _start(setups, asym_mech)
    travel = np.deg2rad(3.0)
    m = Follower(asym_mech, SETTINGS).follow(Kept(S, 0), q0, -1, travel)
    tr = asym_mech.torque_range(S, q0, 1)
    tau = tr.tau_min + 0.3 * (tr.tau_max - tr.tau_min)
    sim = WholeArmRig(asym_mech.rig, asym_mech.obj)
    sim.reset(q0[:2], q0[2:])
    n = 100
    for k in range(n + 50):  # 1 s slow ramp of theta_left, then 0.5 s hold
        s = min(k / n, 1.0)
        th = q0[0] - travel * (10 * s**3 - 15 * s**4 + 6 * s**5)
        thd = -travel * 30 * s**2 * (1 - s) ** 2 / 1.0 if k < n else 0.0
        sim.step(0.01, [FingerCommand("velocity", th, thd), FingerCommand("torque", tau_ff=tau)])
    st = sim.state(with_contacts=False)
    assert np.hypot(*(st.pose[:2] - m.q_end[2:4])) < 5e-4
    assert abs(st.pose[2] - m.q_end[4]) < np.deg2rad(0.2)


def test_simulated_push_settles_repeatably(setups, asym_mech):
    q0, S = _start(setups, asym_mech)
    ts = TransitionSimulator(asym_mech, SimSettings())
    action = SimAction(V=1, tau=-1.0, kind="push", hold_s=0.25, dtheta=0.0, move_s=0.5)
    a = ts.run(q0, S, action)
    b = ts.run(q0, S, action)
    assert a.event == "dynamic"
    np.testing.assert_array_equal(a.path_q, b.path_q)  # the rig is deterministic
    # the left push beyond its range tips the object clockwise onto its lower right vertex
    assert a.q_end[4] < q0[4] - np.deg2rad(2)
    touching = asym_mech.geo.touching(a.q_end, asym_mech.rig.mechanics.contact_tol_m)
    assert np.max(np.abs(asym_mech.geo.gaps(touching, a.q_end))) <= 1e-9
    assert a.q_end[1] == a.theta_v_cmd[-1]  # the subgoal keeps the commanded velocity-finger angle
    assert abs(a.t[-1] - (len(a.t) - 1) * 0.01) < 1e-12
