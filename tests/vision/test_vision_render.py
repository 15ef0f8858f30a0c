"""Rendering: sub-pixel marker placement, motion blur, occlusion, photometry, seeded determinism."""

import dataclasses

import numpy as np
import pytest

from ilcframe.errors import GeometryError
from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.config import camera_config, marker_config
from ilcframe.vision.raster import gain_map
from ilcframe.vision.render import Renderer
from ilcframe.vision.scene import MarkerLayout, SceneGeometry, link_polygon, rig_scene

CFG = camera_config()
CAM = PinholeCamera.from_config(CFG)
LAYOUT = MarkerLayout.from_config(marker_config())
CLEAN = dataclasses.replace(CFG.render, read_noise_dn=0.0, shot_noise_gain=0.0, vignetting=0.0, gradient=[0.0, 0.0])
AWAY = (np.deg2rad(170), np.deg2rad(10))  # fingers lying outward, clear of the object


def _centroid(img, centre, r_px, face):
    """Intensity-weighted centroid of the dark disc around ``centre`` (within r + 2 px)."""
    yy, xx = np.mgrid[: img.shape[0], : img.shape[1]]
    m = np.hypot(xx - centre[0], yy - centre[1]) <= r_px + 2
    w = np.where(m, np.clip(face - img.astype(float), 0, None), 0.0)
    return np.array([(w * xx).sum(), (w * yy).sum()]) / w.sum(), w.sum() / (face - 255 * CFG.render.marker_level)


def test_markers_land_at_their_projected_centres_to_subpixel_accuracy():
    # reference: marker centres projected with cv2.projectPoints; the area-sampled disc (4x supersampling) must
    # have its centroid there within 0.03 px RMS / 0.08 px max, and its area within 3 % of the shoelace area of
    # the circle's outline projected at 512 points (the fill rounds vertices to 1/4 px: ±1/8 px × 40 px perimeter)
    r = Renderer(CAM, CLEAN, seed=0)
    rng = np.random.default_rng(1)
    face = round(255 * CLEAN.object_level)
    r_px = LAYOUT.radius * CAM.pixels_per_metre(LAYOUT.face_height)
    errs, areas = [], []
    for _ in range(12):
        pose = np.array([rng.uniform(-0.1, 0.1), rng.uniform(0.04, 0.18), rng.uniform(-np.pi, np.pi)])
        scene = rig_scene(pose, LAYOUT, finger_angles=AWAY)
        img = r.render(scene, rng)
        for gt, centre in zip(r.marker_pixels(scene), scene.marker_centres()):
            c, area = _centroid(img, gt, r_px, face)
            errs.append(c - gt)
            a = np.linspace(0, 2 * np.pi, 512, endpoint=False)
            ring = CAM.project_at_height(centre + LAYOUT.radius * np.c_[np.cos(a), np.sin(a)], LAYOUT.face_height)
            x, y = ring[:, 0], ring[:, 1]
            areas.append((area, 0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1)))))
    errs = np.array(errs)
    assert np.sqrt(np.mean(np.sum(errs**2, axis=1))) < 0.03
    assert np.abs(errs).max() < 0.08
    areas = np.array(areas)
    np.testing.assert_allclose(areas[:, 0], areas[:, 1], rtol=0.03)


def test_motion_blur_centres_on_mid_exposure_and_spreads_by_the_travel():
    # n equally spaced sub-exposures over a travel of L px add L² (1 − 1/n²) / 12 to the variance along the
    # motion (a discrete uniform distribution); the centroid stays at the mid-exposure position.
    # Tolerances: 0.05 px; 10 % of the added variance (the disc's own second moment varies by ~0.3 px² with its
    # sub-pixel position, so the travel is made long: ~10 px, ~9 px²).
    r = Renderer(CAM, CLEAN, seed=0)
    v = 2.0  # m/s along x
    T = 0.004
    scene = rig_scene(np.array([0.0, 0.1, 0.3]), LAYOUT, finger_angles=AWAY, twist=np.array([v, 0.0, 0.0]))
    n = r.blur_samples(scene, T)
    assert n == CLEAN.motion_blur_max_samples
    rng = np.random.default_rng(0)
    still, blurred = r.render(scene, rng, 0.0), r.render(scene, rng, T)
    face = round(255 * CLEAN.object_level)
    gt = r.marker_pixels(scene)[0]
    r_px = LAYOUT.radius * CAM.pixels_per_metre(LAYOUT.face_height)
    c0, _ = _centroid(still, gt, r_px + 10, face)
    c1, _ = _centroid(blurred, gt, r_px + 10, face)
    np.testing.assert_allclose(c1, c0, atol=0.05)

    def var_x(img):
        yy, xx = np.mgrid[: img.shape[0], : img.shape[1]]
        m = np.hypot(xx - gt[0], yy - gt[1]) <= r_px + 12
        w = np.where(m, np.clip(face - img.astype(float), 0, None), 0.0)
        return (w * (xx - gt[0]) ** 2).sum() / w.sum()

    travel_px = v * T * CAM.pixels_per_metre(LAYOUT.face_height)
    added = travel_px**2 / 12 * (1 - 1 / n**2)  # n equally spaced sub-exposures, not a continuous box
    assert var_x(blurred) - var_x(still) == pytest.approx(added, rel=0.10)


