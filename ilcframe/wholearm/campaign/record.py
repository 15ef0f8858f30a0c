"""The whole-arm trial record: logged signals (units, channel names) and the per-trial metrics.

Errors are desired minus actual; an orientation difference is wrapped to (-pi, pi]. Metrics, from the *true*
object pose (what really happened; the learner only ever sees the camera):

    rms_object_position_error_m      sqrt(mean_t |p_d(t) - p(t)|^2),  p = (x, y) of the object frame
    rms_object_orientation_error_rad sqrt(mean_t (theta_d(t) - theta(t))^2)
    rms_velocity_finger_error_rad    sqrt(mean_t (theta_Vd(t) - theta_V(t))^2), whichever finger is V at t
    reached_goal                     1 if the final pose is within trial.goal_tol_* of the plan's goal pose, else 0

and, for diagnosis, the same position error from the camera, the final position/orientation errors, the fraction
of valid camera frames and the RMS of the learned torques. A failed trial's metrics cover the samples before the
fault (reached_goal = 0).
"""

from __future__ import annotations

import numpy as np

from ilcframe.signals import TrialRecord
from ilcframe.wholearm.campaign.config import TrialConfig
from ilcframe.wholearm.campaign.learner import OBJECT_ERROR, VELOCITY_ERROR
from ilcframe.wholearm.campaign.reference import Reference, true_runs
from ilcframe.wholearm.campaign.trial import CONTACT_BODIES, TrialData
from ilcframe.wholearm.mechanics.layout import FINGERS
from ilcframe.wholearm.mechanics.modes import ManipulationMode

METRICS = {
    "rms_object_position_error_m": "RMS object position tracking error (true pose), m",
    "rms_object_orientation_error_rad": "RMS object orientation tracking error (true pose), rad",
    "rms_velocity_finger_error_rad": "RMS joint tracking error of the velocity-controlled finger, rad",
    "reached_goal": "1 if the object ends within the goal tolerance, else 0",
    "rms_object_position_error_measured_m": "RMS object position error seen by the camera, m",
    "final_position_error_m": "distance of the final object position from the goal, m",
    "final_orientation_error_rad": "absolute final orientation error from the goal, rad",
    "camera_valid_fraction": "fraction of camera frames with a valid pose",
    "rms_torque_feedforward_Nm": "RMS of the torque finger's applied torque tau_T, N m",
    "push_torque_Nm": "the first dynamic push's constant torque tau_T (plans with a push only), N m",
    "push_lead_torque_Nm": "the constant torque of the quasi-static lead before it (plans with a push only), N m",
}
#: metrics only a plan with a dynamic push has
PUSH_METRICS = ("push_torque_Nm", "push_lead_torque_Nm")
PRIMARY = "rms_object_position_error_m"

POSE = ["x", "y", "theta"]
UNITS_POSE = "m, m, rad"


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2 * np.pi)


