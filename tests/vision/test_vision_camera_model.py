"""Camera model: projection against the pinhole equations, back-projection round trips, the look-at pose."""

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ilcframe.vision.camera_model import PinholeCamera, look_at
from ilcframe.vision.config import camera_config

K = np.array([[700.0, 0.0, 320.0], [0.0, 690.0, 240.0], [0.0, 0.0, 1.0]])


def _frontal(d=0.5):
    R, t = look_at(np.array([0.0, 0.0, d]), np.zeros(3))
    return PinholeCamera(K, np.zeros(5), (640, 480), R, t)


def test_frontal_pinhole_matches_hand_computed_projection():
    # camera on the plate normal at distance d: u = cx + fx x / d, v = cy - fy y / d (image y down, plate y up);
    # exact up to float rounding
    cam = _frontal(d=0.5)
    xy = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.1], [-0.07, 0.03]])
    uv = cam.project_at_height(xy, 0.0)
    expected = np.c_[320.0 + 700.0 * xy[:, 0] / 0.5, 240.0 - 690.0 * xy[:, 1] / 0.5]
    np.testing.assert_allclose(uv, expected, atol=1e-9)
    # a point 0.02 m above the plate is 0.48 m away: scale grows by 0.5 / 0.48
    np.testing.assert_allclose(cam.project_at_height(np.array([[0.1, 0.0]]), 0.02)[0, 0], 320 + 700 * 0.1 / 0.48)
    assert cam.pixels_per_metre(0.0) == pytest.approx(np.sqrt(700 * 690) / 0.5, rel=1e-12)


def test_look_at_is_a_rotation_through_the_target_with_image_up_along_plate_y():
    R, t = look_at(np.array([0.03, 0.05, 0.6]), np.array([0.0, 0.09, 0.0]), roll=0.0)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    cam = PinholeCamera(K, np.zeros(5), (640, 480), R, t)
    np.testing.assert_allclose(cam.project(np.array([[0.0, 0.09, 0.0]])), [[320.0, 240.0]], atol=1e-9)
    up = cam.project(np.array([[0.0, 0.19, 0.0]]))[0] - cam.project(np.array([[0.0, 0.09, 0.0]]))[0]
    assert up[1] < 0 and abs(up[0]) < 0.1 * abs(up[1])  # plate +y points up in the image


@settings(max_examples=40, deadline=None)
@given(
    x=st.floats(-0.2, 0.2),
    y=st.floats(-0.08, 0.26),
    h=st.floats(0.0, 0.03),
)
def test_backprojection_inverts_projection_with_distortion(x, y, h):
    # reference: cv2.projectPoints; the inverse must recover the plate point to 1e-8 m (undistortion iterated
    # to 1e-9 px)
    cam = PinholeCamera.from_config(camera_config())
    uv = cam.project_at_height(np.array([[x, y]]), h)
    np.testing.assert_allclose(cam.backproject_to_plane(uv, h), [[x, y]], atol=1e-8)


def test_projection_agrees_with_cv2_on_the_default_camera():
    cfg = camera_config()
    cam = PinholeCamera.from_config(cfg)
    pts = np.random.default_rng(0).uniform([-0.2, -0.05, 0], [0.2, 0.25, 0.02], (50, 3))
    ref = cv2.projectPoints(pts, cv2.Rodrigues(cam.R)[0], cam.t, cam.K, cam.dist)[0].reshape(-1, 2)
    np.testing.assert_allclose(cam.project(pts), ref, atol=1e-9)
    # the default camera sees the whole workspace (object centres ± 0.06 m) inside the 640x480 frame
    corners = np.array([[x, y] for x in (-0.18, 0.18) for y in (-0.06, 0.26)])
    uv = cam.project_at_height(corners, 0.01)
    assert np.all((uv > 0) & (uv < [640, 480]))


def test_camera_rejects_bad_matrices():
    with pytest.raises(ValueError, match="K"):
        PinholeCamera(np.eye(2), np.zeros(5), (640, 480), np.eye(3), np.zeros(3))
    with pytest.raises(ValueError, match="rotation"):
        PinholeCamera(K, np.zeros(5), (640, 480), 2 * np.eye(3), np.zeros(3))