def test_a_finger_link_over_a_marker_hides_it():
    r = Renderer(CAM, CLEAN, seed=0)
    pose = np.array([0.0, 0.1, 0.0])
    scene = rig_scene(pose, LAYOUT, finger_angles=AWAY)
    marker = scene.marker_centres()[1]
    occluder = link_polygon(marker - np.array([0.05, 0.0]), 0.0, length=0.1, width=0.02)
    hidden = SceneGeometry(scene.object_vertices_obj, pose, LAYOUT, finger_links=[occluder], palm=scene.palm)
    img = r.render(hidden, np.random.default_rng(0))
    u, v = np.round(CAM.project_at_height(marker[None], CLEAN.finger_height_m)[0]).astype(int)
    assert img[v, u] == pytest.approx(255 * CLEAN.finger_level, abs=2)  # the finger, not the dark marker


def test_vignetting_and_lighting_gradient_follow_the_gain_map():
    cfg = dataclasses.replace(CFG.render, read_noise_dn=0.0, shot_noise_gain=0.0, blur_sigma_px=0.0)
    r = Renderer(CAM, cfg, seed=0)
    img = r.render(rig_scene(np.array([0.0, 0.1, 0.0]), LAYOUT, finger_angles=AWAY), np.random.default_rng(0))
    g = gain_map(640, 480, cfg.vignetting, cfg.gradient)
    plate = 255 * cfg.plate_level
    for v, u in ((5, 5), (5, 634), (474, 5), (474, 634), (40, 320)):  # plate pixels at the corners and the top
        assert img[v, u] == pytest.approx(plate * g[v, u], abs=0.6)  # rounding to integers
    assert g[0, 0] == pytest.approx((1 - cfg.gradient[0] - cfg.gradient[1]) * (1 - cfg.vignetting), rel=1e-6)


def test_sensor_noise_has_the_configured_variance():
    # var = read² + k · signal on a flat patch of plate, estimated over 10⁴ pixels: 5 % on the std
    r = Renderer(CAM, dataclasses.replace(CFG.render, vignetting=0.0, gradient=[0.0, 0.0]), seed=3)
    img = r.render(rig_scene(np.array([0.0, 0.1, 0.0]), LAYOUT, finger_angles=AWAY), np.random.default_rng(0))
    patch = img[10:110, 10:110].astype(float)
    signal = 255 * CFG.render.plate_level
    expected = np.sqrt(CFG.render.read_noise_dn**2 + CFG.render.shot_noise_gain * signal + 1 / 12)  # + rounding
    assert patch.std() == pytest.approx(expected, rel=0.05)
    assert patch.mean() == pytest.approx(signal, abs=0.3)


@pytest.mark.parametrize("full_frame_noise", [False, True])
def test_rendering_is_deterministic_for_a_seed(full_frame_noise):
    cfg = dataclasses.replace(CFG.render, full_frame_noise=full_frame_noise)
    scene = rig_scene(np.array([0.02, 0.09, 0.7]), LAYOUT, twist=np.array([0.1, 0.0, 2.0]))

    def frames(seed):
        r = Renderer(CAM, cfg, seed=5)
        rng = np.random.default_rng(seed)
        return [r.render(scene, rng, CFG.exposure_s) for _ in range(3)]

    a, b, c = frames(11), frames(11), frames(12)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[0], c[0])
    assert not np.array_equal(a[0], a[1])  # fresh noise every frame
    changed = a[0] != a[1]
    if full_frame_noise:
        assert changed[:50, :50].any()  # the plate far from the object is re-exposed too
    else:
        assert not changed[:50, :50].any()  # only what moves is redrawn


def test_scene_geometry_rejects_malformed_arrays():
    with pytest.raises(GeometryError, match="object_vertices_obj"):
        SceneGeometry(np.zeros((2, 2)), np.zeros(3), LAYOUT)
    with pytest.raises(GeometryError, match="object_pose"):
        SceneGeometry(np.eye(3)[:, :2] + 1, np.zeros(2), LAYOUT)
    with pytest.raises(GeometryError, match=r"finger_links\[0\]"):
        SceneGeometry(np.eye(3)[:, :2] + 1, np.zeros(3), LAYOUT, finger_links=[np.full((4, 2), np.nan)])
