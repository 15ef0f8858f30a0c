"""The whole-arm experiment end to end on the short push reference (no planner): mismatch, camera-only learning,
metrics, faults and the fault policy through the trial manager.

Reduced settings: a 1.2 s push, the camera at 20 Hz, a compliant servo (kP = 3 N m/rad) and a 20 % heavier object.
Tolerances are stated per test; reference values come from the reference's own goal, the configured mismatch and
the runs measured when the tests were written.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from _support import compose_config

from ilcframe.errors import ConfigError
from ilcframe.experiment import build_experiment
from ilcframe.rundir import MemoryStore
from ilcframe.runner.manager import TrialManager
from ilcframe.runner.seeding import trial_rng
from ilcframe.wholearm.campaign.learner import OBJECT_ERROR
from ilcframe.wholearm.campaign.record import METRICS, PUSH_METRICS

FAST = [
    "experiment=wholearm_asym_hexagon",
    "campaign.progress=false",
    "reference.kind=push",
    "reference.push.move_s=0.6",
    "reference.push.duration_s=1.2",
    "trial.camera_rate_hz=20",
    "trial.frame_decimation=4",
    # pinned here so that the campaign defaults can be retuned without changing what these tests measure
    "controller.kP_Nm_per_rad=3.0",
    "controller.kD_Nms_per_rad=0.12",
    "mismatch.object_mass_scale=1.2",
    "mismatch.torque_constant_scale=[0.9,0.9]",
    "learner.max_step_Nm=0.01",
    "learner.cost_horizon_s=0.0",
]


def fast_cfg(*extra):
    return compose_config([*FAST, *extra])


@pytest.fixture(scope="module")
def exp():
    return build_experiment(fast_cfg())


def test_open_loop_misses_the_goal_and_learning_removes_most_of_the_error(exp):
    # trial 1 is the plan executed with the feedback alone (tau_V = 0, the planned torque): with the default
    # mismatch and the compliant servo it ends > 1 cm from the goal (measured 22 mm). Five more trials of the
    # combined ILC cut the RMS position error to < 40 % of trial 1's (measured 31 %: the PD-type ILC removes ~17 %
    # of the velocity finger's static error per trial) and the final error by > 2x.
    memory = exp.learner.initial()
    errs, final = [], []
    for k in range(1, 7):
        rec = exp.run_trial(memory, k, trial_rng(0, k))
        assert rec.status == "ok"
        errs.append(rec.metrics["rms_object_position_error_m"])
        final.append(rec.metrics["final_position_error_m"])
        memory = exp.learner.update(memory, rec, k)
    assert final[0] > 0.01
    assert errs[-1] < 0.4 * errs[0]
    assert final[-1] < 0.5 * final[0]
    assert set(rec.metrics) == set(METRICS) - set(PUSH_METRICS)  # the push reference has no dynamic push
    assert set(exp.metrics) == set(rec.metrics)  # and declares none


def test_nominal_rig_with_stiff_servo_follows_the_plan_open_loop():
    # the same plan on the planner's own model with the rig config's stiff servo: trial 1 ends within 2 mm of the
    # goal (measured 1.1 mm: the servo yields ~3 mrad under the holding torque); the 2 cm of the default campaign
    # come from the mismatch and the compliant servo, not from the reference
    nominal = build_experiment(
        fast_cfg(
            "mismatch.object_mass_scale=1.0",
            "mismatch.torque_constant_scale=[1.0,1.0]",
            "mismatch.tilt_offset_deg=0.0",
            "mismatch.object_com_offset_m=[0.0,0.0]",
            "mismatch.joint_viscous_Nms=null",
            "mismatch.joint_coulomb_Nm=null",
            "controller.kP_Nm_per_rad=null",  # the rig config's servo, 100 N m/rad
            "controller.kD_Nms_per_rad=null",
        )
    )
    rec = nominal.run_trial(nominal.learner.initial(), 1, trial_rng(0, 1))
    assert rec.metrics["final_position_error_m"] < 2e-3
    assert rec.metrics["reached_goal"] == 1.0


def test_learner_reads_the_camera_not_the_simulator(exp):
    memory = exp.learner.initial()
    rec = exp.run_trial(memory, 1, trial_rng(0, 1))
    # the measured error is the plan minus the camera's pose (marker offsets bias it by up to ~1 mm)...
    e_meas, e_true = rec.signals[OBJECT_ERROR], rec.signals["object_error_true"]
    np.testing.assert_allclose(e_meas[:, :2], rec.signals["pose_desired"][:, :2] - rec.signals["pose_measured"][:, :2])
    gap = np.abs(e_meas[:, :2] - e_true[:, :2])
    assert 1e-5 < np.median(gap) < 2e-3
    # ...and the update does not change when the ground truth in the record is replaced by garbage
    a = exp.learner.update(memory, rec, 1)
    rec.signals["pose_true"] = np.full_like(rec.signals["pose_true"], 123.0)
    rec.signals["object_error_true"] = np.full_like(e_true, -7.0)
    rec.signals["theta"] = np.zeros_like(rec.signals["theta"])
    b = exp.learner.update(memory, rec, 1)
    assert all(np.array_equal(a[key], b[key]) for key in a)


def test_ejected_object_fails_the_trial_and_keeps_the_memory(tmp_path):
    # an upward impulse of 1.5 N s on the 0.42 kg object (3.5 m/s) at t = 0.4 s in trial 2 throws it out of the grasp
    cfg = fast_cfg(
        "campaign.n_trials=3", "faults.inject.trials=[2]", "faults.inject.t_s=0.4", "faults.inject.impulse_Ns=[0.0,1.5]"
    )
    mgr = TrialManager.start(tmp_path / "run", cfg)
    result = mgr.run()
    assert result.status == "done" and result.n_completed == 3
    ledger = [json.loads(x) for x in (tmp_path / "run" / "ledger.jsonl").read_text().splitlines()]
    assert [e["status"] for e in ledger] == ["ok", "failed", "ok"]
    assert ledger[1]["fault"].startswith(("object ejected", "object dropped", "object lost"))
    assert ledger[1]["metrics"]["reached_goal"] == 0.0
    store = MemoryStore(tmp_path / "run")
    m1, m2 = store.load(1), store.load(2)
    assert all(np.array_equal(m1[key], m2[key]) for key in m1)
    # trial 3 learned from trial 1's memory: same as an uninterrupted trial-2 update would give
    assert int(store.load(3)["n_updates"][0]) == 2


def test_fault_policy_stop_ends_the_campaign(tmp_path):
    cfg = fast_cfg(
        "campaign.n_trials=3",
        "campaign.fault_policy=stop",
        "faults.inject.trials=[1]",
        "faults.inject.t_s=0.3",
        "faults.inject.impulse_Ns=[0.5,2.0]",
    )
    result = TrialManager.start(tmp_path / "run", cfg).run()
    assert result.status == "stopped" and result.n_completed == 1


def test_bad_config_names_the_key():
    with pytest.raises(ConfigError, match=r"learner\.kLT"):
        build_experiment(fast_cfg("learner.kLT=-1"))
    with pytest.raises(ConfigError, match=r"mismatch\.torque_constant_scale"):
        build_experiment(fast_cfg("mismatch.torque_constant_scale=[1.0]"))
    with pytest.raises(ConfigError, match=r"reference\.kind"):
        build_experiment(fast_cfg("reference.kind=nowhere"))


def test_trial_log_holds_what_foxglove_and_the_notebook_need(exp):
    import io

    import cv2

    from ilcframe.recording.reader import read_trial
    from ilcframe.recording.writer import write_trial_stream

    rec = exp.run_trial(exp.learner.initial(), 1, trial_rng(0, 1))
    buf = io.BytesIO()
    write_trial_stream(buf, rec, 1, {"experiment": exp.name})
    back = read_trial(io.BytesIO(buf.getvalue()))
    for name in (
        "pose_desired",
        "pose_true",
        "pose_measured",
        "theta",
        "command",
        "feedforward",
        "torque_range",
        "mode",
        "contact_count",
        "contact_force",
        "velocity_finger_error",
        "feedforward_torque",
    ):
        np.testing.assert_array_equal(back.signals[name], rec.signals[name])
        assert name in rec.info["units"]
    # decimated camera frames: 1.2 s at 20 Hz = 25 frames, every 4th kept -> 7, decodable 640x480 images
    assert len(back.frames) == 7
    img = cv2.imdecode(np.frombuffer(back.frames[0].data, np.uint8), cv2.IMREAD_UNCHANGED)
    assert img.shape[:2] == (480, 640)
    # every path of the Foxglove layout names a logged signal and a channel inside it
    from pathlib import Path

    layout = json.loads(
        (Path(__file__).resolve().parents[3] / "analysis" / "wholearm_foxglove_layout.json").read_text()
    )
    paths = [p["value"] for c in layout["configById"].values() for p in c.get("paths", [])]
    assert len(paths) >= 15
    for p in paths:
        topic, index = p.split(".value[")
        name = topic.removeprefix("/signals/")
        arr = back.signals[name]
        assert int(index.rstrip("]")) < (1 if arr.ndim == 1 else arr.shape[1]), p
    assert layout["configById"]["Image!camera"]["imageMode"]["imageTopic"] == "/camera/image"


def test_roles_swap_at_the_control_mode_swap():
    # push right with the left finger, then swap: the right finger pushes back while the left is torque-controlled.
    # In torque mode the motor delivers exactly k_scale * tau_T (FAST's torque_constant_scale = 0.9, no
    # saturation); the torque held over [t_{i-1}, t_i) shows up in the state read at t_i.
    e = build_experiment(
        fast_cfg(
            "reference.push.return_travel_deg=5.0",
            "reference.push.return_move_s=0.5",
            "reference.push.switch_hold_s=0.2",
            "reference.push.duration_s=1.8",
        )
    )
    ref = e.ref
    assert ref.switch_times.tolist() == pytest.approx([0.8])
    mem = e.learner.initial()
    rec = e.run_trial(mem, 1, trial_rng(0, 1))
    V = ref.velocity_finger
    i = np.arange(1, ref.n)
    T_prev = 1 - V[i - 1]
    motor = rec.signals["motor_torque"][i, T_prev]
    np.testing.assert_allclose(motor, 0.9 * mem["tau_T"][i - 1], rtol=1e-12, atol=1e-12)
    assert set(V[:80]) == {0} and set(V[80:]) == {1}
    # after the switch the right finger is servoed onto its planned angle: in trial 1 it starts far from it (the
    # compliant left finger gave way during the push; measured 0.29 rad) and the error falls below 30 % of that
    # within the 0.2 s hold (measured 10 %)
    err = np.abs(rec.signals["theta_V_desired"][80:100] - rec.signals["theta"][80:100, 1])
    assert err[0] > 0.05 and err[-1] < 0.3 * err[0]
