"""Cameras unlike the default one, bright and dark markers, through the commands a user types.

Each set (``ilcframe.vision.labset.FOREIGN_SETS``, reduced here to 12 boards and 24 frames) is rendered to image
files in a temp dir, calibrated with ``calibrate`` (boards + reference view(s) of a board on the plate), then
``estimate`` with the default ``polarity: auto`` (the markers file has no polarity key) and compared with the
rendering's ground truth *in the plate frame* (no re-alignment). Tolerances: docs/vision.md's targets, at least 95 % of
the frames valid, <= 0.3 mm and <= 0.1 deg RMS (measured on the full sets: 0.02-0.05 mm, 0.015-0.025 deg).
"""

import csv
import dataclasses

import cv2
import numpy as np
import pytest

from ilcframe.recording.reader import read_trial
from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.cli import main
from ilcframe.vision.config import EstimatorConfig
from ilcframe.vision.labset import FINGERS_AWAY, FOREIGN_SETS, random_poses, score, write_boards, write_frames
from ilcframe.vision.pose import PoseEstimator
from ilcframe.vision.render import Renderer
from ilcframe.vision.scene import MarkerLayout, rig_scene

CAMERAS = ("hd", "wide")  # 1280x960 f=1150 k1=-0.11 tilt 4 deg (jpg frames); 800x600 f=600 k1=-0.28 tilt 9 deg


def _set(camera: str, appearance: str):
    return dataclasses.replace(FOREIGN_SETS[f"{camera}_{appearance}"], n_boards=12, n_frames=24)


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """Per camera: a calibrated camera file (through the CLI) and a frames folder per marker appearance."""
    out = {}
    for cam in CAMERAS:
        root = tmp_path_factory.mktemp(cam)
        s = _set(cam, "bright")
        write_boards(s, root)
        refs = [str(root / f"reference_{k}.png") for k in range(len(s.reference_origins))]
        origins = [f"--origin={x},{y}" for x, y in s.reference_origins]
        args = ["--images", str(root / "boards"), "--pattern", "9x6", "--square", "0.02"]
        args += ["--out", str(root / "camera.yaml"), "--reference", *refs, *origins, "--reference-square", "0.03"]
        assert main(["calibrate", *args]) == 0
        for appearance in ("bright", "dark"):
            write_frames(_set(cam, appearance), root / appearance)
        out[cam] = root
    return out


def _estimate(root, appearance, out, *extra):
    d = root / appearance
    args = ["--camera", str(root / "camera.yaml"), "--markers", str(d / "markers.yaml"), "--frames", str(d / "frames")]
    return main(["estimate", *args, "--out", str(out), *extra])


@pytest.mark.parametrize("appearance", ["bright", "dark"])
@pytest.mark.parametrize("camera", CAMERAS)
def test_foreign_cameras_meet_the_accuracy_targets_with_polarity_auto(lab, camera, appearance, tmp_path):
    root = lab[camera]
    assert "polarity" not in (root / appearance / "markers.yaml").read_text()  # the default: auto
    out = tmp_path / "poses.csv"
    assert _estimate(root, appearance, out) == 0
    sc = score(out, root / appearance / "truth.csv")
    assert sc["frames"] == 24
    assert sc["valid_fraction"] >= 0.95, sc
    assert sc["position_rms_mm"] <= 0.3, sc
    assert sc["orientation_rms_deg"] <= 0.1, sc
    assert sc["position_max_mm"] <= 0.6, sc


def test_plate_check_shows_every_reference_view(lab):
    for cam in CAMERAS:
        img = cv2.imread(str(lab[cam] / "plate_check.png"))
        n_views = len(FOREIGN_SETS[f"{cam}_bright"].reference_origins)
        assert img is not None and img.shape[1] >= 1000
        # the x axis is drawn in red, the y axis in green (BGR), the corners in cyan
        for bgr in ((40, 40, 230), (40, 200, 40), (230, 200, 0)):
            assert np.count_nonzero(np.all(np.abs(img.astype(int) - bgr) < 12, axis=2)) > 20 * n_views
    text = (lab["wide"] / "camera.yaml").read_text()
    assert "plate_tilt_sigma_deg" in text and "plate_x_axis: right" in text


