"""The estimator's camera for a simulated rig, obtained the way a lab would obtain it (SPEC §1 camera).

``calibration.source: rendered``: render ``n_views`` checkerboard views with the *true* camera of the config
(:mod:`ilcframe.vision.checkerboard`), calibrate them with ``cv2.calibrateCamera``
(:func:`ilcframe.vision.calibration.calibrate`); ``source: file``: read a camera file. The plate pose then
comes from a rendered reference board on the plate (``plate_pose_source: reference_view``) seen through the
calibrated intrinsics, or from the config's ``pose`` section (``config``). The renderer's ground truth never
reaches the estimator except through those images, or through ``pose`` when asked for explicitly.

Results are memoised per configuration (the calibration is a deterministic function of it), so building many
cameras from one config calibrates once per process.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from dataclasses import dataclass

import numpy as np

from ilcframe.vision.calibration import CalibrationResult, calibrate, load_camera_file, plate_pose_from_view
from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.checkerboard import reference_board_pose, render_board, sample_board_poses
from ilcframe.vision.config import CameraConfig
from ilcframe.vision.raster import Sensor

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CalibratedCamera:
    """What the estimator knows: ``camera`` (calibrated intrinsics and plate pose), the calibration's
    reprojection error (px; NaN when read from a file without it) and the reference view's error (px)."""

    camera: PinholeCamera
    rms_px: float
    plate_pose_rms_px: float
    result: CalibrationResult | None = None


def calibrated_camera(cfg: CameraConfig) -> CalibratedCamera:
    """The estimator's camera for ``cfg`` (see the module docstring)."""
    keys = ("resolution", "intrinsics", "pose", "render", "calibration")
    key = json.dumps({k: dataclasses.asdict(cfg)[k] for k in keys}, sort_keys=True, default=str)
    if key not in _MEMO:
        _MEMO[key] = _calibrate(cfg)
    return _MEMO[key]


_MEMO: dict[str, CalibratedCamera] = {}


def _board_sensor(cfg: CameraConfig, truth: PinholeCamera, seed: int) -> Sensor:
    """The camera's sensor model (blur, vignetting, gradient, noise) for rendering calibration boards."""
    r = cfg.render
    return Sensor(*truth.size, r.blur_sigma_px, r.vignetting, r.gradient, r.read_noise_dn, r.shot_noise_gain, seed)


def _calibrate(cfg: CameraConfig) -> CalibratedCamera:
    truth = PinholeCamera.from_config(cfg)
    c = cfg.calibration
    pattern = (c.pattern[0], c.pattern[1])
    rng = np.random.default_rng(c.seed)
    result: CalibrationResult | None = None
    if c.source == "file":
        cam_file, K, dist, size = load_camera_file(c.file or "")
        if size != truth.size:
            raise ValueError(
                f"camera file {c.file} is for {size[0]}x{size[1]} px, the config renders "
                f"{truth.size[0]}x{truth.size[1]}"
            )
        rms = np.nan
    else:
        sensor = _board_sensor(cfg, truth, c.seed)
        poses = sample_board_poses(truth, pattern, c.square_m, c.n_views, rng)
        views = [
            render_board(truth, cfg.render, R, t, pattern, c.square_m, rng, sensor, c.board_supersample)
            for R, t in poses
        ]
        result = calibrate(views, pattern, c.square_m)
        K, dist, rms = result.K, result.dist, result.rms_px
        cam_file = None
        log.info("calibrated from %d rendered views: RMS reprojection error %.3f px", len(result.views_used), rms)
    if c.plate_pose_source == "config":
        R, t, ref_rms = truth.R, truth.t, np.nan
    elif cam_file is not None and c.source == "file":
        R, t, ref_rms = cam_file.R, cam_file.t, np.nan
    else:
        sensor = _board_sensor(cfg, truth, c.seed + 1)
        Rb, tb = reference_board_pose(truth, np.array(c.reference_origin_m))
        ref = render_board(truth, cfg.render, Rb, tb, pattern, c.reference_square_m, rng, sensor, c.board_supersample)
        R, t, ref_rms = plate_pose_from_view(
            ref,
            K,
            dist,
            pattern,
            c.reference_square_m,
            c.reference_origin_m,
            c.reference_origin_corner,
            c.reference_x_axis,
            c.reference_y_axis,
        )
    cam = PinholeCamera(K, dist, truth.size, R, t)
    return CalibratedCamera(cam, float(rms), float(ref_rms), result)
