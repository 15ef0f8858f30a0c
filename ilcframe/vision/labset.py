"""Synthetic lab sets: image folders as a real camera would give them, rendered with known ground truth, for testing
the real-frames commands on cameras other than the default one (``docs/vision.md``, *Foreign cameras*).

A set is a camera (resolution, intrinsics with Brown–Conrady distortion, pose over the plate given as a distance
and a tilt of the plate to the image plane, plus a roll) and a marker appearance; :func:`write_lab_set` renders

    boards/board_XX.png     ``n_boards`` checkerboard views (random poses, :func:`sample_board_poses`)
    reference_K.png         a board lying on the plate per origin in ``reference_origins`` (its inner corner
                            nearest the image's bottom-left at that plate point, axes along the plate's)
    frames/frame_XXX.png    ``n_frames`` frames (or .jpg) of the object at random poses, fingers lying outward
    markers.yaml            the marker layout (what a user writes)
    truth.csv               frame, x, y, theta of every frame (m, rad, plate frame)

The camera looks at plate point (0, look_y) from ``distance_m``; the plate is tilted by ``tilt_deg`` to the
image plane (a rotation of the view direction about the plate's x axis): position = (0, look_y − d sin τ,
d cos τ). Printed boards are black and white paper (levels 0.08 and 0.90) whatever the markers look like.
Everything is drawn from ``seed`` (numpy Generators only).
"""

from __future__ import annotations

import csv
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.checkerboard import reference_board_pose, render_board, sample_board_poses
from ilcframe.vision.config import (
    CameraConfig,
    IntrinsicsConfig,
    MarkerConfig,
    PoseConfig,
    camera_config,
)
from ilcframe.vision.raster import Sensor
from ilcframe.vision.render import Renderer
from ilcframe.vision.scene import MarkerLayout, rig_scene

#: marker appearance: (plate, palm, object face, marker, finger) reflectances
APPEARANCES = {
    "dark": (0.45, 0.62, 0.86, 0.07, 0.60),  # the project's default: dark dots on a light face
    "bright": (0.10, 0.16, 0.50, 0.95, 0.30),  # white / retro-reflective dots on a mid-grey object, dark plate
}
FINGERS_AWAY = (np.deg2rad(172.0), np.deg2rad(8.0))


@dataclass(frozen=True)
class LabSet:
    """One synthetic set (see the module docstring)."""

    name: str
    resolution: tuple[int, int]
    focal_px: float
    principal_px: tuple[float, float]
    distortion: tuple[float, float, float, float, float]
    distance_m: float
    tilt_deg: float
    roll_deg: float = 0.0
    look_y_m: float = 0.09
    appearance: str = "bright"
    marker_radius_m: float = 0.005
    blur_sigma_px: float = 0.9
    vignetting: float = 0.30
    gradient: tuple[float, float] = (0.10, -0.08)
    read_noise_dn: float = 2.0
    shot_noise_gain: float = 0.05
    frame_format: str = "png"  # png | jpg (frames only; boards are always png)
    jpeg_quality: int = 92
    n_boards: int = 18
    board_pattern: tuple[int, int] = (9, 6)
    board_square_m: float = 0.02
    reference_square_m: float = 0.03
    reference_origins: tuple[tuple[float, float], ...] = ((-0.12, 0.0),)
    n_frames: int = 60
    seed: int = 0

    def camera(self) -> CameraConfig:
        """The true camera (what the renderer uses; the estimator only sees the images)."""
        tau = np.deg2rad(self.tilt_deg)
        d, y0 = self.distance_m, self.look_y_m
        plate, palm, face, marker, finger = APPEARANCES[self.appearance]
        base = camera_config()
        return dataclasses.replace(
            base,
            resolution=list(self.resolution),
            intrinsics=IntrinsicsConfig(
                self.focal_px, self.focal_px, self.principal_px[0], self.principal_px[1], list(self.distortion)
            ),
            pose=PoseConfig([0.0, y0 - d * np.sin(tau), d * np.cos(tau)], [0.0, y0, 0.0], self.roll_deg),
            render=dataclasses.replace(
                base.render,
                plate_level=plate,
                palm_level=palm,
                object_level=face,
                marker_level=marker,
                finger_level=finger,
                blur_sigma_px=self.blur_sigma_px,
                vignetting=self.vignetting,
                gradient=list(self.gradient),
                read_noise_dn=self.read_noise_dn,
                shot_noise_gain=self.shot_noise_gain,
            ),
        )

    def markers(self) -> MarkerConfig:
        return dataclasses.replace(MarkerConfig(), radius_m=self.marker_radius_m)

    def with_appearance(self, appearance: str) -> LabSet:
        return dataclasses.replace(self, name=f"{self.name.rsplit('_', 1)[0]}_{appearance}", appearance=appearance)


#: the foreign cameras: parameters deliberately unlike the default camera's
FOREIGN_SETS = {
    s.name: s
    for base in (
        LabSet(
            "hd_bright",
            (1280, 960),
            1150.0,
            (647.3, 471.8),
            (-0.11, 0.06, 0.0004, -0.0003, 0.0),
            distance_m=0.45,
            tilt_deg=4.0,
            roll_deg=0.8,
            read_noise_dn=2.5,
            shot_noise_gain=0.08,
            blur_sigma_px=1.1,
            frame_format="jpg",
        ),
        LabSet(
            "wide_bright",
            (800, 600),
            600.0,
            (396.1, 306.4),
            (-0.28, 0.08, -0.0008, 0.0006, 0.0),
            distance_m=0.40,
            tilt_deg=9.0,
            roll_deg=-1.5,
            marker_radius_m=0.004,
            blur_sigma_px=0.7,
            reference_origins=((-0.12, 0.0), (-0.105, 0.045)),  # the board moved between two photos
        ),
    )
    for s in (base, base.with_appearance("dark"))
}


