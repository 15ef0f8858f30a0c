"""The real-frames commands on image files: calibrate, then estimate, as a lab would run them."""

import csv
import subprocess
import sys

import cv2
import numpy as np
import pytest

from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.checkerboard import reference_board_pose, render_board, sample_board_poses
from ilcframe.vision.cli import main
from ilcframe.vision.config import camera_config, marker_config
from ilcframe.vision.render import Renderer
from ilcframe.vision.scene import MarkerLayout, SceneGeometry, link_polygon, rig_scene

CFG = camera_config()
TRUTH = PinholeCamera.from_config(CFG)
LAYOUT = MarkerLayout.from_config(marker_config())
AWAY = (np.deg2rad(170), np.deg2rad(10))  # fingers lying outward
POSES = np.array([[0.0, 0.1, 0.5], [-0.08, 0.06, -2.9], [0.09, 0.16, 2.0], [0.03, 0.12, -1.0]])


def calibrate(images, out, *extra: str) -> int:
    """``calibrate`` on a folder of 9x6 / 25 mm board views; its exit code."""
    return main(
        ["calibrate", "--images", str(images), "--pattern", "9x6", "--square", "0.025", "--out", str(out), *extra]
    )


def estimate(cam, files, out, *extra: str) -> int:
    """``estimate`` on the lab folder's frames with its markers file; its exit code."""
    args = ["--camera", str(cam), "--markers", str(files / "markers.yaml"), "--frames", str(files / "frames")]
    return main(["estimate", *args, "--out", str(out), *extra])


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A folder of 12 checkerboard views (9x6, 25 mm), a reference view (30 mm board on the plate) and frames."""
    root = tmp_path_factory.mktemp("lab")
    rng = np.random.default_rng(0)
    (root / "boards").mkdir()
    for i, (R, t) in enumerate(sample_board_poses(TRUTH, (9, 6), 0.025, 12, rng)):
        cv2.imwrite(str(root / "boards" / f"b{i:02d}.png"), render_board(TRUTH, CFG.render, R, t, (9, 6), 0.025, rng))
    origin = (-0.12, 0.0)
    Rb, tb = reference_board_pose(TRUTH, np.array(origin))
    cv2.imwrite(str(root / "reference.png"), render_board(TRUTH, CFG.render, Rb, tb, (9, 6), 0.03, rng))
    (root / "frames").mkdir()
    r = Renderer(TRUTH, CFG.render, seed=1)
    for i, p in enumerate(POSES):
        cv2.imwrite(str(root / "frames" / f"f{i}.png"), r.render(rig_scene(p, LAYOUT, finger_angles=AWAY), rng))
    base = rig_scene(POSES[0], LAYOUT)
    c = base.marker_centres()[2]
    hidden = SceneGeometry(
        base.object_vertices_obj,
        POSES[0],
        LAYOUT,
        finger_links=[link_polygon(c - np.array([0.05, 0.0]), 0.0, 0.1, 0.02)],
        palm=base.palm,
    )
    cv2.imwrite(str(root / "frames" / "f4_occluded.png"), r.render(hidden, rng))
    cv2.imwrite(str(root / "frames" / "f5_white.png"), np.full((480, 640), 255, np.uint8))
    (root / "frames" / "f6_broken.png").write_bytes(b"not an image")
    (root / "markers.yaml").write_text(
        "radius_m: 0.005\nface_height_m: 0.01\npositions_obj_m: [[0.030, -0.008], [-0.020, 0.022], [0.0, -0.026]]\n"
    )
    return root


def test_calibrate_then_estimate_from_files(files, tmp_path):
    cam = tmp_path / "camera.yaml"
    rc = calibrate(
        files / "boards",
        cam,
        "--reference",
        str(files / "reference.png"),
        "--origin=-0.12,0.0",
        "--reference-square",
        "0.03",
    )
    assert rc == 0 and "plate_pose" in cam.read_text()
    out = tmp_path / "poses.csv"
    rc = estimate(cam, files, out)
    assert rc == 0
    rows = list(csv.DictReader(out.open()))
    assert [r["frame"] for r in rows] == [
        "f0.png",
        "f1.png",
        "f2.png",
        "f3.png",
        "f4_occluded.png",
        "f5_white.png",
        "f6_broken.png",
    ]
    assert list(rows[0]) == ["frame", "x", "y", "theta", "residual", "valid"]
    for row, p in zip(rows[:4], POSES):  # the pose targets (docs/vision.md): 0.5 mm, 0.3 deg
        assert row["valid"] == "1"
        assert np.hypot(float(row["x"]) - p[0], float(row["y"]) - p[1]) < 0.5e-3
        assert abs((float(row["theta"]) - p[2] + np.pi) % (2 * np.pi) - np.pi) < np.deg2rad(0.3)
        assert float(row["residual"]) < 0.5e-3
    for row in rows[4:]:  # occluded, blank, unreadable: invalid, no pose
        assert row["valid"] == "0" and row["x"] == "nan"


def test_estimate_with_the_plate_from_a_reference_view(files, tmp_path):
    cam = tmp_path / "camera.yaml"
    assert calibrate(files / "boards", cam) == 0
    out = tmp_path / "poses.csv"
    # without a plate pose in the camera file or a reference view the command says what to give
    assert estimate(cam, files, out) == 2
    reference = [
        "--reference",
        str(files / "reference.png"),
        "--origin=-0.12,0.0",
        "--pattern",
        "9x6",
        "--square",
        "0.03",
    ]
    assert estimate(cam, files, out, *reference) == 0
    rows = list(csv.DictReader(out.open()))
    assert sum(r["valid"] == "1" for r in rows) == 4


def test_bad_inputs_give_clear_errors(files, tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert calibrate(empty, tmp_path / "c.yaml") == 2
    assert "holds no images" in capsys.readouterr().err
    assert calibrate(files / "frames", tmp_path / "c.yaml") == 2
    assert "f6_broken.png: not a readable image" in capsys.readouterr().err
    plain = tmp_path / "plain"
    plain.mkdir()
    for i in range(6):
        cv2.imwrite(str(plain / f"p{i}.png"), np.full((480, 640), 200, np.uint8))
    assert calibrate(plain, tmp_path / "c.yaml") == 2
    assert "only 0 of 6 views show the 9x6 checkerboard" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["calibrate", "--images", str(empty), "--pattern", "nine", "--square", "0.025", "--out", "x"])


def test_module_entry_point():
    r = subprocess.run([sys.executable, "-m", "ilcframe.vision", "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "calibrate" in r.stdout and "estimate" in r.stdout
