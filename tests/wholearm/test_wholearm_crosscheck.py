"""The quasi-static model against the Pymunk rig: contacts, eq. 1 motion, eq. 2 forces, and the torque range.

Setting: the asymmetric hexagon on its rest edge, the left finger velocity-controlled holding its angle, the right
finger torque-controlled; settled for 0.8 s (the sliding mode of the object on the frictionless floor decays with a
time constant of about 0.05 s), then snapshotted, so each test starts from the same exact state.
"""

from __future__ import annotations

import numpy as np
import pytest

from ilcframe.wholearm.mechanics.contacts import detect_contacts
from ilcframe.wholearm.mechanics.kinematics import grasp_matrix, normal_jacobians, solve_motion
from ilcframe.wholearm.mechanics.scene import scene_of
from ilcframe.wholearm.mechanics.statics import equilibrium_forces, statics_problem
from ilcframe.wholearm.mechanics.statics_lp import torque_range_solver
from ilcframe.wholearm.sim.motor import FingerCommand
from ilcframe.wholearm.sim.rig import WholeArmRig

TAU_SETTLE = 0.2  # N m, inside the nominal range [-0.026, 0.452] of this grasp


@pytest.fixture(scope="module")
def settled(rig, asym, asym_held):
    theta, pose = asym_held
    sim = WholeArmRig(rig, asym)
    sim.reset(theta, pose)
    sim.step(0.8, [FingerCommand("velocity", float(theta[0])), FingerCommand("torque", tau_ff=TAU_SETTLE)])
    return sim, sim.snapshot(), float(theta[0])


def model_of(sim: WholeArmRig, state=None):
    st = sim.state() if state is None else state
    cs = detect_contacts(sim.scene(), sim.layout.mechanics.contact_tol_m)
    return st, cs, statics_problem(sim.layout, sim.object, cs, st.theta, st.pose, torque_finger=1)


def test_model_contacts_match_pymunk_contacts(settled):
    sim, snap, _ = settled
    sim.restore(snap)
    st, cs, _ = model_of(sim)
    assert [c.body for c in cs] == [c.body for c in st.contacts] == ["floor", "floor", "left", "right"]
    for m, p in zip(cs, st.contacts):
        assert np.linalg.norm(m.point - p.point) < 1e-5  # m; Pymunk reports the midpoint of the overlap
        assert np.linalg.norm(m.normal - p.normal) < 1e-9
        assert p.depth < 1e-4  # the configured collision slop


def test_eq2_forces_match_pymunk_impulses(settled):
    sim, snap, _ = settled
    sim.restore(snap)
    st, _, p = model_of(sim)
    f, res = equilibrium_forces(p, st.tau_motor[1])
    assert res < 1e-9
    pymunk_f = np.array([c.force for c in st.contacts])
    # settled: agreement to 1e-3 N (weight 3.3 N); every force is compressive
    np.testing.assert_allclose(f, pymunk_f, atol=1e-3)
    assert np.all(pymunk_f > 0.1)
    # and the LP's range contains the applied torque
    assert torque_range_solver(sim.layout).solve(p).contains(st.tau_motor[1])


@pytest.mark.parametrize("rate", [-0.05, 0.05, -0.2])
def test_eq1_matches_pymunk_motion(settled, rate):
    # the velocity finger moves at a small constant rate; the object slides on the floor and the torque finger
    # yields, keeping all four contacts. Eq. 1, given the measured velocity-finger rate at mid-window, predicts the
    # object velocity and the torque finger's rate; compared with Pymunk's average rates over 0.2 s.
    sim, snap, theta0 = settled
    sim.restore(snap)
    t0 = sim.time
    cmd_r = FingerCommand("torque", tau_ff=TAU_SETTLE)
    sim.set_commands([FingerCommand("velocity", theta0, rate), cmd_r])
    sim.step(0.1)  # transient of the servo
    a = sim.state()
    sim.step(0.1)
    mid = sim.state()
    sim.step(0.1)
    b = sim.state()
    assert len(b.contacts) == 4 and b.t == pytest.approx(t0 + 0.3)
    vel = (b.pose - a.pose) / (b.t - a.t)
    rates = (b.theta - a.theta) / (b.t - a.t)
    cs = detect_contacts(scene_of(sim.layout, sim.object, mid.theta, mid.pose), sim.layout.mechanics.contact_tol_m)
    G, J = grasp_matrix(cs, mid.pose), normal_jacobians(cs, sim.layout.joints)
    sol = solve_motion(G, J[:, 0], J[:, 1], rates[0])
    # tolerance 1 % of the sliding speed; lift and rotation below 1e-5 (Pymunk's position correction)
    assert vel[0] == pytest.approx(sol.xdot_O[0], rel=1e-2)
    assert rates[1] == pytest.approx(sol.thetadot_T, rel=1e-2)
    assert abs(vel[1]) < 1e-5 and abs(vel[2]) < 1e-5


def ramp_to(sim: WholeArmRig, theta0: float, tau: float, ramp: float = 0.3) -> None:
    """Ramp the torque finger from TAU_SETTLE to ``tau`` (quasi-statically), left finger holding theta0."""
    n = round(ramp / 0.01)
    for k in range(1, n + 1):
        tau_k = TAU_SETTLE + k / n * (tau - TAU_SETTLE)
        sim.step(0.01, [FingerCommand("velocity", theta0), FingerCommand("torque", tau_ff=tau_k)])


def test_torque_inside_range_holds_outside_moves(settled):
    sim, snap, theta0 = settled
    sim.restore(snap)
    _, _, p = model_of(sim)
    r = torque_range_solver(sim.layout).solve(p)
    assert r.feasible and r.tau_min < TAU_SETTLE < r.tau_max
    # inside: 90 % of the way to each bound, and the middle -> held for 1 s: drift < 0.1 mm and < 1 mrad
    for tau in (
        r.tau_min + 0.9 * (r.tau_max - r.tau_min),
        0.5 * (r.tau_min + r.tau_max),
        r.tau_max - 0.9 * (r.tau_max - r.tau_min),
    ):
        sim.restore(snap)
        ramp_to(sim, theta0, tau)
        start = sim.state()
        sim.step(1.0)
        end = sim.state()
        assert np.linalg.norm(end.pose[:2] - start.pose[:2]) < 1e-4, tau
        assert abs(end.pose[2] - start.pose[2]) < 1e-3, tau
        assert [c.body for c in end.contacts] == ["floor", "floor", "left", "right"], tau
    # above tau_max (+10 % of it): the right finger tips the object off its floor edge against the left finger
    sim.restore(snap)
    ramp_to(sim, theta0, 1.1 * r.tau_max)
    start = sim.state()
    sim.step(1.0)
    end = sim.state()
    assert abs(end.pose[2] - start.pose[2]) > 0.02
    assert sum(c.body == "floor" for c in end.contacts) == 1
    # below tau_min (-0.05 N m): the torque finger lets go; the object slides away from the left finger's push
    sim.restore(snap)
    ramp_to(sim, theta0, r.tau_min - 0.05)
    start = sim.state()
    sim.step(1.0)
    end = sim.state()
    assert all(c.body != "right" for c in end.contacts)
    assert end.theta[1] < start.theta[1] - 0.1
    assert end.pose[0] - start.pose[0] > 5e-4