def test_a_fixed_polarity_finds_only_its_own_markers(lab, tmp_path):
    root = lab["hd"]
    frames = tmp_path / "frames"
    frames.mkdir()
    for p in sorted((root / "bright" / "frames").iterdir())[:8]:
        (frames / p.name).write_bytes(p.read_bytes())
    layout = (root / "bright" / "markers.yaml").read_text()
    (tmp_path / "dark.yaml").write_text(layout + "polarity: dark\n")
    (tmp_path / "bright.yaml").write_text(layout + "polarity: bright\n")
    out = tmp_path / "p.csv"
    for markers, n_valid in (("dark.yaml", 0), ("bright.yaml", 8)):
        args = ["--camera", str(root / "camera.yaml"), "--markers", str(tmp_path / markers)]
        assert main(["estimate", *args, "--frames", str(frames), "--out", str(out)]) == 0
        assert sum(r["valid"] == "1" for r in csv.DictReader(out.open())) == n_valid
    (tmp_path / "bad.yaml").write_text(layout + "polarity: white\n")
    args = ["--camera", str(root / "camera.yaml"), "--markers", str(tmp_path / "bad.yaml")]
    assert main(["estimate", *args, "--frames", str(frames), "--out", str(out)]) == 2


def test_check_draws_frames_and_the_residual_histogram(lab, tmp_path, capsys):
    root = lab["wide"]
    frames = tmp_path / "frames"
    frames.mkdir()
    for p in sorted((root / "dark" / "frames").iterdir())[:7]:
        (frames / p.name).write_bytes(p.read_bytes())
    cv2.imwrite(str(frames / "zz_white.png"), np.full((600, 800), 255, np.uint8))  # invalid: no markers
    out = tmp_path / "check.png"
    args = ["--camera", str(root / "camera.yaml"), "--markers", str(root / "dark" / "markers.yaml")]
    assert main(["check", *args, "--frames", str(frames), "--out", str(out), "--cells", "6"]) == 0
    assert "7 of 8 frames valid" in capsys.readouterr().out
    sheet = cv2.imread(str(out))
    cell_h = 450  # 600 px wide cells of the 4:3 frames (zoomed on the markers or whole)
    assert sheet.shape[1] == 3 * 600 and sheet.shape[0] == 2 * cell_h + round(3 * 600 * 0.28)
    red = np.all(np.abs(sheet.astype(int) - (40, 40, 230)) < 12, axis=2)
    # cells in name order: five valid frames, then the white one (row 2, column 3) framed in red
    assert red[cell_h + 5 : 2 * cell_h - 5, 2 * 600 + 1].mean() > 0.95
    assert red[5 : cell_h - 5, 1].mean() < 0.5  # a valid frame has no red frame


def test_estimate_writes_an_mcap_trial_log(lab, tmp_path):
    root = lab["hd"]
    out, mcap = tmp_path / "poses.csv", tmp_path / "real.mcap"
    assert _estimate(root, "dark", out, "--mcap", str(mcap), "--frame-rate", "10") == 0
    rec = read_trial(mcap)
    rows = list(csv.DictReader(out.open()))
    assert rec.signals["pose"].shape == (24, 3) and len(rec.frames) == 24
    np.testing.assert_allclose(rec.t, np.arange(24) / 10.0)
    np.testing.assert_array_equal(rec.signals["valid"], [float(r["valid"]) for r in rows])
    ok = rec.signals["valid"] > 0
    np.testing.assert_allclose(rec.signals["pose"][ok, 0], [float(r["x"]) for r in rows if r["valid"] == "1"])
    assert rec.frames[0].format == "jpeg"  # the hd set's frames are JPEG files, logged as they are
    img = cv2.imdecode(np.frombuffer(rec.frames[0].data, np.uint8), cv2.IMREAD_GRAYSCALE)
    assert img.shape == (960, 1280)


@pytest.mark.parametrize("name", ["hd_bright", "wide_dark"])
def test_detection_holds_under_strong_blur_uneven_light_and_noise(name):
    # the true camera (no calibration error): what is left is the detector's. 2 px blur, 60 % vignetting, a 25-30 %
    # lighting gradient, 5 DN read noise; measured 40/40 frames valid, 0.02-0.04 mm RMS
    s = dataclasses.replace(
        FOREIGN_SETS[name], blur_sigma_px=2.0, vignetting=0.6, gradient=(0.3, -0.25), read_noise_dn=5.0
    )
    cfg = s.camera()
    truth = PinholeCamera.from_config(cfg)
    layout = MarkerLayout.from_config(s.markers())
    renderer = Renderer(truth, cfg.render, seed=1)
    est = PoseEstimator(truth, layout, EstimatorConfig(perspective_correction=True))
    rng = np.random.default_rng(5)
    err = []
    for p in random_poses(12, rng):
        e = est.estimate(renderer.render(rig_scene(p, layout, finger_angles=FINGERS_AWAY), rng))
        assert e.valid, e.reason
        err.append(np.hypot(*(e.pose[:2] - p[:2])))
    assert np.sqrt(np.mean(np.square(err))) < 0.1e-3
