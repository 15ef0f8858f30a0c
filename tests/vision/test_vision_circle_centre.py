"""Perspective bias of projected circle centres and the expected marker size (ilcframe.vision.circle_centre)."""

import dataclasses

import numpy as np

from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.circle_centre import centre_bias, centroid_bias_px, expected_area_px
from ilcframe.vision.config import camera_config
from ilcframe.vision.labset import FOREIGN_SETS

WIDE = PinholeCamera.from_config(FOREIGN_SETS["wide_dark"].camera())  # k1 = -0.28, plate tilted 9 deg
CENTRES = np.array([[0.0, 0.09], [0.2, 0.25], [-0.2, -0.05], [0.15, -0.02]])


def _polygon_centroid_and_area(P):
    x, y = P[:, 0], P[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    c = x * y1 - x1 * y
    a = c.sum() / 2
    return np.array([((x + x1) * c).sum(), ((y + y1) * c).sum()]) / (6 * a), abs(a)


def test_the_conic_centre_is_the_centroid_of_the_projected_disc_without_distortion():
    pinhole = WIDE.with_intrinsics(WIDE.K, np.zeros(5))
    r, h = 0.006, 0.01
    ang = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
    for c in CENTRES:
        uv = pinhole.project_at_height(c + r * np.c_[np.cos(ang), np.sin(ang)], h)
        numeric = _polygon_centroid_and_area(uv)[0] - pinhole.project_at_height(c[None], h)[0]
        conic = centre_bias(pinhole, c[None], r, h)[0] * WIDE.K[0, 0]  # normalized -> px (fx = fy)
        np.testing.assert_allclose(conic, numeric, atol=2e-6)  # px; dense polygon vs closed form
        np.testing.assert_allclose(centroid_bias_px(pinhole, c[None], r, h, n=64)[0], conic, atol=1e-4)  # 64-gon
        assert np.hypot(*conic) > 0.01  # a tilted plate: the bias is real (~0.02 px here)


def test_the_centroid_bias_includes_the_lens_distortion():
    r, h = 0.006, 0.01
    ang = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
    for c in CENTRES:
        uv = WIDE.project_at_height(c + r * np.c_[np.cos(ang), np.sin(ang)], h)
        numeric = _polygon_centroid_and_area(uv)[0] - WIDE.project_at_height(c[None], h)[0]
        np.testing.assert_allclose(centroid_bias_px(WIDE, c[None], r, h)[0], numeric, atol=1e-4)
    # at the edge of this lens the distortion part is as large as the perspective part
    d = centroid_bias_px(WIDE, CENTRES[2:3], r, h)[0] - WIDE.K[0, 0] * centre_bias(WIDE, CENTRES[2:3], r, h)[0]
    assert np.hypot(*d) > 0.02


def test_a_fronto_parallel_circle_has_no_bias():
    cfg = camera_config()
    cfg = dataclasses.replace(cfg, pose=dataclasses.replace(cfg.pose, position_m=[0.0, 0.09, 0.5]))
    cam = PinholeCamera.from_config(cfg)
    cam = cam.with_intrinsics(cam.K, np.zeros(5))
    np.testing.assert_allclose(centre_bias(cam, np.array([[0.0, 0.09]]), 0.005, 0.0), 0.0, atol=1e-12)


def test_expected_area_is_the_area_of_the_projected_disc():
    r, h = 0.005, 0.01
    ang = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
    px = WIDE.project_at_height(CENTRES, h)
    areas = expected_area_px(WIDE, px, r, h)
    for c, a in zip(CENTRES, areas):
        ref = _polygon_centroid_and_area(WIDE.project_at_height(c + r * np.c_[np.cos(ang), np.sin(ang)], h))[1]
        assert abs(a / ref - 1) < 0.01
    assert areas.max() / areas.min() > 1.3  # why one size for the whole image is not enough on this lens
