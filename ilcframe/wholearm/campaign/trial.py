"""One whole-arm trial: the mismatched Pymunk rig driven by the plan and the learned feedforward, watched by the
emulated camera (SPEC §1 eqs. 6 and 9).

Control period dt = the plan's grid (0.01 s); the rig runs its 1 kHz physics inside each period. At t_i:

    read the rig (joint angles through the encoder, contacts for the log) and give the camera the scene
    V = velocity_finger[i], T = 1 - V
    finger V: velocity mode, theta_d = theta_V[i], thetadot_d = thetadot_V[i], tau_ff = tau_V[i]   (eq. 6, the
              rig's servo adds kP e + kD edot)
    finger T: torque mode, tau = tau_T[i]                                                        (eq. 9's output)
    step the rig to t_{i+1}

The learner's signals come from sensors only: e_V = theta_Vd - encoder angle, and the object error from the camera
series with the latency removed (poses interpolated at the frames' capture times onto the grid). The true pose is
kept for the metrics and the logs. A fault (:mod:`ilcframe.wholearm.campaign.faults`) stops the trial; the
samples after it are NaN.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ilcframe.errors import MarkerLostError
from ilcframe.experiment import Memory
from ilcframe.signals import CameraFrame
from ilcframe.vision.config import CameraConfig
from ilcframe.vision.pose import PoseEstimator
from ilcframe.vision.scene import MarkerLayout, SceneGeometry
from ilcframe.vision.sensor import Camera
from ilcframe.wholearm.campaign.config import FaultConfig, TrialConfig
from ilcframe.wholearm.campaign.faults import Fault, FaultMonitor
from ilcframe.wholearm.campaign.reference import Reference
from ilcframe.wholearm.mechanics.layout import FINGERS, ObjectLayout, RigLayout
from ilcframe.wholearm.mechanics.modes import ControlMode
from ilcframe.wholearm.mechanics.scene import finger_polygon
from ilcframe.wholearm.sim.motor import FingerCommand
from ilcframe.wholearm.sim.rig import WholeArmRig

#: columns of the contact summary signals
CONTACT_BODIES = ("environment", *FINGERS)


@dataclass
class TrialData:
    """Raw arrays of one trial, time-first on the plan grid (N = len(t)); NaN after a fault.

    theta, theta_enc (N, 2): true and encoder joint angles; pose_true (N, 3); pose_measured (N, 3) camera series at
    capture times; pose_online (N, 3) the newest measurement available at t_i (what a controller would see);
    camera_valid (N,) that measurement's flag; tau_command, tau_motor (N, 2) of the last physics step before t_i;
    tau_ff (N, 2) the feedforward each finger was given at t_i; contact_count, contact_force (N, 3) per body in
    CONTACT_BODIES; n_valid_frames, n_frames; frames; fault or None; n_run samples simulated.
    """

    theta: np.ndarray
    theta_enc: np.ndarray
    pose_true: np.ndarray
    pose_measured: np.ndarray
    pose_online: np.ndarray
    camera_valid: np.ndarray
    tau_command: np.ndarray
    tau_motor: np.ndarray
    tau_ff: np.ndarray
    contact_count: np.ndarray
    contact_force: np.ndarray
    n_frames: int
    n_valid_frames: int
    frames: list[CameraFrame]
    fault: Fault | None
    n_run: int


def quantise(theta: np.ndarray, counts_per_rev: int) -> np.ndarray:
    """Encoder reading of angles (rad), rounded to the nearest count."""
    res = 2 * np.pi / counts_per_rev
    return np.round(np.asarray(theta) / res) * res


def in_loop_camera_config(cfg: CameraConfig, trial: TrialConfig) -> CameraConfig:
    """The camera config with the trial's frame rate and frame decimation (everything else kept)."""
    rate = cfg.frame_rate_hz if trial.camera_rate_hz is None else trial.camera_rate_hz
    log = dataclasses.replace(cfg.log, decimation=trial.frame_decimation)
    return dataclasses.replace(cfg, frame_rate_hz=float(rate), log=log)


def misplaced_marker_camera(cfg: CameraConfig, nominal: MarkerLayout, actual: MarkerLayout) -> Camera:
    """A camera that draws the markers where they really are (``actual``) while its pose estimator fits the
    nominal layout of the markers config: a marker placement error (``mismatch.marker_offset_m``).

    ``Camera`` renders the scene's markers and refuses a scene whose layout differs from its own, so it is built
    with the actual layout and its estimator is then rebuilt on the nominal one (``PoseEstimator`` is the same
    public class the camera uses)."""
    camera = Camera(cfg, actual)
    if not np.array_equal(actual.positions_obj, nominal.positions_obj):
        camera.estimator = PoseEstimator(camera.calibrated.camera, nominal, cfg.estimator)
    return camera


