"""One call for the quasi-static analysis of a configuration (SPEC §1 eqs. 1-5), for the planner and the campaign.

    contacts (detection) -> G_n, J_n (eq. 1 matrices) -> mode assignment by rank(G_C) (eqs. 4-5)
    -> eq. 2 data for the torque finger -> torque range (eq. 3)

and :func:`motion` solves eq. 1 for a velocity-finger rate in that analysis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.wholearm.mechanics.contacts import Contact, contact_state, detect_contacts
from ilcframe.wholearm.mechanics.kinematics import MotionSolution, grasp_matrix, normal_jacobians, solve_motion
from ilcframe.wholearm.mechanics.layout import ObjectLayout, RigLayout
from ilcframe.wholearm.mechanics.modes import ModeAssignment, assign_modes
from ilcframe.wholearm.mechanics.scene import scene_of
from ilcframe.wholearm.mechanics.statics import StaticsProblem, TorqueRange, statics_problem
from ilcframe.wholearm.mechanics.statics_lp import TorqueRangeSolver


@dataclass(frozen=True)
class GraspAnalysis:
    """Everything eqs. 1-5 say about one configuration. G (3, n), J (n, 2) (columns: left, right finger)."""

    theta: np.ndarray
    pose: np.ndarray
    contacts: tuple[Contact, ...]
    state_key: tuple
    G: np.ndarray
    J: np.ndarray
    modes: ModeAssignment
    statics: StaticsProblem
    torque_range: TorqueRange

    @property
    def velocity_finger(self) -> int:
        return self.modes.velocity_finger

    @property
    def torque_finger(self) -> int:
        return self.modes.torque_finger


def analyse_grasp(
    rig: RigLayout,
    obj: ObjectLayout,
    theta: np.ndarray,
    pose: np.ndarray,
    solver: TorqueRangeSolver,
    velocity_finger: int | None = None,
    tie_break: str = "keep",
    current: int | None = None,
) -> GraspAnalysis:
    """Analyse joint angles ``theta`` (2,) and object pose ``pose`` (3,).

    ``velocity_finger`` fixes the assignment (0 left, 1 right); None chooses it by the rank rule, ties by
    ``tie_break`` given the ``current`` velocity finger. The ranks are reported either way.
    """
    theta = np.asarray(theta, dtype=float)
    pose = np.asarray(pose, dtype=float)
    contacts = detect_contacts(scene_of(rig, obj, theta, pose), rig.mechanics.contact_tol_m)
    G = grasp_matrix(contacts, pose)
    J = normal_jacobians(contacts, rig.joints)
    modes = assign_modes(G, contacts, tie_break, current)
    if velocity_finger is not None and velocity_finger != modes.velocity_finger:
        modes = ModeAssignment(velocity_finger, modes.ranks, modes.tie, "given")
    problem = statics_problem(rig, obj, contacts, theta, pose, modes.torque_finger)
    return GraspAnalysis(
        theta=theta,
        pose=pose,
        contacts=contacts,
        state_key=contact_state(contacts),
        G=G,
        J=J,
        modes=modes,
        statics=problem,
        torque_range=solver.solve(problem),
    )


def motion(analysis: GraspAnalysis, thetadot_V: float, max_condition: float = 1e6) -> MotionSolution:
    """Eq. 1 in ``analysis``: the object velocity and torque-finger rate for velocity-finger rate ``thetadot_V``."""
    v, t = analysis.velocity_finger, analysis.torque_finger
    return solve_motion(analysis.G, analysis.J[:, v], analysis.J[:, t], thetadot_V, max_condition)
