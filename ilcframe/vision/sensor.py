"""The in-loop camera: samples the rig at its frame rate, renders, estimates, delays (SPEC §1: the learner sees
the object only through the camera).

Timing. Frame k is exposed over [t_k − T/2, t_k + T/2] around its capture instant t_k = t0 + k / f (the
timestamp of the measurement; motion blur is centred on it) and becomes available to the controller at
t_k + latency. A call ``camera(t, scene)`` captures every frame with t_k <= t, rendering the scene moved back
to t_k with its twist (``scene.advanced(t_k − t)``; exact to first order, the step is below one frame period),
and returns the newest measurement available at t (None before the first one).

Pose continuity. Each frame's theta is taken within π of the previous output, so the measured theta is
continuous (not wrapped) over a trial. Lost markers: online, an invalid frame holds the last output
(``hold_last`` and ``interpolate``) or raises ``MarkerLostError`` when delivered (``raise``);
:meth:`Camera.series` applies the policy to the whole trial (there ``interpolate`` interpolates).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

from ilcframe.errors import GeometryError, MarkerLostError
from ilcframe.signals import CameraFrame
from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.config import CameraConfig, MarkerConfig, camera_config, marker_config
from ilcframe.vision.filters import LOST_POLICY_FUNCTIONS, make_filter, unwrap_valid
from ilcframe.vision.pose import PoseEstimator
from ilcframe.vision.render import Renderer
from ilcframe.vision.scene import MarkerLayout, SceneGeometry
from ilcframe.vision.sim_calibration import CalibratedCamera, calibrated_camera

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PoseMeasurement:
    """One camera frame's result. pose (3,): what the controller uses (filtered, lost frames held; NaN before
    the first valid frame); raw_pose (3,): the estimator's output (NaN when invalid); times in s."""

    frame_index: int
    t_capture: float
    t_available: float
    pose: np.ndarray
    raw_pose: np.ndarray
    valid: bool
    residual: float
    reason: str


@dataclass(frozen=True)
class MeasuredSeries:
    """A trial's frames, time-first: t_capture (M,), t_available (M,), pose (M, 3) with the lost policy applied
    over the whole trial (theta continuous), raw_pose (M, 3) (NaN where invalid), valid (M,), residual (M,)."""

    t_capture: np.ndarray
    t_available: np.ndarray
    pose: np.ndarray
    raw_pose: np.ndarray
    valid: np.ndarray
    residual: np.ndarray

    def on_grid(self, t: np.ndarray, align: str = "capture") -> np.ndarray:
        """The measured pose on time grid t (N,), (N, 3).

        align="capture": interpolated in capture time (latency removed; what an offline learner should use).
        align="available": the newest pose available at each t (zero-order hold with the latency, what the
        controller saw); NaN before the first one.
        """
        t = np.asarray(t, float)
        if len(self.t_capture) == 0:
            return np.full((len(t), 3), np.nan)
        if align == "capture":
            ok = np.all(np.isfinite(self.pose), axis=1)
            if not ok.any():
                return np.full((len(t), 3), np.nan)
            return np.stack([np.interp(t, self.t_capture[ok], self.pose[ok, j]) for j in range(3)], axis=1)
        if align == "available":
            idx = np.searchsorted(self.t_available, t, side="right") - 1
            out = np.full((len(t), 3), np.nan)
            out[idx >= 0] = self.pose[idx[idx >= 0]]
            return out
        raise ValueError(f"align must be 'capture' or 'available', got {align!r}")


