"""The plate frame named in the reference view (ilcframe.vision.plate_frame): any allowed naming of one view gives
the same physical frame up to the stated change of coordinates; several views pin the plate better."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from ilcframe.vision.calibration import CalibrationError, plate_pose_from_view, plate_pose_from_views
from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.checkerboard import reference_board_pose, render_board
from ilcframe.vision.cli import main
from ilcframe.vision.config import camera_config
from ilcframe.vision.plate_frame import PlateFrameError, PlateFrameSpec

CFG = camera_config()
TRUTH = PinholeCamera.from_config(CFG)
SQ = 0.03
MARKERS = Path(__file__).resolve().parents[2] / "conf" / "markers" / "default.yaml"
ORIGIN = (-0.12, 0.0)  # the board's bottom-left inner corner; its top-right one is at (0.12, 0.15)


@pytest.fixture(scope="module")
def reference():
    Rb, tb = reference_board_pose(TRUTH, np.array(ORIGIN))
    return render_board(TRUTH, CFG.render, Rb, tb, (9, 6), SQ, np.random.default_rng(3))


# (corner, x, y, origin, map from default plate coordinates (x, y) to the named frame's)
NAMINGS = [
    ("top-right", "left", "down", (0.0, 0.0), lambda x, y: (0.12 - x, 0.15 - y)),
    ("bottom-right", "up", "left", (0.5, 0.2), lambda x, y: (0.5 + y, 0.2 + 0.12 - x)),
    ("top-left", "down", "right", (0.0, 0.0), lambda x, y: (0.15 - y, x + 0.12)),
    ("top-left", "right", "up", (-0.12, 0.15), lambda x, y: (x, y)),  # the same frame, another anchor corner
]


@pytest.mark.parametrize(("corner", "x_axis", "y_axis", "origin", "to_named"), NAMINGS)
def test_every_naming_of_the_frame_is_the_stated_change_of_coordinates(
    reference, corner, x_axis, y_axis, origin, to_named
):
    R0, t0, _ = plate_pose_from_view(reference, TRUTH.K, TRUTH.dist, (9, 6), SQ, ORIGIN)
    R1, t1, err = plate_pose_from_view(reference, TRUTH.K, TRUTH.dist, (9, 6), SQ, origin, corner, x_axis, y_axis)
    assert err < 0.3
    default, named = TRUTH.with_pose(R0, t0), TRUTH.with_pose(R1, t1)
    g = np.stack(np.meshgrid(np.linspace(-0.15, 0.15, 5), np.linspace(-0.05, 0.25, 5)), -1).reshape(-1, 2)
    for h in (0.0, 0.01):
        mapped = np.array([to_named(x, y) for x, y in g])
        np.testing.assert_allclose(named.project_at_height(mapped, h), default.project_at_height(g, h), atol=1e-3)


def test_a_frame_whose_z_points_into_the_plate_is_refused(reference, tmp_path, capsys):
    with pytest.raises(PlateFrameError, match="into the plate"):
        PlateFrameSpec((0.0, 0.0), "bottom-left", "right", "down")
    with pytest.raises(PlateFrameError, match="parallel"):
        PlateFrameSpec((0.0, 0.0), "bottom-left", "right", "left")
    cv2.imwrite(str(tmp_path / "ref.png"), reference)
    (tmp_path / "cam.yaml").write_text(
        "resolution: [640, 480]\nintrinsics: {fx: 700.0, fy: 700.0, cx: 321.3, cy: 238.6, "
        "distortion: [-0.12, 0.05, 0.0008, -0.0005, 0.0]}\n"
    )
    args = ["--camera", str(tmp_path / "cam.yaml"), "--markers", str(MARKERS), "--frames", str(tmp_path)]
    ref = ["--reference", str(tmp_path / "ref.png"), "--origin=-0.12,0", "--pattern", "9x6", "--square", "0.03"]
    assert main(["estimate", *args, "--out", str(tmp_path / "p.csv"), *ref, "--plate-y", "down"]) == 2
    assert "into the plate" in capsys.readouterr().err
    two = [*ref[:2], str(tmp_path / "ref.png"), "--origin=0,0", "--origin=0,0", "--origin=0,0", *ref[3:]]
    assert main(["estimate", *args, "--out", str(tmp_path / "p.csv"), *two]) == 2
    assert "2 reference views but 3 --origin values" in capsys.readouterr().err


def test_two_placements_of_the_board_pin_the_plate_better_than_one():
    rng = np.random.default_rng(4)
    origins = [(-0.12, 0.0), (-0.13, 0.06)]
    views = []
    for o in origins:
        Rb, tb = reference_board_pose(TRUTH, np.array(o))
        views.append(render_board(TRUTH, CFG.render, Rb, tb, (9, 6), SQ, rng))
    one = plate_pose_from_views(views[:1], TRUTH.K, TRUTH.dist, (9, 6), SQ, [PlateFrameSpec(origins[0])])
    both = plate_pose_from_views(views, TRUTH.K, TRUTH.dist, (9, 6), SQ, [PlateFrameSpec(o) for o in origins])
    assert len(both.per_view_rms_px) == 2 and max(both.per_view_rms_px) < 0.3
    assert both.tilt_sigma_deg < one.tilt_sigma_deg and both.corner_sigma_mm < one.corner_sigma_mm
    assert 0 < both.tilt_sigma_deg < 0.5
    # a wrong origin for the second placement contradicts the first: the joint fit says so in its residual
    bad = plate_pose_from_views(views, TRUTH.K, TRUTH.dist, (9, 6), SQ, [PlateFrameSpec(origins[0])] * 2)
    assert bad.rms_px > 10 * both.rms_px
    with pytest.raises(CalibrationError, match="not found"):
        plate_pose_from_views([np.full((480, 640), 128, np.uint8)], TRUTH.K, TRUTH.dist, (9, 6), SQ, [PlateFrameSpec()])


def test_a_board_lying_upside_down_gives_the_named_frame_not_the_boards():
    # the board's own frame (corner (0, 0), its printing) is turned 180 deg against the plate's; the
    # frame named in the image (bottom-left corner at (-0.12, 0), x right, y up) is the plate's all the same
    turn = np.diag([-1.0, -1.0, 1.0])  # 180 deg about the plate normal
    o = np.array([0.12, 0.15, 0.0])  # the board's corner (0, 0), now at the top right
    img = render_board(TRUTH, CFG.render, TRUTH.R @ turn, TRUTH.R @ o + TRUTH.t, (9, 6), SQ, np.random.default_rng(6))
    R, t, err = plate_pose_from_view(img, TRUTH.K, TRUTH.dist, (9, 6), SQ, ORIGIN)
    assert err < 0.3
    np.testing.assert_allclose(R.T @ TRUTH.R, np.eye(3), atol=0.02)
    g = np.stack(np.meshgrid(np.linspace(-0.15, 0.15, 5), np.linspace(-0.05, 0.25, 5)), -1).reshape(-1, 2)
    e = TRUTH.with_pose(R, t).backproject_to_plane(TRUTH.project_at_height(g, 0.01), 0.01) - g
    assert np.sqrt(np.mean(np.sum(e**2, axis=1))) < 0.4e-3
