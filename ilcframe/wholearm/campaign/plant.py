"""The whole-arm rig's side of a trial (the ``ilcframe.plant`` contract): the Pymunk rig with its servo, the fault
monitor and the camera, given the reference and the two learned feedforwards.

Inputs, each (N,) on the plan grid: ``t``, ``theta_V``, ``thetadot_V``, ``velocity_finger`` (0 left, 1 right) -
the reference, which the twin checks is the one it was configured with (it plans, monitors faults and injects
impulses on that same reference) - and ``tau_V``, ``tau_T``, N m, within the rig's +-tau_limit. The output holds
the arrays of :class:`~ilcframe.wholearm.campaign.trial.TrialData`, its counts and fault in ``info``, and the
camera frames; :func:`trial_data` turns it back.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ilcframe.errors import PlantRefusedError
from ilcframe.plant.contract import InputSpec, Observer, PlantOutput
from ilcframe.wholearm.campaign.faults import Fault
from ilcframe.wholearm.campaign.trial import TrialData, TrialRunner

REFERENCE_INPUTS = ("t", "theta_V", "thetadot_V", "velocity_finger")
ARRAYS = ("theta", "theta_enc", "pose_true", "pose_measured", "pose_online", "camera_valid", "tau_command",
          "tau_motor", "tau_ff", "contact_count", "contact_force")


def reference_inputs(runner: TrialRunner) -> dict[str, np.ndarray]:
    ref = runner.ref
    return {"t": ref.t, "theta_V": ref.theta_V, "thetadot_V": ref.thetadot_V,
            "velocity_finger": np.asarray(ref.velocity_finger, dtype=float)}


class WholeArmPlant:
    def __init__(self, runner: TrialRunner, tau_limit: float):
        self.runner, self.tau_limit = runner, tau_limit
        self.reference = reference_inputs(runner)

    def input_specs(self) -> dict[str, InputSpec]:
        n, lim = self.runner.ref.n, self.tau_limit
        return {"t": InputSpec((n,), 0.0, None, "s"), "theta_V": InputSpec((n,), unit="rad"),
                "thetadot_V": InputSpec((n,), unit="rad/s"), "velocity_finger": InputSpec((n,), 0.0, 1.0),
                "tau_V": InputSpec((n,), -lim, lim, "N m"), "tau_T": InputSpec((n,), -lim, lim, "N m")}

    def check(self, inputs: Mapping[str, np.ndarray]) -> None:
        for name in REFERENCE_INPUTS:
            if not np.array_equal(inputs[name], self.reference[name]):
                raise PlantRefusedError("reference", f"input {name!r} differs from the reference this rig was "
                                                     f"configured with ({self.runner.ref.source!r}); serve the "
                                                     "campaign's experiment config")

    def execute(self, inputs: Mapping[str, np.ndarray], k: int, rng: np.random.Generator,
                observe: Observer | None = None) -> PlantOutput:
        d = self.runner.run({"tau_V": inputs["tau_V"], "tau_T": inputs["tau_T"]}, k, rng, observe)
        fault = None if d.fault is None else {"kind": d.fault.kind, "t": d.fault.t, "message": d.fault.message}
        info = {"n_frames": d.n_frames, "n_valid_frames": d.n_valid_frames, "n_run": d.n_run, "fault": fault}
        return PlantOutput({name: getattr(d, name) for name in ARRAYS}, d.frames, info)


def trial_data(out: PlantOutput) -> TrialData:
    """The TrialData of a plant's output (the inverse of :meth:`WholeArmPlant.execute`)."""
    f = out.info.get("fault")
    fault = None if f is None else Fault(str(f["kind"]), float(f["t"]), str(f["message"]))
    return TrialData(**{name: out.signals[name] for name in ARRAYS}, n_frames=int(out.info["n_frames"]),
                     n_valid_frames=int(out.info["n_valid_frames"]), frames=list(out.frames), fault=fault,
                     n_run=int(out.info["n_run"]))
