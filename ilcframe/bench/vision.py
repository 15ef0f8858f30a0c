"""``python -m ilcframe.bench vision``: pose accuracy and speed of the emulated camera (SPEC §1).

For each noise level (the default camera config with its read and shot noise std scaled by 0.3, 1 and 3):
calibrate from rendered checkerboards, then render and estimate ``--n`` random object poses (x ∈ [−0.12, 0.12] m,
y ∈ [0, 0.2] m, theta uniform over the circle, a random twist for motion blur, the two fingers at random angles
that do not cut into the object) and compare with the ground truth. One JSON line per level:

    noise_level, position_rms_mm, orientation_rms_deg, render_ms, estimate_ms   (one JSON line per noise level)
    valid_fraction, max_position_error_mm, max_orientation_error_deg, gross_errors (valid frames off by more
    than 2 mm or 1 deg: must be 0), calibration_rms_px, plate_pose_rms_px, render_median_ms,
    estimate_median_ms, render_cpu_ms, estimate_cpu_ms (process CPU time per frame), render_best_ms,
    estimate_best_ms (50 scenes, the fastest of 5 runs each: what the code costs without other processes'
    interference), estimate_tracking_median_ms (a smooth trajectory estimated with the last pose as hint),
    opencv_threads

``--foreign``: instead, the foreign-camera lab sets (``ilcframe.vision.labset.FOREIGN_SETS``: 18
checkerboard views, reference view(s), 60 frames each; 1280x960 f=1150 k1=-0.11 tilt 4° with JPEG frames and
800x600 f=600 k1=-0.28 tilt 9° with two reference placements; bright and dark markers) are rendered to image
files and run through the user's commands (``calibrate``, ``estimate`` with the default ``polarity: auto``,
``check``); one JSON line per set: valid_fraction, position_rms_mm, position_max_mm, orientation_rms_deg (plate
frame, no re-alignment), calibration and plate-pose figures. ``--keep DIR`` keeps the sets (with
``plate_check.png`` and ``check.png``) under DIR. Targets: >= 95 % valid, <= 0.3 mm and <= 0.1° RMS.

``estimate_ms`` is the cold case: every frame searched in full (the random poses are unrelated). Timings are
wall-clock means per 640x480 frame with OpenCV on one thread (``--threads``); on a shared machine they are noisy.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from ilcframe.bench._util import emit
from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.config import CameraConfig, camera_config, marker_config, scaled_noise
from ilcframe.vision.labset import FOREIGN_SETS, score, write_lab_set
from ilcframe.vision.pose import PoseEstimator
from ilcframe.vision.render import Renderer
from ilcframe.vision.scene import ASYMMETRIC_HEXAGON, MarkerLayout, polygons_overlap, rig_scene, transform_points
from ilcframe.vision.sim_calibration import calibrated_camera

LEVELS = {"low": 0.3, "default": 1.0, "high": 3.0}


def _fingers(pose: np.ndarray, rng: np.random.Generator) -> tuple[float, float]:
    obj = transform_points(ASYMMETRIC_HEXAGON, pose)
    for _ in range(100):
        a = (rng.uniform(np.deg2rad(15), np.deg2rad(165)), rng.uniform(np.deg2rad(15), np.deg2rad(165)))
        links = rig_scene(pose, _LAYOUT, finger_angles=a).finger_links
        if not any(polygons_overlap(obj, f) for f in links):
            return a
    return (-np.pi / 2, -np.pi / 2)  # no free angle: point both fingers down, out of the workspace


_LAYOUT = MarkerLayout.from_config(marker_config())


def run_level(name: str, cfg: CameraConfig, n: int, seed: int) -> dict:
    truth = PinholeCamera.from_config(cfg)
    calib = calibrated_camera(cfg)
    renderer = Renderer(truth, cfg.render, seed=cfg.seed)
    estimator = PoseEstimator(calib.camera, _LAYOUT, cfg.estimator)
    rng = np.random.default_rng(seed)
    errors, t_render, t_est, valid = [], [], [], []
    cpu_render = cpu_est = 0.0
    for _ in range(n):
        pose = np.array([rng.uniform(-0.12, 0.12), rng.uniform(0.0, 0.2), rng.uniform(-np.pi, np.pi)])
        twist = np.r_[rng.normal(0.0, 0.05, 2), rng.normal(0.0, 1.0)]
        scene = rig_scene(pose, _LAYOUT, finger_angles=_fingers(pose, rng), twist=twist)
        c0, t0 = time.process_time(), time.perf_counter()
        img = renderer.render(scene, rng, cfg.exposure_s)
        c1, t1 = time.process_time(), time.perf_counter()
        est = estimator.estimate(img)
        c2, t2 = time.process_time(), time.perf_counter()
        t_render.append(t1 - t0)
        t_est.append(t2 - t1)
        cpu_render += c1 - c0
        cpu_est += c2 - c1
        valid.append(est.valid)
        if est.valid:
            d = est.pose - pose
            d[2] = (d[2] + np.pi) % (2 * np.pi) - np.pi
            errors.append(d)
    e = np.array(errors).reshape(-1, 3)
    pos = np.hypot(e[:, 0], e[:, 1])
    ang = np.abs(np.rad2deg(e[:, 2]))
    return {
        "noise_level": name,
        "position_rms_mm": float(1e3 * np.sqrt(np.mean(pos**2))),
        "orientation_rms_deg": float(np.sqrt(np.mean(ang**2))),
        "render_ms": float(1e3 * np.mean(t_render)),
        "estimate_ms": float(1e3 * np.mean(t_est)),
        "valid_fraction": float(np.mean(valid)),
        "max_position_error_mm": float(1e3 * pos.max()),
        "max_orientation_error_deg": float(ang.max()),
        "gross_errors": int(np.sum((pos > 2e-3) | (ang > 1.0))),
        "calibration_rms_px": calib.rms_px,
        "plate_pose_rms_px": calib.plate_pose_rms_px,
        "render_median_ms": float(1e3 * np.median(t_render)),
        "estimate_median_ms": float(1e3 * np.median(t_est)),
        "render_cpu_ms": 1e3 * cpu_render / n,
        "estimate_cpu_ms": 1e3 * cpu_est / n,
        "estimate_tracking_median_ms": _tracking_ms(renderer, estimator, cfg, rng),
        **_best_of(renderer, estimator, cfg, seed),
        "n_frames": n,
    }


def _best_of(
    renderer: Renderer, estimator: PoseEstimator, cfg: CameraConfig, seed: int, frames: int = 50, repeats: int = 5
) -> dict:
    """Per-frame times with other processes' interference filtered out: for each of ``frames`` random scenes the
    fastest of ``repeats`` renders and estimates (timeit's rule), averaged over the scenes."""
    rng = np.random.default_rng(seed + 1)
    best_r, best_e = [], []
    for _ in range(frames):
        pose = np.array([rng.uniform(-0.12, 0.12), rng.uniform(0.0, 0.2), rng.uniform(-np.pi, np.pi)])
        twist = np.r_[rng.normal(0.0, 0.05, 2), rng.normal(0.0, 1.0)]
        scene = rig_scene(pose, _LAYOUT, finger_angles=_fingers(pose, rng), twist=twist)
        tr, te = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            img = renderer.render(scene, rng, cfg.exposure_s)
            t1 = time.perf_counter()
            estimator.estimate(img)
            te.append(time.perf_counter() - t1)
            tr.append(t1 - t0)
        best_r.append(min(tr))
        best_e.append(min(te))
    return {"render_best_ms": float(1e3 * np.mean(best_r)), "estimate_best_ms": float(1e3 * np.mean(best_e))}


def _tracking_ms(
    renderer: Renderer, estimator: PoseEstimator, cfg: CameraConfig, rng: np.random.Generator, frames: int = 200
) -> float:
    """Median estimate time along a smooth 100 Hz trajectory, each frame hinted with the previous estimate."""
    hint, times = None, []
    for k in range(frames):
        t = k / cfg.frame_rate_hz
        pose = np.array([0.06 * np.sin(t), 0.1 + 0.04 * np.sin(2 * t), 1.5 * t])
        twist = np.array([0.06 * np.cos(t), 0.08 * np.cos(2 * t), 1.5])
        scene = rig_scene(pose, _LAYOUT, finger_angles=(2.6 - 0.2 * t, 0.5 + 0.2 * t), twist=twist)
        img = renderer.render(scene, rng, cfg.exposure_s)
        t0 = time.perf_counter()
        est = estimator.estimate(img, hint)
        times.append(time.perf_counter() - t0)
        hint = est.pose if est.valid else hint
    return float(1e3 * np.median(times))


def run_foreign(name: str, root: Path) -> dict:
    """Render lab set ``name`` under ``root``, calibrate, estimate and check it with the CLI; its scores."""
    import contextlib
    import io
    import logging

    from omegaconf import OmegaConf

    from ilcframe.vision.cli import main as vision_cli

    s = FOREIGN_SETS[name]
    t0 = time.perf_counter()
    write_lab_set(s, root)
    t1 = time.perf_counter()
    refs = [str(root / f"reference_{k}.png") for k in range(len(s.reference_origins))]
    origins = [f"--origin={x},{y}" for x, y in s.reference_origins]
    pattern = f"{s.board_pattern[0]}x{s.board_pattern[1]}"
    cam, frames = ["--camera", str(root / "camera.yaml"), "--markers", str(root / "markers.yaml")], root / "frames"
    boards = ["--images", str(root / "boards"), "--pattern", pattern, "--square", str(s.board_square_m)]
    plate = ["--reference", *refs, *origins, "--reference-square", str(s.reference_square_m)]
    steps = [
        ["calibrate", *boards, "--out", str(root / "camera.yaml"), *plate],
        ["estimate", *cam, "--frames", str(frames), "--out", str(root / "poses.csv")],
        ["check", *cam, "--frames", str(frames), "--out", str(root / "check.png")],
    ]
    logging.getLogger("ilcframe.vision").setLevel(logging.WARNING)
    times = []
    for argv in steps:
        t = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            if vision_cli(argv) != 0:
                raise SystemExit(f"{name}: `{argv[0]}` failed")
        times.append(time.perf_counter() - t)
    info = OmegaConf.to_container(OmegaConf.load(root / "camera.yaml"))["calibration_info"]
    return {
        "set": name,
        **score(root / "poses.csv", root / "truth.csv"),
        "resolution": list(s.resolution),
        "focal_px": s.focal_px,
        "k1": s.distortion[0],
        "tilt_deg": s.tilt_deg,
        "markers": s.appearance,
        "marker_radius_mm": 1e3 * s.marker_radius_m,
        "reference_views": len(s.reference_origins),
        "calibration_rms_px": info["rms_px"],
        "plate_pose_rms_px": info["reference_rms_px"],
        "plate_tilt_sigma_deg": info["plate_tilt_sigma_deg"],
        "render_s": t1 - t0,
        "calibrate_s": times[0],
        "estimate_ms_per_frame": 1e3 * times[1] / s.n_frames,
    }


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(prog="python -m ilcframe.bench vision")
    ap.add_argument("--n", type=int, default=500, help="random poses per noise level")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--levels", default=",".join(LEVELS), help=f"comma-separated subset of {list(LEVELS)}")
    ap.add_argument("--threads", type=int, default=1, help="OpenCV threads (per-frame work is too small to share)")
    ap.add_argument("--foreign", action="store_true", help="the foreign-camera lab sets through the CLI instead")
    ap.add_argument("--sets", default=",".join(FOREIGN_SETS), help="with --foreign: comma-separated subset")
    ap.add_argument("--keep", help="with --foreign: write the sets under this folder (else a temp dir)")
    a = ap.parse_args(argv)
    cv2.setNumThreads(a.threads)
    if a.foreign:
        for name in a.sets.split(","):
            if name not in FOREIGN_SETS:
                raise SystemExit(f"unknown set {name!r}; choose from {list(FOREIGN_SETS)}")
            if a.keep:
                emit("vision_foreign", **run_foreign(name, Path(a.keep) / name))
            else:
                with tempfile.TemporaryDirectory() as d:
                    emit("vision_foreign", **run_foreign(name, Path(d)))
        return
    base = camera_config()
    for name in a.levels.split(","):
        if name not in LEVELS:
            raise SystemExit(f"unknown noise level {name!r}; choose from {list(LEVELS)}")
        cfg = scaled_noise(base, LEVELS[name])
        cfg = dataclasses.replace(cfg, calibration=dataclasses.replace(cfg.calibration, seed=cfg.calibration.seed))
        emit(
            "vision",
            **run_level(name, cfg, a.n, a.seed),
            opencv_threads=a.threads,
            noise_scale=LEVELS[name],
            note="shared machine: timings are noisy",
        )