class Camera:
    """The emulated camera of one rig (see the module docstring).

    cfg: the ``camera`` section; markers: the layout on the object; calibrated: the estimator's camera (default:
    obtained as ``cfg.calibration`` says, see :mod:`ilcframe.vision.sim_calibration`).
    """

    def __init__(self, cfg: CameraConfig, markers: MarkerLayout, calibrated: CalibratedCamera | None = None):
        self.cfg, self.markers = cfg, markers
        self.truth = PinholeCamera.from_config(cfg)
        self.renderer = Renderer(self.truth, cfg.render, seed=cfg.seed)
        self.calibrated = calibrated if calibrated is not None else calibrated_camera(cfg)
        self.estimator = PoseEstimator(self.calibrated.camera, markers, cfg.estimator)
        self.period = 1.0 / cfg.frame_rate_hz
        self._policy = LOST_POLICY_FUNCTIONS[cfg.estimator.lost_policy]
        self.reset(np.random.default_rng(0))

    @classmethod
    def from_config(cls, camera: object = None, markers: object = None) -> Camera:
        """Build from the ``camera`` and ``markers`` config sections (mappings, OmegaConf or YAML paths)."""
        cam_cfg = camera if isinstance(camera, CameraConfig) else camera_config(camera)  # type: ignore[arg-type]
        mk_cfg = markers if isinstance(markers, MarkerConfig) else marker_config(markers)  # type: ignore[arg-type]
        return cls(cam_cfg, MarkerLayout.from_config(mk_cfg))

    def reset(self, rng: np.random.Generator, t0: float = 0.0) -> None:
        """Start a trial: frame 0 is captured at t0; frame noise is drawn from ``rng``."""
        self.rng = rng
        self.t0 = float(t0)
        self._next = 0
        self._records: list[PoseMeasurement] = []
        self._delivered = -1
        self._filter = make_filter(self.cfg.estimator.filter)
        self._out: np.ndarray | None = None
        self._hint: np.ndarray | None = None
        self.frames: list[CameraFrame] = []

    def capture_time(self, k: int) -> float:
        return self.t0 + k * self.period

    def __call__(self, t: float, scene: SceneGeometry) -> PoseMeasurement | None:
        """Capture the frames due by time t (scene: the rig at t) and return the newest available measurement."""
        mk = scene.markers
        if mk is not self.markers and not (
            np.array_equal(mk.positions_obj, self.markers.positions_obj)
            and mk.radius == self.markers.radius
            and mk.face_height == self.markers.face_height
        ):
            raise GeometryError(
                "the scene's marker layout differs from the one the camera estimates with (the markers config); "
                "build the SceneGeometry with camera.markers"
            )
        while self.capture_time(self._next) <= t + 1e-12:
            tk = self.capture_time(self._next)
            self._records.append(self._capture(self._next, tk, scene.advanced(tk - t)))
            self._next += 1
        newest = None
        latency = self.cfg.latency_s
        while self._delivered + 1 < len(self._records) and self._records[self._delivered + 1].t_available <= t + 1e-12:
            self._delivered += 1
            newest = self._records[self._delivered]
            if not newest.valid and self.cfg.estimator.lost_policy == "raise":
                raise MarkerLostError(
                    f"camera frame {newest.frame_index} at t = {newest.t_capture:.4f} s (delivered at "
                    f"{newest.t_capture + latency:.4f} s): {newest.reason}; set camera.estimator.lost_policy to "
                    "hold_last or interpolate to continue through lost frames"
                )
        return self._records[self._delivered] if self._delivered >= 0 else None

    def _capture(self, k: int, tk: float, scene: SceneGeometry) -> PoseMeasurement:
        image = self.renderer.render(scene, self.rng, self.cfg.exposure_s)
        est = self.estimator.estimate(image, self._hint)
        raw = est.pose.copy()
        if est.valid:
            if self._out is not None:  # keep theta continuous over the trial
                raw[2] = self._out[2] + np.mod(raw[2] - self._out[2] + np.pi, 2 * np.pi) - np.pi
            self._hint = est.pose
        filtered = self._filter.update(tk, raw if est.valid else None)
        if est.valid and filtered is not None:
            self._out = filtered
        pose = self._out.copy() if self._out is not None else np.full(3, np.nan)
        self._log_frame(k, tk, image)
        return PoseMeasurement(k, tk, tk + self.cfg.latency_s, pose, raw, est.valid, est.residual, est.reason)

    def _log_frame(self, k: int, tk: float, image: np.ndarray) -> None:
        lc = self.cfg.log
        if lc.decimation == 0 or k % lc.decimation:
            return
        if lc.format == "jpeg":
            ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, lc.jpeg_quality])
        else:
            ok, buf = cv2.imencode(".png", image)
        if not ok:
            raise RuntimeError(f"could not encode camera frame {k} as {lc.format}")
        self.frames.append(CameraFrame(t=tk, data=buf.tobytes(), format=lc.format, frame_id=lc.frame_id))

    @property
    def measurements(self) -> list[PoseMeasurement]:
        """Every frame captured so far in this trial (including those not yet delivered)."""
        return list(self._records)

    def series(self) -> MeasuredSeries:
        """The trial's frames with the lost-marker policy applied over the whole trial."""
        rec = self._records
        tc = np.array([r.t_capture for r in rec], float)
        ta = np.array([r.t_available for r in rec], float)
        valid = np.array([r.valid for r in rec], bool)
        raw = np.array([r.raw_pose for r in rec], float).reshape(-1, 3)
        res = np.array([r.residual for r in rec], float)
        filtered = np.array([r.pose for r in rec], float).reshape(-1, 3)
        base = np.where(valid[:, None], filtered, np.nan)
        base[:, 2] = unwrap_valid(base[:, 2], valid)
        pose = self._policy(tc, base, valid, [r.reason for r in rec])
        return MeasuredSeries(tc, ta, pose, raw, valid, res)
