"""Typed, validated configuration of the emulated camera (``conf/camera/*.yaml``) and the marker layout
(``conf/markers/*.yaml``); SPEC §1 (object pose measured from three markers by a camera).

Every value is SI (metres, seconds, radians) unless its key says otherwise (``roll_deg``, ``*_px``, ``*_dn``
for digital numbers 0..255 of the 8-bit sensor, ``*_level`` for a reflectance fraction 0..1 of full scale).
Build them with :func:`camera_config` / :func:`marker_config` from a mapping or a Hydra/OmegaConf section; a bad
value raises :class:`~ilcframe.errors.ConfigError` naming ``camera.<key>`` or ``markers.<key>``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from ilcframe.config.sections import check, ranged, typed_section
from ilcframe.errors import ConfigError

LOST_POLICIES = ("hold_last", "interpolate", "raise")
FILTER_KINDS = ("none", "constant_velocity")
FRAME_FORMATS = ("jpeg", "png")
PLATE_POSE_SOURCES = ("reference_view", "config")
CALIBRATION_SOURCES = ("rendered", "file")
MARKER_POLARITIES = ("auto", "dark", "bright")


@dataclass(frozen=True)
class IntrinsicsConfig:
    """Pinhole intrinsics (px) and Brown–Conrady distortion [k1, k2, p1, p2, k3] (OpenCV order)."""

    fx: float = 700.0
    fy: float = 700.0
    cx: float = 321.3
    cy: float = 238.6
    distortion: list[float] = field(default_factory=lambda: [-0.12, 0.05, 0.0008, -0.0005, 0.0])

    def __post_init__(self) -> None:
        check(self.fx > 0 and self.fy > 0, "intrinsics.fx", f"focal lengths must be > 0 px, got {self.fx}, {self.fy}")
        check(
            len(self.distortion) == 5,
            "intrinsics.distortion",
            f"needs 5 coefficients, got {len(self.distortion)}",
            "[k1, k2, p1, p2, k3]",
        )


@dataclass(frozen=True)
class PoseConfig:
    """Camera pose relative to the plate, in plate coordinates (x right, y up, z out of the plate, m).

    The optical axis points from ``position_m`` to ``look_at_m``; image "up" is the plate's +y, then rolled about
    the optical axis by ``roll_deg``.
    """

    position_m: list[float] = field(default_factory=lambda: [0.0, 0.06, 0.55])
    look_at_m: list[float] = field(default_factory=lambda: [0.0, 0.09, 0.0])
    roll_deg: float = 0.0

    def __post_init__(self) -> None:
        check(len(self.position_m) == 3, "pose.position_m", "needs [x, y, z] in metres")
        check(len(self.look_at_m) == 3, "pose.look_at_m", "needs [x, y, z] in metres")
        check(
            self.position_m[2] > max(self.look_at_m[2], 0.0),
            "pose.position_m",
            f"the camera must be in front of the plate (z > 0 and above look_at), got {self.position_m}",
        )


@dataclass(frozen=True)
class RenderConfig:
    """What the renderer draws and how the sensor degrades it (all per 8-bit frame)."""

    plate_level: float = 0.45
    palm_level: float = 0.62
    object_level: float = 0.86
    marker_level: float = 0.07
    finger_level: float = 0.60
    palm_height_m: float = 0.0  # height of the palm's visible face above the plate
    finger_height_m: float = 0.012  # finger links' top face; drawn over the object (occluders)
    supersample: int = 4  # sub-pixel rendering factor around the markers
    body_supersample: int = 1  # factor for the object and finger bodies (1 = anti-aliased fill)
    blur_sigma_px: float = 0.7  # optical blur (defocus), Gaussian sigma
    vignetting: float = 0.20  # relative gain loss at the image corners (quadratic in radius)
    gradient: list[float] = field(default_factory=lambda: [0.04, -0.03])  # lighting gain slope to the edges
    read_noise_dn: float = 1.5
    shot_noise_gain: float = 0.04  # variance (DN²) = read_noise² + shot_noise_gain · signal (DN)
    full_frame_noise: bool = False  # fresh noise over the whole frame each time (slower) instead of redrawn ROIs
    motion_blur_step_px: float = 0.5  # one exposure sub-sample per this much marker travel
    motion_blur_max_samples: int = 8
    circle_vertices: int = 32
    edge_step_px: float = 12.0  # polygon edges are subdivided so lens distortion bends them

    def __post_init__(self) -> None:
        for name in ("plate_level", "palm_level", "object_level", "marker_level", "finger_level"):
            v = getattr(self, name)
            check(0.0 <= v <= 1.0, f"render.{name}", f"must be a reflectance in [0, 1], got {v}")
        check(
            abs(self.object_level - self.marker_level) >= 0.2,
            "render.marker_level",
            "markers need contrast against the object face (|object_level - marker_level| >= 0.2; "
            "darker markers or brighter ones)",
        )
        check(1 <= self.supersample <= 8, "render.supersample", f"got {self.supersample}", "1..8")
        check(1 <= self.body_supersample <= 4, "render.body_supersample", f"got {self.body_supersample}", "1..4")
        check(self.blur_sigma_px >= 0, "render.blur_sigma_px", f"must be >= 0, got {self.blur_sigma_px}")
        check(0 <= self.vignetting < 1, "render.vignetting", f"must be in [0, 1), got {self.vignetting}")
        check(len(self.gradient) == 2, "render.gradient", "needs [gu, gv]")
        check(self.read_noise_dn >= 0 and self.shot_noise_gain >= 0, "render.read_noise_dn", "noise must be >= 0")
        check(self.motion_blur_step_px > 0, "render.motion_blur_step_px", "must be > 0")
        check(self.motion_blur_max_samples >= 1, "render.motion_blur_max_samples", "must be >= 1")
        check(self.circle_vertices >= 12, "render.circle_vertices", "must be >= 12")
        check(self.edge_step_px > 0, "render.edge_step_px", "must be > 0")


@dataclass(frozen=True)
class CalibrationConfig:
    """Where the estimator's intrinsics and plate pose come from.

    ``source: rendered`` calibrates from ``n_views`` rendered checkerboards (``pattern`` inner corners,
    ``square_m``) with ``cv2.calibrateCamera``; ``source: file`` reads a camera file written by
    ``python -m ilcframe.vision calibrate``. ``plate_pose_source: reference_view`` finds the plate with
    ``cv2.solvePnP`` on one board lying on the plate at ``reference_origin_m`` (plate coordinates of its
    first inner corner, axes along the plate's); ``config`` uses the ``pose`` section.
    """

    source: str = "rendered"
    file: str | None = None
    n_views: int = 16
    pattern: list[int] = field(default_factory=lambda: [9, 6])
    square_m: float = 0.025
    seed: int = ranged(20240611, ge=0)
    plate_pose_source: str = "reference_view"
    reference_origin_m: list[float] = field(default_factory=lambda: [-0.12, 0.0])
    # the plate frame named in the reference view: the board's inner corner nearest this image corner is at
    # reference_origin_m; plate x and y run along these image directions (see ilcframe.vision.plate_frame)
    reference_origin_corner: str = "bottom-left"
    reference_x_axis: str = "right"
    reference_y_axis: str = "up"
    reference_square_m: float = 0.03
    board_supersample: int = 8  # rendered boards are drawn this many times finer (corner accuracy)

    def __post_init__(self) -> None:
        check(
            self.source in CALIBRATION_SOURCES,
            "calibration.source",
            f"got {self.source!r}",
            ", ".join(CALIBRATION_SOURCES),
        )
        check(self.source != "file" or bool(self.file), "calibration.file", "source 'file' needs a camera file path")
        check(self.n_views >= 5, "calibration.n_views", f"needs at least 5 views, got {self.n_views}")
        check(
            len(self.pattern) == 2 and min(self.pattern) >= 3 and self.pattern[0] != self.pattern[1],
            "calibration.pattern",
            f"got {self.pattern}",
            "[cols, rows] inner corners, both >= 3 and different",
        )
        check(self.square_m > 0, "calibration.square_m", "must be > 0")
        check(self.reference_square_m > 0, "calibration.reference_square_m", "must be > 0")
        check(
            self.plate_pose_source in PLATE_POSE_SOURCES,
            "calibration.plate_pose_source",
            f"got {self.plate_pose_source!r}",
            ", ".join(PLATE_POSE_SOURCES),
        )
        check(len(self.reference_origin_m) == 2, "calibration.reference_origin_m", "needs [x, y] in metres")
        corners = ("bottom-left", "bottom-right", "top-left", "top-right")
        check(
            self.reference_origin_corner in corners,
            "calibration.reference_origin_corner",
            f"got {self.reference_origin_corner!r}",
            ", ".join(corners),
        )
        pairs = {("right", "up"), ("up", "left"), ("left", "down"), ("down", "right")}
        check(
            (self.reference_x_axis, self.reference_y_axis) in pairs,
            "calibration.reference_x_axis",
            f"x {self.reference_x_axis!r}, y {self.reference_y_axis!r} (reference_y_axis) is not a plate frame with z "
            "toward the camera",
            "(x, y) = (right, up), (up, left), (left, down) or (down, right)",
        )
        check(
            1 <= self.board_supersample <= 16, "calibration.board_supersample", f"got {self.board_supersample}", "1..16"
        )


@dataclass(frozen=True)
class FilterConfig:
    """Optional constant-velocity Kalman filter over (x, y, theta); white-acceleration process noise."""

    kind: str = "none"
    accel_noise_m_s2: float = 2.0  # std of the white acceleration driving x and y
    angular_accel_noise_rad_s2: float = 30.0
    position_noise_m: float = 1e-4  # measurement std
    orientation_noise_rad: float = 2e-3

    def __post_init__(self) -> None:
        check(self.kind in FILTER_KINDS, "estimator.filter.kind", f"got {self.kind!r}", ", ".join(FILTER_KINDS))
        for name in ("accel_noise_m_s2", "angular_accel_noise_rad_s2", "position_noise_m", "orientation_noise_rad"):
            check(getattr(self, name) > 0, f"estimator.filter.{name}", f"must be > 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class EstimatorConfig:
    """Marker detection and pose-fit thresholds, and the policy for frames with lost markers."""

    lost_policy: str = "hold_last"
    max_residual_m: float = 0.0008  # RMS rigid-fit residual above which a frame is invalid
    use_roi: bool = True  # search around the last pose first, full frame as the fallback
    min_contrast_dn: float = 40.0  # marker vs. face contrast below which nothing counts as a marker
    area_tolerance: float = 0.4  # relative blob-area deviation from the expected marker area
    ring_tolerance: float = 0.25  # ring around a marker: allowed deviation from the face, fraction of contrast
    max_candidates: int = 10
    # true: the marker size expected at each image position and the perspective bias of circle centres removed
    # (ilcframe.vision.circle_centre; on for real frames); false: one size from the image centre, no correction
    # (the in-loop camera's default, which keeps the campaigns' numbers)
    perspective_correction: bool = False
    filter: FilterConfig = field(default_factory=FilterConfig)

    def __post_init__(self) -> None:
        check(
            self.lost_policy in LOST_POLICIES,
            "estimator.lost_policy",
            f"got {self.lost_policy!r}",
            ", ".join(LOST_POLICIES),
        )
        check(self.max_residual_m > 0, "estimator.max_residual_m", "must be > 0")
        check(self.min_contrast_dn > 0, "estimator.min_contrast_dn", "must be > 0")
        check(0 < self.area_tolerance < 1, "estimator.area_tolerance", "must be in (0, 1)")
        check(0 < self.ring_tolerance < 1, "estimator.ring_tolerance", "must be in (0, 1)")
        check(self.max_candidates >= 3, "estimator.max_candidates", "must be >= 3")


@dataclass(frozen=True)
class LogConfig:
    """Frames kept for the trial's MCAP log (``foxglove.CompressedImage``): every ``decimation``-th frame."""

    decimation: int = 10  # 0 = keep no frames
    format: str = "jpeg"
    jpeg_quality: int = 85
    frame_id: str = "camera"

    def __post_init__(self) -> None:
        check(self.decimation >= 0, "log.decimation", "must be >= 0 (0 = no frames)")
        check(self.format in FRAME_FORMATS, "log.format", f"got {self.format!r}", ", ".join(FRAME_FORMATS))
        check(1 <= self.jpeg_quality <= 100, "log.jpeg_quality", "must be in 1..100")


@dataclass(frozen=True)
class CameraConfig:
    """The whole ``camera`` section."""

    resolution: list[int] = field(default_factory=lambda: [640, 480])  # width, height px
    frame_rate_hz: float = 100.0
    exposure_s: float = 0.003
    latency_s: float = 0.012  # from mid-exposure to the measurement being available
    seed: int = ranged(7, ge=0)  # fixed-pattern parts (static background noise); frame noise comes from the trial rng
    intrinsics: IntrinsicsConfig = field(default_factory=IntrinsicsConfig)
    pose: PoseConfig = field(default_factory=PoseConfig)
    render: RenderConfig = field(default_factory=RenderConfig)
    calibration: CalibrationConfig = field(default_factory=CalibrationConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    log: LogConfig = field(default_factory=LogConfig)

    def __post_init__(self) -> None:
        check(
            len(self.resolution) == 2 and min(self.resolution) >= 64,
            "resolution",
            f"got {self.resolution}",
            "[width, height], both >= 64 px",
        )
        check(self.frame_rate_hz > 0, "frame_rate_hz", "must be > 0")
        check(
            0 <= self.exposure_s < 1.0 / self.frame_rate_hz,
            "exposure_s",
            f"must be in [0, 1/frame_rate_hz) = [0, {1.0 / self.frame_rate_hz:g}), got {self.exposure_s}",
        )
        check(self.latency_s >= 0, "latency_s", "must be >= 0")


@dataclass(frozen=True)
class MarkerConfig:
    """The ``markers`` section: three circular markers on the object's face (object frame, m)."""

    radius_m: float = 0.005
    face_height_m: float = 0.010  # the marker face above the plate (the object's thickness)
    # typed loosely because OmegaConf will not coerce ints inside nested lists; checked and made float below
    positions_obj_m: list[Any] = field(default_factory=lambda: [[0.030, -0.008], [-0.020, 0.022], [0.000, -0.026]])
    # dark: markers darker than the face; bright: white / retro-reflective dots; auto: decided per frame
    polarity: str = "auto"

    def __post_init__(self) -> None:
        check(self.radius_m > 0, "radius_m", "must be > 0")
        check(self.polarity in MARKER_POLARITIES, "polarity", f"got {self.polarity!r}", ", ".join(MARKER_POLARITIES))
        check(self.face_height_m >= 0, "face_height_m", "must be >= 0")
        rows = self.positions_obj_m
        ok = len(rows) == 3 and all(
            isinstance(p, list | tuple) and len(p) == 2 and all(isinstance(v, int | float) for v in p) for p in rows
        )
        check(ok, "positions_obj_m", f"needs exactly three [x, y] marker centres in metres, got {rows}")
        object.__setattr__(self, "positions_obj_m", [[float(v) for v in p] for p in rows])


def _load(cfg: Mapping[str, Any] | str | Path | None, schema: type, key: str) -> Any:
    """A YAML path, or a config name of group ``key`` (``markers: default``, or one in a user's config dir on the
    search path), or a mapping; a file's defaults list names only its schema, which typed_section applies."""
    if isinstance(cfg, str | Path):
        path = Path(cfg)
        if path.is_file():
            try:
                cfg = OmegaConf.load(path)
            except Exception as e:  # yaml's and OmegaConf's parse errors: the file is damaged
                raise ConfigError(key, f"config file {path} is damaged: not readable YAML "
                                       f"({str(e).splitlines()[0]})") from None
            if isinstance(cfg, DictConfig) and "defaults" in cfg:
                cfg = OmegaConf.masked_copy(cfg, [k for k in cfg if k != "defaults"])
        elif isinstance(cfg, str) and path.suffix == "" and "/" not in cfg:
            from ilcframe.config.store import compose_group

            cfg = compose_group(key, cfg)
        else:
            raise ConfigError(key, f"config file {path} does not exist", f"a YAML file, or the name of a {key} config")
    return typed_section(cfg, schema, key)


def camera_config(cfg: Mapping[str, Any] | str | Path | None = None) -> CameraConfig:
    """A validated :class:`CameraConfig` from a mapping, an OmegaConf section or a YAML path (None: defaults)."""
    return _load(cfg, CameraConfig, "camera")


def marker_config(cfg: Mapping[str, Any] | str | Path | None = None) -> MarkerConfig:
    """A validated :class:`MarkerConfig` from a mapping, an OmegaConf section or a YAML path (None: defaults)."""
    return _load(cfg, MarkerConfig, "markers")


def scaled_noise(cfg: CameraConfig, factor: float) -> CameraConfig:
    """``cfg`` with read and shot noise scaled so the noise std scales by ``factor`` (for benchmarks)."""
    import dataclasses

    if not (factor >= 0 and math.isfinite(factor)):
        raise ValueError(f"noise factor must be finite and >= 0, got {factor}")
    r = dataclasses.replace(
        cfg.render,
        read_noise_dn=cfg.render.read_noise_dn * factor,
        shot_noise_gain=cfg.render.shot_noise_gain * factor**2,
    )
    return dataclasses.replace(cfg, render=r)
