"""The Pymunk rig: motors (exact torque and limit), modes, determinism, snapshot/restore, readout."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from ilcframe.errors import ConfigError
from ilcframe.wholearm.mechanics.geometry import transform
from ilcframe.wholearm.mechanics.grasp import resting_pose
from ilcframe.wholearm.mechanics.modes import ControlMode
from ilcframe.wholearm.mechanics.statics import finger_gravity_term
from ilcframe.wholearm.sim.motor import FingerCommand, commanded_torque, friction_torque, motor_torque
from ilcframe.wholearm.sim.rig import WholeArmRig

OPEN = np.array([np.pi / 2 + 0.3, np.pi / 2 - 0.3])  # both links leaning outwards, clear of the object


def free_rig(rig, obj) -> WholeArmRig:
    sim = WholeArmRig(rig, obj)
    sim.reset(OPEN, resting_pose(obj, obj.rest_edge, 0.0))
    return sim


def held_rig(rig, obj, held, tau=0.2) -> WholeArmRig:
    theta, pose = held
    sim = WholeArmRig(rig, obj)
    sim.reset(theta, pose)
    sim.set_commands([FingerCommand("velocity", float(theta[0])), FingerCommand("torque", tau_ff=tau)])
    return sim


def as_arrays(st) -> list[np.ndarray]:
    out = [np.array([st.t]), st.theta, st.thetadot, st.pose, st.twist, st.tau_command, st.tau_motor]
    out += [np.r_[c.point, c.normal, c.force, c.depth] for c in st.contacts]
    return out


def assert_bit_equal(a, b):
    xa, xb = as_arrays(a), as_arrays(b)
    assert len(xa) == len(xb)
    for u, v in zip(xa, xb):
        np.testing.assert_array_equal(u, v)


def test_free_finger_acceleration_is_exact(rig, asym):
    # one physics step from rest in torque mode: I thetaddot = tau - g(theta) (SPEC defaults, no contact)
    sim = free_rig(rig, asym)
    tau = 0.3
    sim.step(sim.dt, [FingerCommand("velocity", float(OPEN[0])), FingerCommand("torque", tau_ff=tau)])
    st = sim.state()
    f = rig.fingers[1]
    expected = (tau - finger_gravity_term(rig, 1, OPEN[1])) / f.inertia_joint * sim.dt
    assert st.thetadot[1] == pytest.approx(expected, rel=1e-9)
    assert sim.joint_error().max() < 1e-9


def test_physics_loop_applies_the_motor_model(rig, asym):
    # one step in velocity mode from a moving start: the loop's torque is wholearm_motor's formulas, bit for bit,
    # and the joint accelerates by (motor + friction - g(theta)) / I (coulomb friction switched on here)
    stiction = rig.with_changes(fingers=tuple(dataclasses.replace(f, coulomb=0.02) for f in rig.fingers))
    sim = WholeArmRig(stiction, asym)
    thetadot0 = np.array([0.4, -0.3])
    sim.reset(OPEN, resting_pose(asym, asym.rest_edge, 0.0), thetadot=thetadot0)
    cmds = [FingerCommand("velocity", float(OPEN[0]) + 0.01, 0.2, 0.05), FingerCommand("velocity", float(OPEN[1]))]
    sim.step(sim.dt, cmds)
    st = sim.state()
    servo = stiction.servo
    for i, f in enumerate(stiction.fingers):
        u = commanded_torque(cmds[i], OPEN[i], thetadot0[i], 0.0, servo.kP_Nm_per_rad, servo.kD_Nms_per_rad)
        assert st.tau_command[i] == u
        tau = motor_torque(u, stiction.tau_limit, 1.0) + friction_torque(
            thetadot0[i], f.viscous, f.coulomb, servo.coulomb_smoothing_radps
        )
        expected = thetadot0[i] + (tau - finger_gravity_term(stiction, i, OPEN[i])) / f.inertia_joint * sim.dt
        assert st.thetadot[i] == pytest.approx(expected, rel=1e-12)


def test_saturation_and_torque_constant_are_exact(rig, asym):
    sim = free_rig(rig, asym)
    sim.step(0.002, [FingerCommand("torque", tau_ff=-10.0), FingerCommand("torque", tau_ff=10.0)])
    st = sim.state()
    np.testing.assert_array_equal(st.tau_command, [-10.0, 10.0])
    np.testing.assert_array_equal(st.tau_motor, [-7.0, 7.0])
    weak = rig.with_changes(fingers=tuple(dataclasses.replace(f, torque_constant_scale=0.8) for f in rig.fingers))
    sim = free_rig(weak, asym)
    sim.step(0.001, [FingerCommand("torque", tau_ff=3.0), FingerCommand("torque", tau_ff=9.0)])
    np.testing.assert_allclose(sim.state().tau_motor, [2.4, 5.6], rtol=1e-15)
    assert motor_torque(7.5, 7.0, 1.0) == 7.0 and motor_torque(-1.0, 7.0, 1.0) == -1.0
    assert friction_torque(2.0, 0.05, 0.1, 1e-3) == pytest.approx(-0.2)
    assert friction_torque(5e-4, 0.0, 0.1, 1e-3) == pytest.approx(-0.05)


def test_velocity_mode_tracks_a_ramp_and_control_modes_change(rig, asym):
    sim = free_rig(rig, asym)
    rate = 0.5
    sim.set_commands([FingerCommand("velocity", float(OPEN[0]), -rate), FingerCommand("velocity", float(OPEN[1]))])
    sim.step(0.4)
    st = sim.state()
    # PD with kP = 100 N m/rad: following error (b rate + g) / kP, below 2 mrad here
    assert abs(st.theta[0] - (OPEN[0] - rate * 0.4)) < 2e-3
    assert abs(st.thetadot[0] + rate) < 1e-2
    assert st.modes == (ControlMode.VELOCITY, ControlMode.VELOCITY)
    sim.step(0.01, [FingerCommand("torque", tau_ff=0.1), FingerCommand("velocity", float(OPEN[1]))])
    st = sim.state()
    assert st.modes == (ControlMode.TORQUE, ControlMode.VELOCITY) and st.tau_command[0] == 0.1


def test_joint_stops(rig, asym):
    sim = free_rig(rig, asym)
    sim.step(0.5, [FingerCommand("torque", tau_ff=2.0), FingerCommand("torque", tau_ff=-2.0)])
    st = sim.state()
    lo, hi = rig.fingers[0].limits
    assert st.theta[0] <= hi + np.deg2rad(0.5) and st.theta[1] >= lo - np.deg2rad(0.5)


def test_bad_calls(rig, asym):
    sim = WholeArmRig(rig, asym)
    with pytest.raises(RuntimeError, match="reset"):
        sim.step(0.01)
    sim = free_rig(rig, asym)
    with pytest.raises(ConfigError, match="not a multiple"):
        sim.step(0.0015)
    with pytest.raises(ValueError, match="two FingerCommand"):
        sim.step(0.01, [FingerCommand()])
    with pytest.raises(ValueError, match="mode"):
        FingerCommand("position")
    # a command's mode is a ControlMode, given as the member or its label
    assert FingerCommand("torque").mode is FingerCommand(ControlMode.TORQUE).mode is ControlMode.TORQUE


def random_commands(rng: np.random.Generator, theta0: np.ndarray, n: int) -> list[list[FingerCommand]]:
    out = []
    for _ in range(n):
        modes = rng.choice(["velocity", "torque"], size=2)
        out.append(
            [
                FingerCommand(
                    m,
                    float(theta0[i] + rng.normal(0, 0.02)),
                    float(rng.normal(0, 0.1)),
                    float(rng.normal(0.1 if i else -0.1, 0.1)),
                )
                for i, m in enumerate(modes)
            ]
        )
    return out


def test_same_seed_same_state(rig, asym, asym_held):
    states = []
    for _ in range(2):
        sim = held_rig(rig, asym, asym_held)
        for cmds in random_commands(np.random.default_rng(7), asym_held[0], 30):
            sim.step(0.01, cmds)
        states.append(sim.state())
    assert len(states[0].contacts) > 0
    assert_bit_equal(*states)


def test_snapshot_restore_is_exact(rig, asym, asym_held):
    sim = held_rig(rig, asym, asym_held)
    sim.step(0.3)
    snap = sim.snapshot()
    cmds = random_commands(np.random.default_rng(3), asym_held[0], 20)

    def run(s: WholeArmRig):
        for c in cmds:
            s.step(0.01, c)
        return s.state()

    first = run(sim)
    sim.restore(snap)
    assert sim.time == pytest.approx(0.3)
    again = run(sim)
    other = WholeArmRig(rig, asym)  # a different rig object restores the same state
    other.restore(pickle.loads(pickle.dumps(snap)))
    assert_bit_equal(first, again)
    assert_bit_equal(first, run(other))
    heavier = WholeArmRig(rig, dataclasses.replace(asym, mass=0.4))
    with pytest.raises(ValueError, match="other layouts"):
        heavier.restore(snap)


def test_snapshot_carries_the_contact_cache(rig, asym, asym_held):
    sim = held_rig(rig, asym, asym_held)
    sim.step(0.3)
    before = sim.state()
    snap = sim.snapshot()
    sim.restore(snap)

    # the cached arbiters with their accumulated impulses (Pymunk's warm start) come back unchanged
    def cache(s):
        return sorted((a.count, tuple(a.contacts[i].jnAcc for i in range(a.count))) for a in s.h.space._get_arbiters())

    original = held_rig(rig, asym, asym_held)
    original.step(0.3)
    assert cache(sim) == cache(original) and len(cache(sim)) == 3
    assert_bit_equal(sim.state(), before)  # contacts read right after a restore, before any step
    # a fresh space at the same positions and velocities has no cache: its next steps differ
    fresh = WholeArmRig(rig, asym)
    fresh.reset(before.theta, before.pose, before.thetadot, before.twist, commands=sim.commands)
    sim.step(0.05)
    fresh.step(0.05)
    assert not np.array_equal(sim.state().pose, fresh.state().pose)


def test_scene_and_readout(rig, asym, asym_held):
    sim = held_rig(rig, asym, asym_held)
    sim.step(0.2)
    st, sc = sim.state(), sim.scene()
    np.testing.assert_allclose(sc.object, transform(asym.vertices, st.pose), atol=1e-15)
    np.testing.assert_array_equal(sc.pose, st.pose)
    assert sc.fingers[0].shape == (4, 2) and sc.markers.shape == (3, 2) and len(sc.environment) == 1
    # per-point forces from Chipmunk's jnAcc add up to each arbiter's total impulse (the public API)
    arbiters = []
    sim.h.obj.each_arbiter(arbiters.append)
    for arb in arbiters:
        obj_is_a = arb.shapes[0].body is sim.h.obj
        other = arb.shapes[1] if obj_is_a else arb.shapes[0]
        name = sim._names[other.collision_type][0]
        F = sum(c.force * c.normal for c in st.contacts if c.body == name)
        total = np.array(arb.total_impulse) * (1.0 if obj_is_a else -1.0)  # total_impulse acts on shape a
        np.testing.assert_allclose(F * sim.dt, total, rtol=1e-12, atol=1e-15)
    assert sim.state(with_contacts=False).contacts == ()


def test_twist_is_the_pose_derivative(rig, asym):
    # in free flight (no contact, so no position correction): the object frame's twist round-trips through reset,
    # and (Chipmunk moves the bodies with the velocity at the start of a step, then updates the velocity) the twist
    # before a step is the finite difference of the pose over that step, to O(omega^2 |com| dt) = 1e-5
    sim = WholeArmRig(rig, asym)
    twist = np.array([0.05, 0.1, 2.0])
    sim.reset(OPEN, [0.0, 0.2, 0.3], twist=twist)
    st0 = sim.state()
    np.testing.assert_allclose(st0.twist, twist, atol=1e-15)
    sim.step(sim.dt)
    st1 = sim.state()
    assert st1.contacts == ()
    np.testing.assert_allclose((st1.pose - st0.pose) / sim.dt, st0.twist, atol=1e-5)
    assert st1.twist[1] == pytest.approx(st0.twist[1] + rig.gravity[1] * sim.dt, abs=1e-5)