class TrialRunner:
    """Runs trials of one reference on one (mismatched) rig with one camera."""

    def __init__(
        self,
        ref: Reference,
        rig: RigLayout,
        obj: ObjectLayout,
        camera: Camera,
        true_markers: MarkerLayout,
        trial: TrialConfig,
        faults: FaultConfig,
    ):
        self.ref, self.rig_layout, self.obj = ref, rig, obj
        self.camera, self.true_markers = camera, true_markers
        self.trial, self.faults = trial, faults
        self.rig = WholeArmRig(rig, obj)
        self.monitor = FaultMonitor(faults, ref.t, ref.pose_d[:, :2])
        self.env = [p for _, p in rig.environment]

    def _scene(self, pose: np.ndarray, twist: np.ndarray, theta: np.ndarray) -> SceneGeometry:
        links = [finger_polygon(self.rig_layout, f, float(theta[f])) for f in (0, 1)]
        return SceneGeometry(self.obj.vertices, pose, self.true_markers, twist, links, self.env)

    def _inject(self, k: int, t0: float, t1: float) -> None:
        inj = self.faults.inject
        if k in inj.trials and t0 <= inj.t_s < t1:
            body = self.rig.h.obj  # the object's Pymunk body; its frame is at the centre of mass
            body.apply_impulse_at_local_point(tuple(float(v) for v in inj.impulse_Ns), (0.0, 0.0))

    def run(self, memory: Memory, k: int, rng: np.random.Generator, observe=None) -> TrialData:
        """Trial k with the feedforward in ``memory`` (``tau_V``, ``tau_T``); ``rng`` draws the camera noise;
        ``observe(t, sample)``, if given, sees every sample (``ilcframe.plant.contract.Observer``)."""
        ref, n = self.ref, self.ref.n
        nan2, nan3 = np.full((n, 2), np.nan), np.full((n, 3), np.nan)
        d = TrialData(
            theta=nan2.copy(),
            theta_enc=nan2.copy(),
            pose_true=nan3.copy(),
            pose_measured=nan3.copy(),
            pose_online=nan3.copy(),
            camera_valid=np.zeros(n),
            tau_command=nan2.copy(),
            tau_motor=nan2.copy(),
            tau_ff=nan2.copy(),
            contact_count=nan3.copy(),
            contact_force=nan3.copy(),
            n_frames=0,
            n_valid_frames=0,
            frames=[],
            fault=None,
            n_run=0,
        )
        tau_V, tau_T = memory["tau_V"], memory["tau_T"]
        self.rig.reset(ref.theta0, ref.pose0)
        self.camera.reset(rng)
        self.monitor.reset()
        counts = self.trial.encoder_counts_per_rev
        for i in range(n):
            st = self.rig.state()
            d.theta[i], d.pose_true[i] = st.theta, st.pose
            d.theta_enc[i] = quantise(st.theta, counts)
            d.tau_command[i], d.tau_motor[i] = st.tau_command, st.tau_motor
            self._contacts(d, i, st.contacts)
            d.n_run = i + 1
            if observe is not None:
                observe(float(ref.t[i]), {"theta": st.theta, "pose_true": st.pose, "command": st.tau_command})
            try:
                m = self.camera(float(ref.t[i]), self._scene(st.pose, st.twist, st.theta))
            except MarkerLostError as e:
                d.fault = Fault("lost", float(ref.t[i]), f"object lost: {e}")
                break
            if m is not None:
                d.pose_online[i], d.camera_valid[i] = m.pose, float(m.valid)
            fault = self.monitor.check(
                float(ref.t[i]),
                None if m is None else m.t_capture,
                None if m is None else m.pose,
                bool(m is not None and m.valid),
            )
            if fault is not None:
                d.fault = fault
                break
            V = int(ref.velocity_finger[i])
            d.tau_ff[i, V], d.tau_ff[i, 1 - V] = tau_V[i], tau_T[i]
            if i == n - 1:
                break
            cmds = [FingerCommand(), FingerCommand()]
            cmds[V] = FingerCommand(
                ControlMode.VELOCITY, float(ref.theta_V[i]), float(ref.thetadot_V[i]), float(tau_V[i])
            )
            cmds[1 - V] = FingerCommand(ControlMode.TORQUE, tau_ff=float(tau_T[i]))
            self._inject(k, float(ref.t[i]), float(ref.t[i + 1]))
            self.rig.step(float(ref.t[i + 1] - ref.t[i]), cmds)
        series = self.camera.series()
        d.n_frames, d.n_valid_frames = len(series.valid), int(np.sum(series.valid))
        d.pose_measured[: d.n_run] = series.on_grid(ref.t[: d.n_run], align="capture")
        d.frames = list(self.camera.frames)
        return d

    @staticmethod
    def _contacts(d: TrialData, i: int, contacts) -> None:
        count, force = np.zeros(3), np.zeros(3)
        for c in contacts:
            j = 0 if c.finger is None else 1 + int(c.finger)
            count[j] += 1
            force[j] += c.force
        d.contact_count[i], d.contact_force[i] = count, force
