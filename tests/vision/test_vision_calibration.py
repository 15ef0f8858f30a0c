"""Calibration from rendered checkerboards: intrinsics recovered, plate pose from a reference view, files."""

import dataclasses

import numpy as np
import pytest

from ilcframe.vision.calibration import (
    CalibrationError,
    calibrate,
    find_corners,
    load_camera_file,
    plate_pose_from_view,
    save_camera_file,
)
from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.checkerboard import board_corners, reference_board_pose, render_board, sample_board_poses
from ilcframe.vision.config import camera_config
from ilcframe.vision.plate_frame import CORNERS, DIRECTIONS
from ilcframe.vision.sim_calibration import calibrated_camera

CFG = camera_config()
TRUTH = PinholeCamera.from_config(CFG)
WORKSPACE = np.array([[x, y] for x in np.linspace(-0.18, 0.18, 7) for y in np.linspace(-0.05, 0.25, 7)])


def test_calibration_recovers_the_intrinsics():
    # reference: the renderer's ground truth (config). Tolerances: fx, fy within 0.3 %, cx, cy within 1.5 px,
    # k1 within 0.02, the distortion's radial profile within 0.3 px over the image, RMS reprojection error
    # below 0.15 px (the principal point trades off against the view poses, hence its looser bound)
    cal = calibrated_camera(CFG)
    K, d = cal.camera.K, cal.camera.dist
    assert K[0, 0] == pytest.approx(700.0, rel=3e-3) and K[1, 1] == pytest.approx(700.0, rel=3e-3)
    assert K[0, 2] == pytest.approx(321.3, abs=1.5) and K[1, 2] == pytest.approx(238.6, abs=1.5)
    assert d[0] == pytest.approx(-0.12, abs=0.02)
    assert cal.rms_px < 0.15
    assert len(cal.result.views_used) >= CFG.calibration.n_views - 2

    def radial_px(k, dist, r):  # radial displacement at normalized radius r, px
        return k[0, 0] * r * (dist[0] * r**2 + dist[1] * r**4 + dist[4] * r**6)

    r = np.linspace(0, 0.57, 20)  # out to the image corner (400 px / 700 px)
    assert np.abs(radial_px(K, d, r) - radial_px(TRUTH.K, TRUTH.dist, r)).max() < 0.3


def _mapping_error(cam, truth, h):
    """Plate-point errors (n,) in m of back-projecting the true images of the workspace grid with ``cam``."""
    return np.linalg.norm(cam.backproject_to_plane(truth.project_at_height(WORKSPACE, h), h) - WORKSPACE, axis=1)


def test_plate_pose_from_the_reference_view_maps_pixels_to_the_right_plate_points():
    # the estimator's camera (calibrated K, plate pose from one reference board) back-projects the image of a
    # point of the workspace grid (out to its corners, x = ±0.18, y = −0.05 / 0.25 m) to within 1 mm of where
    # it is, 0.3 mm RMS: a single near-frontal view fixes the plate's tilt only to ~0.4 deg, which shows
    # at the grid's far corners
    cal = calibrated_camera(CFG)
    err = _mapping_error(cal.camera, TRUTH, 0.01)
    assert err.max() < 1e-3 and np.sqrt(np.mean(err**2)) < 0.3e-3
    assert cal.plate_pose_rms_px < 0.3


def _named(names: dict, d: np.ndarray) -> str:
    return max(names, key=lambda k: float(np.dot(names[k], d)))


@pytest.mark.parametrize("roll_deg", [0.0, 90.0, 180.0])
def test_the_plate_frame_is_the_one_named_in_the_image_whatever_the_camera_roll(roll_deg):
    # the camera rolled: the plate's x runs right, up or left in the image; named so, the pose must be the truth
    cfg = dataclasses.replace(CFG, pose=dataclasses.replace(CFG.pose, roll_deg=roll_deg))
    truth = PinholeCamera.from_config(cfg)
    origin, square = np.array(cfg.calibration.reference_origin_m), cfg.calibration.reference_square_m
    Rb, tb = reference_board_pose(truth, origin)
    img = render_board(truth, cfg.render, Rb, tb, (9, 6), square, np.random.default_rng(0))
    o, ox, oy = truth.project_at_height(origin + np.array([[0, 0], [0.05, 0], [0, 0.05]]), 0.0)
    x_axis, y_axis = _named(DIRECTIONS, ox - o), _named(DIRECTIONS, oy - o)
    corner = _named(CORNERS, -(ox - o) - (oy - o))  # corner (0, 0) is the board's lowest x and y
    R, t, err = plate_pose_from_view(img, truth.K, truth.dist, (9, 6), square, origin, corner, x_axis, y_axis)
    assert err < 0.3
    np.testing.assert_allclose(R.T @ truth.R, np.eye(3), atol=0.02)  # within ~1 deg, not 90 or 180 deg off
    e = _mapping_error(truth.with_pose(R, t), truth, 0.0)
    assert e.max() < 1e-3 and np.sqrt(np.mean(e**2)) < 0.4e-3  # as above; rolled 90 deg the board spans less
    if roll_deg == 180.0:  # named by the default (x right, y up, bottom-left) it is the frame turned by 180 deg
        R2, _, _ = plate_pose_from_view(img, truth.K, truth.dist, (9, 6), square, origin)
        np.testing.assert_allclose(R2.T @ truth.R, np.diag([-1.0, -1.0, 1.0]), atol=0.02)


def test_detected_corners_are_subpixel():
    # rendered board vs its projected corners (nearest match): RMS below 0.15 px
    rng = np.random.default_rng(1)
    ((R, t),) = sample_board_poses(TRUTH, (9, 6), 0.025, 1, rng)
    img = render_board(TRUTH, CFG.render, R, t, (9, 6), 0.025, rng)
    det = find_corners(img, (9, 6))
    gt = TRUTH.with_pose(R, t).project(board_corners((9, 6), 0.025))
    d = np.min(np.linalg.norm(det[:, None] - gt[None], axis=2), axis=1)
    assert np.sqrt(np.mean(d**2)) < 0.15


def test_calibration_refuses_too_few_boards():
    blank = [np.full((480, 640), 200, np.uint8)] * 6
    with pytest.raises(CalibrationError, match="only 0 of 6 views"):
        calibrate(blank, (9, 6), 0.025, names=[f"img{i}.png" for i in range(6)])
    with pytest.raises(CalibrationError, match="no calibration images"):
        calibrate([], (9, 6), 0.025)
    with pytest.raises(CalibrationError, match="different"):
        calibrate(blank, (6, 6), 0.025)


def test_camera_file_round_trip(tmp_path):
    cal = calibrated_camera(CFG)
    path = tmp_path / "camera.yaml"
    save_camera_file(path, cal.result, (cal.camera.R, cal.camera.t), {"note": "test"})
    cam, K, dist, size = load_camera_file(path)
    np.testing.assert_allclose(K, cal.camera.K, rtol=1e-12)
    np.testing.assert_allclose(dist, cal.camera.dist, rtol=1e-12)
    np.testing.assert_allclose(cam.R, cal.camera.R, atol=1e-12)
    np.testing.assert_allclose(cam.t, cal.camera.t, atol=1e-15)
    assert size == (640, 480)
    (tmp_path / "bad.yaml").write_text("hello: 1\n")
    with pytest.raises(CalibrationError, match="not a camera file"):
        load_camera_file(tmp_path / "bad.yaml")
    with pytest.raises(CalibrationError, match="does not exist"):
        load_camera_file(tmp_path / "missing.yaml")
