"""Eq. 1: grasp matrix, normal Jacobians and the motion solve, checked by finite differences of the contact gaps."""

from __future__ import annotations

import numpy as np
import pytest

from ilcframe.errors import SingularContactError
from ilcframe.wholearm.mechanics.contacts import Contact, detect_contacts
from ilcframe.wholearm.mechanics.geometry import outward_normals
from ilcframe.wholearm.mechanics.kinematics import grasp_matrix, normal_jacobians, solve_motion
from ilcframe.wholearm.mechanics.scene import scene_of
from ilcframe.wholearm.mechanics.statics import object_point_wrench

TOL = 5e-4


def gaps(rig, obj, contacts: tuple[Contact, ...], theta, pose) -> np.ndarray:
    """Signed distance of each contact's vertex from the line of its edge, recomputed from the polygons."""
    sc = scene_of(rig, obj, theta, pose)
    polys = dict(zip(sc.environment_names, sc.environment))
    polys.update(left=sc.fingers[0], right=sc.fingers[1])
    out = []
    for c in contacts:
        other = polys[c.body]
        vert_poly, edge_poly = (sc.object, other) if c.vertex_owner == "object" else (other, sc.object)
        n = outward_normals(edge_poly)[c.edge]
        out.append(n @ (vert_poly[c.vertex] - edge_poly[c.edge]))
    return np.array(out)


def check_eq1_keeps_contacts(rig, obj, theta, pose, velocity_finger, thetadot_V=0.1):
    contacts = detect_contacts(scene_of(rig, obj, theta, pose), TOL)
    G = grasp_matrix(contacts, pose)
    J = normal_jacobians(contacts, rig.joints)
    T = 1 - velocity_finger
    sol = solve_motion(G, J[:, velocity_finger], J[:, T], thetadot_V)
    assert sol.rank == 4 and sol.consistent
    rates = np.zeros(2)
    rates[velocity_finger], rates[T] = thetadot_V, sol.thetadot_T
    # central differences of every contact gap along the solved motion vanish (to O(eps^2))
    eps = 1e-5
    d = (
        gaps(rig, obj, contacts, theta + eps * rates, pose + eps * sol.xdot_O)
        - gaps(rig, obj, contacts, theta - eps * rates, pose - eps * sol.xdot_O)
    ) / (2 * eps)
    np.testing.assert_allclose(d, 0.0, atol=1e-8)
    # ...while holding the object still would open or close the contacts at the finger speed
    d_still = gaps(rig, obj, contacts, theta + eps * rates, pose) - gaps(rig, obj, contacts, theta - eps * rates, pose)
    assert np.max(np.abs(d_still / (2 * eps))) > 1e-3
    return sol


def test_eq1_held_grasp_both_assignments(rig, asym, regular, asym_held):
    from ilcframe.wholearm.mechanics.grasp import held_configuration

    for obj, (theta, pose) in ((asym, asym_held), (regular, held_configuration(rig, regular))):
        for v in (0, 1):
            sol = check_eq1_keeps_contacts(rig, obj, theta, pose, v)
            assert sol.xdot_O[1] == pytest.approx(0.0, abs=1e-12)  # slides on the floor edge: no lift,
            assert sol.xdot_O[2] == pytest.approx(0.0, abs=1e-12)  # no rotation


def test_eq1_edge_edge_finger_contact(rig, regular, leaning):
    theta, pose = leaning(rig, regular, -np.deg2rad(15), 2)
    sol = check_eq1_keeps_contacts(rig, regular, theta, pose, velocity_finger=1)
    assert abs(sol.xdot_O[2]) > 1e-3  # rotates about its floor vertex
    assert np.isfinite(sol.condition) and sol.condition < 1e3


def test_grasp_matrix_and_jacobian_definitions(rig, asym, asym_held):
    theta, pose = asym_held
    cs = detect_contacts(scene_of(rig, asym, theta, pose), TOL)
    G = grasp_matrix(cs, pose)
    for i, c in enumerate(cs):  # column i = wrench about the object origin of a unit force along n_i at p_i
        np.testing.assert_allclose(G[:, i], object_point_wrench(c.point, c.normal, pose[:2]), atol=1e-15)
    J = normal_jacobians(cs, rig.joints)
    # J[i, f] = velocity along n_i of finger f's material point at p_i per unit joint rate (finite difference)
    for i, c in enumerate(cs):
        for f in (0, 1):
            h = 1e-6
            local = (c.point - rig.joints[f]) @ np.array(
                [[np.cos(theta[f]), -np.sin(theta[f])], [np.sin(theta[f]), np.cos(theta[f])]]
            )

            def at(th, local=local, f=f):
                return rig.joints[f] + np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]) @ local

            fd = (at(theta[f] + h) - at(theta[f] - h)) / (2 * h) @ c.normal
            assert J[i, f] == pytest.approx(fd if c.finger == f else 0.0, abs=1e-9)


def test_singular_contact_states_are_reported(rig, asym, asym_held):
    theta, pose = asym_held
    cs = detect_contacts(scene_of(rig, asym, theta, pose), TOL)
    G, J = grasp_matrix(cs, pose), normal_jacobians(cs, rig.joints)
    # three contacts: 3 x 4, rank 3
    with pytest.raises(SingularContactError, match=r"3 x 4 with rank 3"):
        solve_motion(G[:, :3], J[:3, 0], J[:3, 1], 0.1)
    # the torque finger touches nothing: its column vanishes
    cs_open = detect_contacts(scene_of(rig, asym, theta - [0.0, 0.05], pose), TOL)
    J_open = normal_jacobians(cs_open, rig.joints)
    with pytest.raises(SingularContactError, match="condition number inf"):
        solve_motion(grasp_matrix(cs_open, pose), J_open[:, 0], J_open[:, 1], 0.1)
    # a condition-number limit below this grasp's condition number
    with pytest.raises(SingularContactError, match="limit 10"):
        solve_motion(G, J[:, 0], J[:, 1], 0.1, max_condition=10.0)


def test_redundant_contacts_consistency(rig, asym, asym_held):
    theta, pose = asym_held
    cs = detect_contacts(scene_of(rig, asym, theta, pose), TOL)
    G, J = grasp_matrix(cs, pose), normal_jacobians(cs, rig.joints)
    # a repeated contact (n = 5) is redundant but consistent
    G5, J5 = np.hstack([G, G[:, 2:3]]), np.vstack([J, J[2:3]])
    sol = solve_motion(G5, J5[:, 0], J5[:, 1], 0.1)
    assert sol.consistent and sol.residual < 1e-12
    # a contact that the motion cannot keep (a fixed point on the velocity finger's path) is inconsistent
    extra = np.array([[1.0], [0.0], [0.0]])
    sol = solve_motion(np.hstack([G, extra]), np.r_[J[:, 0], 0.5], np.r_[J[:, 1], 0.0], 0.1)
    assert not sol.consistent and sol.residual > 1e-3
