"""Pose estimation: rigid fit, accuracy over random poses with calibrated intrinsics, full-circle orientation,
occlusion flagging, bad frames."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import least_squares

from ilcframe.errors import ConfigError
from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.config import camera_config, marker_config
from ilcframe.vision.detect import InvalidFrameError
from ilcframe.vision.pose import PoseEstimator, rigid_fit
from ilcframe.vision.render import Renderer
from ilcframe.vision.scene import (
    ASYMMETRIC_HEXAGON,
    MarkerLayout,
    SceneGeometry,
    link_polygon,
    polygons_overlap,
    rig_scene,
    transform_points,
)
from ilcframe.vision.sim_calibration import calibrated_camera

CFG = camera_config()
TRUTH = PinholeCamera.from_config(CFG)
LAYOUT = MarkerLayout.from_config(marker_config())


@pytest.fixture(scope="module")
def rig():
    """Renderer with the true camera; estimator with the camera calibrated from rendered checkerboards."""
    calib = calibrated_camera(CFG)
    return Renderer(TRUTH, CFG.render, seed=CFG.seed), PoseEstimator(calib.camera, LAYOUT, CFG.estimator)


def _angle_error(a, b):
    return (a - b + np.pi) % (2 * np.pi) - np.pi


@settings(max_examples=50, deadline=None)
@given(x=st.floats(-0.2, 0.2), y=st.floats(-0.1, 0.3), th=st.floats(-np.pi, np.pi))
def test_rigid_fit_recovers_an_exact_pose(x, y, th):
    q = transform_points(LAYOUT.positions_obj, np.array([x, y, th]))
    pose, res = rigid_fit(LAYOUT.positions_obj, q[None])
    np.testing.assert_allclose(pose[0, :2], [x, y], atol=1e-12)
    assert abs(_angle_error(pose[0, 2], th)) < 1e-12
    assert res[0] < 1e-12


def test_rigid_fit_is_the_least_squares_optimum():
    # reference: scipy.optimize.least_squares on the same residuals, from a perturbed start; agree to 1e-9
    rng = np.random.default_rng(4)
    for _ in range(5):
        truth = np.array([rng.uniform(-0.1, 0.1), rng.uniform(0, 0.2), rng.uniform(-np.pi, np.pi)])
        q = transform_points(LAYOUT.positions_obj, truth) + rng.normal(0, 1e-3, (3, 2))
        pose, res = rigid_fit(LAYOUT.positions_obj, q[None])
        sol = least_squares(
            lambda p, q=q: (transform_points(LAYOUT.positions_obj, p) - q).ravel(),
            truth + 0.05,
            xtol=1e-15,
            ftol=1e-15,
            gtol=1e-15,
        )
        np.testing.assert_allclose(pose[0, :2], sol.x[:2], atol=1e-9)
        assert abs(_angle_error(pose[0, 2], sol.x[2])) < 1e-9
        assert res[0] == pytest.approx(np.sqrt(np.mean(sol.fun.reshape(3, 2) ** 2) * 2), rel=1e-6)


def _free_fingers(pose, rng):
    obj = transform_points(ASYMMETRIC_HEXAGON, pose)
    for _ in range(200):
        a = tuple(rng.uniform(np.deg2rad(15), np.deg2rad(165), 2))
        if not any(polygons_overlap(obj, f) for f in rig_scene(pose, LAYOUT, finger_angles=a).finger_links):
            return a
    return (-np.pi / 2, -np.pi / 2)


def test_random_poses_match_ground_truth(rig):
    # the pose targets at the default noise: <= 0.5 mm and <= 0.3 deg RMS; here also max <= 1 mm, 0.6 deg, and at
    # least 90 % of the frames valid (fingers at random angles that do not cut into the object; blur from a twist)
    renderer, est = rig
    rng = np.random.default_rng(20)
    err = []
    for _ in range(40):
        pose = np.array([rng.uniform(-0.12, 0.12), rng.uniform(0.05, 0.2), rng.uniform(-np.pi, np.pi)])
        twist = np.r_[rng.normal(0, 0.05, 2), rng.normal(0, 1.0)]
        scene = rig_scene(pose, LAYOUT, finger_angles=_free_fingers(pose, rng), twist=twist)
        e = est.estimate(renderer.render(scene, rng, CFG.exposure_s))
        if e.valid:
            err.append([*(e.pose[:2] - pose[:2]), _angle_error(e.pose[2], pose[2])])
    err = np.array(err)
    assert len(err) >= 36
    pos = 1e3 * np.hypot(err[:, 0], err[:, 1])
    ang = np.rad2deg(np.abs(err[:, 2]))
    assert np.sqrt(np.mean(pos**2)) <= 0.5 and pos.max() <= 1.0
    assert np.sqrt(np.mean(ang**2)) <= 0.3 and ang.max() <= 0.6


def test_orientation_is_unambiguous_over_the_full_circle(rig):
    # every theta in 10 deg steps over [-180, 180], including both ends: valid, within 0.3 deg, and the markers
    # assigned to the right blobs (each within 1 px of its true image position)
    renderer, est = rig
    rng = np.random.default_rng(2)
    for th in np.deg2rad(np.arange(-180, 181, 10)):
        scene = rig_scene(np.array([0.01, 0.12, th]), LAYOUT, finger_angles=(np.deg2rad(170), np.deg2rad(10)))
        e = est.estimate(renderer.render(scene, rng))
        assert e.valid, f"theta {np.rad2deg(th)} deg: {e.reason}"
        assert abs(np.rad2deg(_angle_error(e.pose[2], th))) < 0.3
        assert -np.pi < e.pose[2] <= np.pi
        np.testing.assert_allclose(e.markers_px, renderer.marker_pixels(scene), atol=1.0)


@pytest.mark.parametrize("marker", [0, 1, 2])
@pytest.mark.parametrize("cover", ["full", "partial", "edge"])
def test_occluded_markers_make_the_frame_invalid(rig, marker, cover):
    # a finger link over a marker (fully, over a third of it, or just grazing its edge): never a valid pose
    renderer, est = rig
    pose = np.array([0.0, 0.11, 0.4])
    base = rig_scene(pose, LAYOUT, finger_angles=(np.deg2rad(170), np.deg2rad(10)))
    c = base.marker_centres()[marker]
    r = LAYOUT.radius
    offset = {"full": 0.0, "partial": 0.01 + r / 3, "edge": 0.01 + r * 0.95}[cover]  # link half-width 0.01
    link = link_polygon(c + np.array([-0.06, offset]), 0.0, length=0.12, width=0.02)
    scene = SceneGeometry(base.object_vertices_obj, pose, LAYOUT, finger_links=[link], palm=base.palm)
    e = est.estimate(renderer.render(scene, np.random.default_rng(0)))
    assert not e.valid
    assert np.all(np.isnan(e.pose))
    assert "marker" in e.reason


def test_a_finger_near_but_clear_of_a_marker_leaves_the_frame_valid(rig):
    # the converse of the occlusion test: 4 marker radii away, the frame is valid and accurate
    renderer, est = rig
    pose = np.array([0.0, 0.11, 0.4])
    base = rig_scene(pose, LAYOUT, finger_angles=(np.deg2rad(170), np.deg2rad(10)))
    c = base.marker_centres()[0]
    link = link_polygon(c + np.array([-0.06, 0.01 + 4 * LAYOUT.radius]), 0.0, length=0.12, width=0.02)
    scene = SceneGeometry(base.object_vertices_obj, pose, LAYOUT, finger_links=[link], palm=base.palm)
    e = est.estimate(renderer.render(scene, np.random.default_rng(0)))
    assert e.valid, e.reason
    assert np.hypot(*(e.pose[:2] - pose[:2])) < 0.5e-3


def test_tracking_window_agrees_with_the_full_search(rig):
    renderer, est = rig
    scene = rig_scene(np.array([-0.03, 0.09, -2.0]), LAYOUT)
    img = renderer.render(scene, np.random.default_rng(3))
    full = est.estimate(img)
    tracked = est.estimate(img, hint=full.pose + np.array([0.002, -0.002, 0.03]))
    assert full.valid and tracked.valid and tracked.used_roi and not full.used_roi
    np.testing.assert_allclose(tracked.pose, full.pose, atol=2e-5)
    # a wrong hint falls back to the full search
    far = est.estimate(img, hint=np.array([0.1, 0.2, 1.0]))
    assert far.valid and not far.used_roi
    np.testing.assert_allclose(far.pose, full.pose, atol=1e-9)


@pytest.mark.parametrize(
    ("image", "match"),
    [
        (np.zeros((0, 0), np.uint8), "empty"),
        (np.zeros((480, 640)), "uint8"),
        (np.zeros((480, 640), np.uint16), "uint8"),
        (np.zeros((480, 640, 2), np.uint8), "shape"),
        (np.zeros((240, 320), np.uint8), "calibrated for 640x480"),
        ([[0, 1], [2, 3]], "numpy array"),
    ],
)
def test_unusable_frames_raise_clear_errors(rig, image, match):
    with pytest.raises(InvalidFrameError, match=match):
        rig[1].estimate(image)


@pytest.mark.parametrize("kind", ["white", "black", "grey", "noise", "no_object"])
def test_frames_without_markers_are_invalid_not_wrong(rig, kind):
    renderer, est = rig
    rng = np.random.default_rng(0)
    img = {
        "white": np.full((480, 640), 255, np.uint8),
        "black": np.zeros((480, 640), np.uint8),
        "grey": np.full((480, 640), 128, np.uint8),
        "noise": rng.integers(0, 256, (480, 640)).astype(np.uint8),
        "no_object": renderer.render(rig_scene(np.array([0.0, 2.0, 0.0]), LAYOUT), rng),  # far out of view
    }[kind]
    e = est.estimate(img)
    assert not e.valid and np.all(np.isnan(e.pose))
    assert e.reason


def test_colour_frames_are_converted(rig):
    renderer, est = rig
    scene = rig_scene(np.array([0.0, 0.1, 1.0]), LAYOUT)
    gray = renderer.render(scene, np.random.default_rng(0))
    bgr = np.repeat(gray[:, :, None], 3, axis=2)
    np.testing.assert_allclose(est.estimate(bgr).pose, est.estimate(gray).pose, atol=1e-12)


def test_a_symmetric_layout_is_rejected():
    # an equilateral triangle maps onto itself under 120 deg turns: the orientation would be ambiguous
    tri = 0.03 * np.c_[np.cos([0, 2 * np.pi / 3, 4 * np.pi / 3]), np.sin([0, 2 * np.pi / 3, 4 * np.pi / 3])]
    with pytest.raises(ConfigError, match="ambiguous"):
        MarkerLayout(tri, 0.005)
    assert LAYOUT.identity_margin() > 0.01  # the default layout: 13 mm