def pose_error(desired: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """desired - actual for poses (N, 3), the angle wrapped."""
    e = desired - actual
    e[:, 2] = wrap(e[:, 2])
    return e


def _rms(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def push_constants(mode: np.ndarray, constant: np.ndarray, tau_T: np.ndarray) -> dict[str, float]:
    """The torques (from tau_T (N,)) of the first constant-torque window (``constant`` (N,) bool) that holds a
    dynamic push (``mode`` (N,)): its dynamic part and its quasi-static lead (the lead's key only if it has one);
    {} for a plan without a push."""
    for w in true_runs(constant):
        dyn = np.flatnonzero(mode[w] == ManipulationMode.DYNAMIC)
        if dyn.size:
            out = {"push_torque_Nm": float(tau_T[w.start + dyn[0]])}
            if dyn[0] > 0:
                out["push_lead_torque_Nm"] = float(tau_T[w.start])
            return out
    return {}


def declared_metrics(ref: Reference) -> dict[str, str]:
    """The metrics a trial on ``ref`` records: all of METRICS, less the push metrics its plan has no push for."""
    present = push_constants(ref.mode, ref.constant_torque, np.zeros(ref.n))
    return {name: doc for name, doc in METRICS.items() if name not in PUSH_METRICS or name in present}


def build_record(ref: Reference, d: TrialData, memory_tau: tuple[np.ndarray, np.ndarray], trial: TrialConfig):
    """The TrialRecord of one trial from its raw data; memory_tau = (tau_V, tau_T) the learned feedforward."""
    n, r = d.n_run, slice(0, d.n_run)
    V = ref.velocity_finger
    rows = np.arange(ref.n)
    e_true = pose_error(ref.pose_d, d.pose_true)
    e_meas = pose_error(ref.pose_d, d.pose_measured)
    e_V_enc = ref.theta_V - d.theta_enc[rows, V]
    e_V_true = ref.theta_V - d.theta[rows, V]
    final = n - 1
    goal_err = pose_error(ref.goal_pose[None, :], d.pose_true[final][None, :])[0]
    reached = (
        d.fault is None
        and np.hypot(goal_err[0], goal_err[1]) <= trial.goal_tol_position_m
        and abs(goal_err[2]) <= np.deg2rad(trial.goal_tol_orientation_deg)
    )
    metrics = {
        "rms_object_position_error_m": _rms(np.hypot(e_true[r, 0], e_true[r, 1])),
        "rms_object_orientation_error_rad": _rms(e_true[r, 2]),
        "rms_velocity_finger_error_rad": _rms(e_V_true[r]),
        "reached_goal": float(reached),
        "rms_object_position_error_measured_m": _rms(np.hypot(e_meas[r, 0], e_meas[r, 1])),
        "final_position_error_m": float(np.hypot(goal_err[0], goal_err[1])),
        "final_orientation_error_rad": float(abs(goal_err[2])),
        "camera_valid_fraction": d.n_valid_frames / d.n_frames if d.n_frames else 0.0,
        "rms_torque_feedforward_Nm": _rms(memory_tau[1]),
        **push_constants(ref.mode, ref.constant_torque, memory_tau[1]),
    }
    nan_after = np.arange(ref.n) >= n
    e_V_enc = np.where(nan_after, np.nan, e_V_enc)
    signals = {
        "pose_desired": ref.pose_d,
        "pose_true": d.pose_true,
        "pose_measured": d.pose_measured,
        "pose_online": d.pose_online,
        "object_error_true": e_true,
        OBJECT_ERROR: e_meas,
        "theta": d.theta,
        "theta_encoder": d.theta_enc,
        "theta_plan": ref.theta_plan,
        "theta_V_desired": ref.theta_V,
        "thetadot_V_desired": ref.thetadot_V,
        VELOCITY_ERROR: e_V_enc,
        "velocity_finger": V.astype(float),
        "command": d.tau_command,
        "motor_torque": d.tau_motor,
        "feedforward": d.tau_ff,
        "feedforward_velocity": memory_tau[0],
        "feedforward_torque": memory_tau[1],
        "torque_range": np.c_[ref.tau_lo, ref.tau_hi],
        "mode": ref.mode.astype(float),
        "constant_torque": ref.constant_torque.astype(float),
        "contact_count": d.contact_count,
        "contact_force": d.contact_force,
        "camera_valid": d.camera_valid,
    }
    units = {
        "pose_desired": UNITS_POSE,
        "pose_true": UNITS_POSE,
        "pose_measured": UNITS_POSE,
        "pose_online": UNITS_POSE,
        "object_error_true": UNITS_POSE,
        OBJECT_ERROR: UNITS_POSE,
        "theta": "rad",
        "theta_encoder": "rad",
        "theta_plan": "rad",
        "theta_V_desired": "rad",
        "thetadot_V_desired": "rad/s",
        VELOCITY_ERROR: "rad",
        "velocity_finger": "0 left, 1 right",
        "command": "N m",
        "motor_torque": "N m",
        "feedforward": "N m",
        "feedforward_velocity": "N m",
        "feedforward_torque": "N m",
        "torque_range": "N m",
        "mode": ", ".join(f"{int(m)} {m}" for m in ManipulationMode),
        "constant_torque": "1 held constant",
        "contact_count": "contacts",
        "contact_force": "N",
        "camera_valid": "1 valid",
    }
    channels = {
        name: POSE
        for name in ("pose_desired", "pose_true", "pose_measured", "pose_online", "object_error_true", OBJECT_ERROR)
    }
    channels.update(
        {
            name: list(FINGERS)
            for name in ("theta", "theta_encoder", "theta_plan", "command", "motor_torque", "feedforward")
        }
    )
    channels.update(
        {
            "torque_range": ["tau_min", "tau_max"],
            "contact_count": list(CONTACT_BODIES),
            "contact_force": list(CONTACT_BODIES),
        }
    )
    info = {
        "units": units,
        "channel_names": channels,
        "reference": ref.source,
        "switch_times_s": [float(x) for x in ref.switch_times],
        "goal_pose": [float(x) for x in ref.goal_pose],
        "n_camera_frames": d.n_frames,
    }
    status = "ok"
    if d.fault is not None:
        status = "failed"
        info.update(fault=d.fault.message, fault_kind=d.fault.kind, fault_t_s=d.fault.t)
    return TrialRecord(t=ref.t, signals=signals, metrics=metrics, status=status, info=info, frames=d.frames)