def _sensor(cfg: CameraConfig, seed: int) -> Sensor:
    r = cfg.render
    return Sensor(*cfg.resolution, r.blur_sigma_px, r.vignetting, r.gradient, r.read_noise_dn, r.shot_noise_gain, seed)


def random_poses(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) object poses over the workspace: x ∈ [−0.1, 0.1] m, y ∈ [0.045, 0.17] m (clear of the fingers lying
    outward), theta over the circle."""
    return np.c_[rng.uniform(-0.10, 0.10, n), rng.uniform(0.045, 0.17, n), rng.uniform(-np.pi, np.pi, n)]


def write_boards(s: LabSet, root: Path) -> None:
    """The checkerboard views and reference view(s) of ``s`` under ``root`` (see the module docstring)."""
    cfg = s.camera()
    truth = PinholeCamera.from_config(cfg)
    paper = dataclasses.replace(cfg.render, object_level=0.90, marker_level=0.08)
    rng = np.random.default_rng([s.seed, 1])
    (root / "boards").mkdir(parents=True, exist_ok=True)
    sensor = _sensor(cfg, s.seed + 11)
    for i, (R, t) in enumerate(sample_board_poses(truth, s.board_pattern, s.board_square_m, s.n_boards, rng)):
        img = render_board(truth, paper, R, t, s.board_pattern, s.board_square_m, rng, sensor)
        cv2.imwrite(str(root / "boards" / f"board_{i:02d}.png"), img)
    for k, origin in enumerate(s.reference_origins):
        Rb, tb = reference_board_pose(truth, np.array(origin))
        # the paper lies on the plate: plate-coloured surroundings
        ref_paper = dataclasses.replace(paper, plate_level=cfg.render.plate_level)
        img = render_board(truth, ref_paper, Rb, tb, s.board_pattern, s.reference_square_m, rng, sensor)
        cv2.imwrite(str(root / f"reference_{k}.png"), img)


def write_frames(s: LabSet, root: Path) -> np.ndarray:
    """The object frames, markers.yaml and truth.csv of ``s`` under ``root``; returns the poses (n_frames, 3)."""
    cfg = s.camera()
    truth = PinholeCamera.from_config(cfg)
    mk = s.markers()
    layout = MarkerLayout.from_config(mk)
    rng = np.random.default_rng([s.seed, 2])
    renderer = Renderer(truth, cfg.render, seed=s.seed + 5)
    poses = random_poses(s.n_frames, rng)
    (root / "frames").mkdir(parents=True, exist_ok=True)
    ext = "." + s.frame_format
    params = [cv2.IMWRITE_JPEG_QUALITY, s.jpeg_quality] if s.frame_format == "jpg" else []
    names = [f"frame_{i:03d}{ext}" for i in range(len(poses))]
    for name, p in zip(names, poses):
        img = renderer.render(rig_scene(p, layout, finger_angles=FINGERS_AWAY), rng)
        cv2.imwrite(str(root / "frames" / name), img, params)
    pos = "".join(f"  - [{x!r}, {y!r}]\n" for x, y in mk.positions_obj_m)
    (root / "markers.yaml").write_text(
        f"radius_m: {mk.radius_m!r}\nface_height_m: {mk.face_height_m!r}\npositions_obj_m:\n{pos}"
    )
    with open(root / "truth.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["frame", "x", "y", "theta"])
        for name, p in zip(names, poses):
            w.writerow([name, *(repr(float(v)) for v in p)])
    return poses


def write_lab_set(s: LabSet, root: str | Path) -> Path:
    """Render the whole set under ``root`` (created); returns ``root``."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    write_boards(s, root)
    write_frames(s, root)
    return root


def score(poses_csv: str | Path, truth_csv: str | Path) -> dict[str, float]:
    """Compare ``estimate``'s CSV with ``truth.csv`` (frames matched by name): the valid fraction, and over the
    valid frames the RMS and max position error (mm, plate frame, no re-alignment) and RMS orientation error
    (deg, wrapped)."""
    with open(truth_csv) as fh:
        truth = {r["frame"]: np.array([float(r["x"]), float(r["y"]), float(r["theta"])]) for r in csv.DictReader(fh)}
    with open(poses_csv) as fh:
        rows = [r for r in csv.DictReader(fh) if r["frame"] in truth]
    err = []
    for r in rows:
        if r["valid"] == "1":
            d = np.array([float(r["x"]), float(r["y"]), float(r["theta"])]) - truth[r["frame"]]
            d[2] = (d[2] + np.pi) % (2 * np.pi) - np.pi
            err.append(d)
    e = np.array(err).reshape(-1, 3)
    pos = np.hypot(e[:, 0], e[:, 1])
    return {
        "frames": len(truth),
        "valid_fraction": len(e) / max(len(truth), 1),
        "position_rms_mm": float(1e3 * np.sqrt(np.mean(pos**2))) if len(e) else np.nan,
        "position_max_mm": float(1e3 * pos.max()) if len(e) else np.nan,
        "orientation_rms_deg": float(np.rad2deg(np.sqrt(np.mean(e[:, 2] ** 2)))) if len(e) else np.nan,
    }
