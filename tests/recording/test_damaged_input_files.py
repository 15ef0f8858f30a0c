"""Damaged input files: plan files (JSON + npz), camera files, marker files and image folders give one named
IlcError saying what is damaged, never a traceback."""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path

import numpy as np
import pytest

from ilcframe.errors import ConfigError, DamagedFileError, MissingFileError, PlanMismatchError
from ilcframe.vision.calibration import CalibrationError, load_camera_file
from ilcframe.vision.config import marker_config
from ilcframe.wholearm.planning.plan_file import Plan, PlanBundle, load_plan, save_plan

N = 6


def small_plan() -> PlanBundle:
    t = np.arange(N) * 0.01
    z = np.zeros(N)
    plan = Plan(t=t, velocity_finger=np.zeros(N, np.int8), theta_v=z, thetadot_v=z, tau_trial1=z, tau_trial2=z + 0.1,
                tau_range=np.zeros((N, 2)), manipulation_mode=np.zeros(N, np.int8), object_pose=np.zeros((N, 3)),
                switch_times=np.zeros(0))
    return PlanBundle(plan, {"rig_hash": "r" * 64, "object_hash": "o" * 64}, {"theta": np.zeros((N, 2))})


@pytest.fixture
def plan_files(tmp_path) -> tuple[Path, Path]:
    return save_plan(small_plan(), tmp_path / "plan")


def test_a_good_plan_loads(plan_files) -> None:
    np.testing.assert_array_equal(load_plan(plan_files[0]).plan.tau_trial2, np.full(N, 0.1))


@pytest.mark.parametrize(("edit", "error", "match"), [
    (lambda text: text[: len(text) // 2], DamagedFileError, "not readable JSON"),
    (lambda text: "[1, 2]", DamagedFileError, "a JSON list"),
    (lambda text: json.dumps({**json.loads(text), "npz_sha256": 5}), DamagedFileError, "'npz_sha256'"),
    (lambda text: json.dumps({k: v for k, v in json.loads(text).items() if k != "rig_hash"}), DamagedFileError,
     "'rig_hash'"),
    (lambda text: json.dumps({**json.loads(text), "format": "x"}), PlanMismatchError, "not an ilcframe plan"),
])
def test_damaged_plan_json(plan_files, edit, error, match) -> None:
    jpath = plan_files[0]
    jpath.write_text(edit(jpath.read_text()))
    with pytest.raises(error, match=match):
        load_plan(jpath)


def _rewrite_npz(plan_files, arrays: dict[str, np.ndarray] | bytes) -> None:
    jpath, npath = plan_files
    if isinstance(arrays, bytes):
        blob = arrays
    else:
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        blob = buf.getvalue()
    npath.write_bytes(blob)
    info = json.loads(jpath.read_text())
    jpath.write_text(json.dumps({**info, "npz_sha256": hashlib.sha256(blob).hexdigest()}))


def test_damaged_plan_npz(plan_files) -> None:
    jpath, npath = plan_files
    data = bytearray(npath.read_bytes())
    data[len(data) // 2] ^= 0xFF
    npath.write_bytes(bytes(data))
    with pytest.raises(PlanMismatchError, match="SHA-256 differs"):
        load_plan(jpath)
    good = dict(np.load(io.BytesIO(save_plan(small_plan(), jpath.parent / "again")[1].read_bytes())))
    _rewrite_npz(plan_files, bytes(data[: len(data) // 3]))  # truncated, digest matching: unreadable archive
    with pytest.raises(DamagedFileError, match="not a readable array archive"):
        load_plan(jpath)
    _rewrite_npz(plan_files, {k: v for k, v in good.items() if k != "plan.theta_v"})
    with pytest.raises(DamagedFileError, match=r"theta_v"):
        load_plan(jpath)
    _rewrite_npz(plan_files, {**good, "plan.theta_v": np.zeros(N - 1)})
    with pytest.raises(DamagedFileError, match="theta_v has shape"):
        load_plan(jpath)
    _rewrite_npz(plan_files, {**good, "plan.theta_v": np.array(["a"] * N)})
    with pytest.raises(DamagedFileError, match="not numeric"):
        load_plan(jpath)
    npath.unlink()
    with pytest.raises(MissingFileError, match="missing"):
        load_plan(jpath)


def test_missing_plan_file_is_an_ilc_error(tmp_path) -> None:
    with pytest.raises(MissingFileError, match=r"does not exist; make one with `python -m ilcframe\.plan"):
        load_plan(tmp_path / "nope")


GOOD_CAMERA = """resolution: [640, 480]
intrinsics: {fx: 600.0, fy: 600.0, cx: 320.0, cy: 240.0, distortion: [0.0, 0.0, 0.0, 0.0, 0.0]}
plate_pose: {rvec: [3.14159, 0.0, 0.0], tvec_m: [0.0, 0.1, 0.5]}
"""


@pytest.mark.parametrize("text", [
    GOOD_CAMERA[: len(GOOD_CAMERA) // 2],
    "[1, 2]\n",
    GOOD_CAMERA.replace("cy: 240.0", "cy: abc"),
    GOOD_CAMERA.replace("cy: 240.0", "cy: .nan"),
    GOOD_CAMERA.replace("[0.0, 0.0, 0.0, 0.0, 0.0]", "[0.0, 0.0]"),
    GOOD_CAMERA.replace("tvec_m: [0.0, 0.1, 0.5]", "tvec_m: [0.0, 0.1]"),
    GOOD_CAMERA.replace("rvec: [3.14159, 0.0, 0.0]", "rvec: {a: 1}"),
    GOOD_CAMERA.replace("resolution: [640, 480]", "resolution: [640]"),
    "\x00\xff\xfe garbage",
])
def test_damaged_camera_file(tmp_path, text) -> None:
    load_camera_file_path = tmp_path / "camera.yaml"
    load_camera_file_path.write_text(GOOD_CAMERA)
    load_camera_file(load_camera_file_path)  # the good one loads
    load_camera_file_path.write_text(text)
    with pytest.raises(CalibrationError, match=r"camera file .*camera\.yaml"):
        load_camera_file(load_camera_file_path)


@pytest.mark.parametrize("text", ["radius_m: [1, 2", "- 1\n- 2\n", "radius_m: abc\n", "radius_m: .nan\n",
                                  "positions_obj_m: [[0.0, 0.0], [1.0]]\n"])
def test_damaged_marker_file(tmp_path, text) -> None:
    path = tmp_path / "markers.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match="markers"):
        marker_config(path)


def test_damaged_image_folder(tmp_path, capsys) -> None:
    import cv2

    from ilcframe.vision import cli as vision_cli

    folder = tmp_path / "images"
    folder.mkdir()
    img = np.zeros((60, 80), np.uint8)
    _, png = cv2.imencode(".png", img)
    (folder / "a.png").write_bytes(png.tobytes()[:40])  # truncated
    (folder / "b.png").write_bytes(b"not an image at all")
    code = vision_cli.main(["calibrate", "--images", str(folder), "--pattern", "9x6", "--square", "0.01",
                            "--out", str(tmp_path / "cam.yaml")])
    assert code == 2
    err = capsys.readouterr().err
    assert "not a readable image" in err and "Traceback" not in err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert vision_cli.main(["calibrate", "--images", str(empty), "--pattern", "9x6", "--square", "0.01",
                            "--out", str(tmp_path / "cam.yaml")]) == 2
    assert "holds no images" in capsys.readouterr().err
