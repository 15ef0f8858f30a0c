"""Open-loop execution of a plan in the Pymunk rig: the check that a plan is executable.

Trial-1 conditions of SPEC §1 without learning: at every sample t_i the velocity finger
(``plan.velocity_finger``) runs eq. 6 with zero feedforward on (``theta_v``, ``thetadot_v``) and the other
finger applies ``tau_trial1`` (or ``tau_trial2``) in torque mode; the commands are held for dt. The rig is
reset to the planned start configuration. Reported, against the plan:

- the object pose at every sample (N, 3) and the joint angles (N, 2);
- *contact agreement*: for every sample of a quasi-static stretch, whether all contacts the plan keeps there
  are touching (within ``contact_tol_m``) in the executed configuration, and for every subgoal of the path
  whether its contacts are touching at the sample nearest its time (within a window of +- ``window_s``);
- the final object error against the goal pose (position m, orientation rad) and the RMS pose tracking error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.wholearm.mechanics.layout import ObjectLayout, RigLayout
from ilcframe.wholearm.mechanics.modes import ControlMode, ManipulationMode
from ilcframe.wholearm.planning.features import Geometry, join
from ilcframe.wholearm.planning.plan_file import PlanBundle, features_from_rows
from ilcframe.wholearm.sim.motor import FingerCommand
from ilcframe.wholearm.sim.rig import WholeArmRig


@dataclass(frozen=True)
class OpenLoopResult:
    """pose (N, 3), theta (N, 2) executed; ``sample_agreement`` fraction of quasi-static samples whose planned
    contacts all touch; ``subgoals_passed`` (K+1,) bool per path subgoal; final errors against the goal
    pose."""

    pose: np.ndarray
    theta: np.ndarray
    sample_agreement: float
    subgoals_passed: np.ndarray
    final_position_error_m: float
    final_orientation_error_rad: float
    rms_position_error_m: float
    rms_orientation_error_rad: float

    @property
    def all_subgoals_passed(self) -> bool:
        return bool(np.all(self.subgoals_passed))


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def run_open_loop(
    bundle: PlanBundle,
    rig: RigLayout,
    obj: ObjectLayout,
    trial: int = 1,
    contact_tol_m: float = 1e-3,
    window_s: float = 0.1,
) -> OpenLoopResult:
    """Execute ``bundle`` open loop in a rig built from ``rig`` / ``obj`` (the planner's or mismatched)."""
    plan = bundle.plan
    tau = plan.tau_trial1 if trial == 1 else plan.tau_trial2
    q0 = np.asarray(bundle.details["subgoal_q"][0], dtype=float)
    sim = WholeArmRig(rig, obj)
    sim.reset(q0[:2], q0[2:])
    N = len(plan.t)
    pose, theta = np.zeros((N, 3)), np.zeros((N, 2))
    pose[0], theta[0] = q0[2:], q0[:2]
    dt = plan.dt
    for i in range(N - 1):
        V = int(plan.velocity_finger[i])
        cmds = [FingerCommand(), FingerCommand()]
        cmds[V] = FingerCommand(ControlMode.VELOCITY, float(plan.theta_v[i]), float(plan.thetadot_v[i]))
        cmds[1 - V] = FingerCommand(ControlMode.TORQUE, tau_ff=float(tau[i]))
        sim.step(dt, cmds)
        st = sim.state(with_contacts=False)
        pose[i + 1], theta[i + 1] = st.pose, st.theta
    return evaluate(bundle, rig, obj, pose, theta, contact_tol_m, window_s)


def evaluate(
    bundle: PlanBundle,
    rig: RigLayout,
    obj: ObjectLayout,
    pose: np.ndarray,
    theta: np.ndarray,
    contact_tol_m: float,
    window_s: float,
) -> OpenLoopResult:
    """Compare an executed run (pose (N, 3), theta (N, 2)) with the plan."""
    plan = bundle.plan
    geo = Geometry(rig, obj)
    kept = [features_from_rows(s.get("kept_features")) for s in bundle.info["subgoals"]]
    edge = bundle.details["edge"].astype(int)
    qs = plan.manipulation_mode == ManipulationMode.QUASI_STATIC
    ok = []
    for i in np.flatnonzero(qs):
        feats = kept[int(edge[i])]
        if feats:
            touching = set(geo.touching(join(theta[i], pose[i]), contact_tol_m))
            ok.append(all(f in touching for f in feats))
    sub_t = bundle.details["subgoal_time"]
    passed = []
    for k, s in enumerate(bundle.info["subgoals"]):
        feats = features_from_rows(s.get("touching_features"))
        if not np.isfinite(sub_t[k]):
            passed.append(False)
            continue
        idx = np.flatnonzero(np.abs(plan.t - sub_t[k]) <= window_s + 1e-9)
        hit = False
        for i in idx:
            touching = set(geo.touching(join(theta[i], pose[i]), contact_tol_m))
            core = [f for f in feats if f in set(kept[k]) | set(kept[min(k + 1, len(kept) - 1)])] or list(
                feats
            )
            if all(f in touching for f in core):
                hit = True
                break
        passed.append(hit)
    goal = np.asarray(bundle.info["goal_pose"], dtype=float)
    d = pose - plan.object_pose
    return OpenLoopResult(
        pose=pose,
        theta=theta,
        sample_agreement=float(np.mean(ok)) if ok else float("nan"),
        subgoals_passed=np.array(passed, dtype=bool),
        final_position_error_m=float(np.hypot(*(pose[-1, :2] - goal[:2]))),
        final_orientation_error_rad=float(abs(_wrap(pose[-1, 2] - goal[2]))),
        rms_position_error_m=float(np.sqrt(np.mean(np.sum(d[:, :2] ** 2, axis=1)))),
        rms_orientation_error_rad=float(np.sqrt(np.mean(_wrap(d[:, 2]) ** 2))),
    )
