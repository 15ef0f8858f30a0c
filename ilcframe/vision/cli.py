"""Command line for real camera frames: the same calibration and pose estimator as the simulated rig.

    python -m ilcframe.vision calibrate --images DIR --pattern 9x6 --square 0.01 --out camera.yaml
           [--reference IMAGE [IMAGE ...] --origin X,Y [--origin X,Y ...] [--reference-pattern 9x6
            --reference-square S] [--origin-corner bottom-left] [--plate-x right --plate-y up]
            [--plate-check PNG]] [--free-k3]
    python -m ilcframe.vision estimate --camera camera.yaml --markers markers.yaml --frames DIR --out poses.csv
           [--reference IMAGE ... --origin X,Y ... --pattern 9x6 --square S ...] [--max-residual-mm R] [--no-roi]
           [--no-perspective-correction] [--mcap poses.mcap [--frame-rate HZ]]
    python -m ilcframe.vision check --camera camera.yaml --markers markers.yaml --frames DIR --out check.png
           [the estimate options] [--cells 9 --columns 3]

``calibrate`` reads every image in DIR (png, jpg, bmp, tif), finds the checkerboard (``--pattern`` inner corners
cols x rows, ``--square`` side in m), runs ``cv2.calibrateCamera`` and writes a camera file (resolution,
intrinsics, RMS reprojection error). With ``--reference`` it also finds the plate from view(s) of a board lying
on it, the plate frame named in the image (:mod:`ilcframe.vision.plate_frame`): the board's inner corner nearest
the image's ``--origin-corner`` is at plate point ``--origin`` (m), plate x / y run along the image directions
``--plate-x`` / ``--plate-y``; it draws them in ``plate_check.png`` (:mod:`ilcframe.vision.plate_check`).

``estimate`` reads the frames in name order and writes ``frame,x,y,theta,residual,valid`` (m, rad, m; NaN and
valid=0 for frames whose markers were not all found); ``--mcap`` also writes them as a trial log
(:mod:`ilcframe.vision.estimate_log`). The plate pose comes from ``--reference`` or else from the camera file's
``plate_pose``. Frames are read as 8-bit grayscale; the markers' polarity comes from the markers file
(default auto). ``check`` estimates the same way and draws the sheet of :mod:`ilcframe.vision.check_sheet`.
"""

from __future__ import annotations

import argparse
import csv
import logging
import sys
from pathlib import Path

import cv2
import numpy as np

from ilcframe.errors import IlcError
from ilcframe.vision.calibration import (
    CalibrationError,
    calibrate,
    load_camera_file,
    plate_pose_from_views,
    save_camera_file,
)
from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.check_sheet import FrameResult, pick, write_check_sheet
from ilcframe.vision.config import EstimatorConfig, marker_config
from ilcframe.vision.detect import InvalidFrameError
from ilcframe.vision.estimate_log import write_estimate_mcap
from ilcframe.vision.plate_check import write_plate_check
from ilcframe.vision.plate_frame import (
    CORNERS,
    DEFAULT_CORNER,
    DEFAULT_X,
    DEFAULT_Y,
    DIRECTIONS,
    PlateFrameError,
    PlateFrameSpec,
    PlatePose,
)
from ilcframe.vision.pose import PoseEstimator
from ilcframe.vision.scene import MarkerLayout

log = logging.getLogger(__name__)
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm")


def _pattern(text: str) -> tuple[int, int]:
    try:
        cols, rows = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"pattern must be COLSxROWS inner corners, e.g. 9x6, got {text!r}") from None
    return cols, rows


def _xy(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y in metres, got {text!r}") from None
    return x, y


def _positive(kind: type) -> object:
    def parse(text: str) -> float:
        try:
            v = kind(text)
        except ValueError:
            v = 0
        if not v > 0:
            raise argparse.ArgumentTypeError(f"expected a positive {kind.__name__}, got {text!r}")
        return v

    return parse


def _images(folder: str) -> list[Path]:
    d = Path(folder)
    if not d.is_dir():
        raise CalibrationError(f"{d} is not a folder")
    files = sorted(p for p in d.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise CalibrationError(f"{d} holds no images ({', '.join(IMAGE_SUFFIXES)})")
    return files


def _read(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise InvalidFrameError(f"{path}: not a readable image")
    return img


def cmd_calibrate(a: argparse.Namespace) -> int:
    files = _images(a.images)
    result = calibrate([_read(p) for p in files], a.pattern, a.square, [p.name for p in files], fix_k3=not a.free_k3)
    plate = None
    info = {"pattern": list(a.pattern), "square_m": a.square, "images": str(a.images)}
    if a.reference:
        ref_pattern = a.reference_pattern or a.pattern
        ref_square = a.reference_square or a.square
        pp = _plate_pose(a, result.K, result.dist, result.size, ref_pattern, ref_square, a.out)
        plate = (pp.R, pp.t)
        info |= _plate_info(a, pp)
    save_camera_file(a.out, result, plate, info)
    print(
        f"calibrated from {len(result.views_used)} views (rejected {len(result.views_rejected)}): RMS "
        f"reprojection error {result.rms_px:.3f} px; fx={result.K[0, 0]:.2f} fy={result.K[1, 1]:.2f} "
        f"cx={result.K[0, 2]:.2f} cy={result.K[1, 2]:.2f}; wrote {a.out}"
    )
    return 0


def _specs(a: argparse.Namespace) -> list[PlateFrameSpec]:
    """One plate-frame spec per reference view, from --origin (one, or one per view) and the frame flags."""
    n = len(a.reference)
    origins = a.origin or []
    if not origins:
        raise CalibrationError("--reference needs --origin X,Y (plate coordinates of the named origin corner)")
    if len(origins) not in (1, n):
        raise CalibrationError(f"{n} reference views but {len(origins)} --origin values: give one, or one per view")
    origins = origins * n if len(origins) == 1 else origins
    try:
        return [PlateFrameSpec(o, a.origin_corner, a.plate_x, a.plate_y) for o in origins]
    except PlateFrameError as e:
        raise CalibrationError(str(e)) from None


def _plate_pose(
    a: argparse.Namespace,
    K: np.ndarray,
    dist: np.ndarray,
    size: tuple[int, int],
    pattern: tuple[int, int],
    square: float,
    out: str,
) -> PlatePose:
    """The plate pose from the reference views of ``a``; writes the plate check image and logs the result."""
    specs = _specs(a)
    paths = [Path(r) for r in a.reference]
    images = [_read(p) for p in paths]
    pp = plate_pose_from_views(images, K, dist, pattern, square, specs, [p.name for p in paths])
    check = Path(a.plate_check) if a.plate_check else Path(out).with_name("plate_check.png")
    write_plate_check(check, images, PinholeCamera(K, dist, size, pp.R, pp.t), pp, specs, square)
    print(
        f"plate pose from {len(images)} reference view(s): reprojection {pp.rms_px:.3f} px, uncertainty "
        f"{pp.tilt_sigma_deg:.3f} deg tilt / {pp.corner_sigma_mm:.3f} mm (1 sigma); plate frame x {a.plate_x}, "
        f"y {a.plate_y}, {a.origin_corner} corner at {specs[0].origin_xy} m; see {check}"
    )
    return pp


def _plate_info(a: argparse.Namespace, pp: PlatePose) -> dict:
    return {
        "reference": [str(r) for r in a.reference],
        "reference_rms_px": pp.rms_px,
        "reference_origin_m": [list(o) for o in a.origin],
        "reference_origin_corner": a.origin_corner,
        "plate_x_axis": a.plate_x,
        "plate_y_axis": a.plate_y,
        "plate_tilt_sigma_deg": pp.tilt_sigma_deg,
        "plate_sigma_mm": pp.corner_sigma_mm,
    }


def _estimate_folder(a: argparse.Namespace) -> tuple[PoseEstimator, list[Path], list[FrameResult]]:
    """Calibrated camera (+ plate pose) and marker layout from the arguments, then every frame of --frames."""
    cam, K, dist, size = load_camera_file(a.camera)
    if a.reference:
        if a.origin is None or a.pattern is None or a.square is None:
            raise CalibrationError("--reference needs --origin X,Y, --pattern and --square of the reference board")
        pp = _plate_pose(a, K, dist, size, a.pattern, a.square, a.out)
        cam = PinholeCamera(K, dist, size, pp.R, pp.t)
    if cam is None:
        raise CalibrationError(
            f"{a.camera} has no plate_pose: give a reference view (--reference, --origin, "
            "--pattern, --square) or calibrate with --reference"
        )
    layout = MarkerLayout.from_config(marker_config(a.markers))
    cfg = EstimatorConfig(
        max_residual_m=a.max_residual_mm * 1e-3,
        use_roi=not a.no_roi,
        perspective_correction=not a.no_perspective_correction,
    )
    est = PoseEstimator(cam, layout, cfg)
    files = _images(a.frames)
    hint = None
    results: list[FrameResult] = []
    for p in files:
        try:
            e = est.estimate(_read(p), hint)
        except InvalidFrameError as err:
            log.warning("%s", err)
            results.append(FrameResult(p.name, None, str(err)))
            continue
        if not e.valid:
            log.info("%s: invalid (%s)", p.name, e.reason)
        hint = e.pose if e.valid else hint
        results.append(FrameResult(p.name, e))
    return est, files, results


def cmd_estimate(a: argparse.Namespace) -> int:
    _, files, results = _estimate_folder(a)
    with open(a.out, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["frame", "x", "y", "theta", "residual", "valid"])
        for r in results:
            if r.estimate is None:
                w.writerow([r.name, "nan", "nan", "nan", "nan", 0])
            else:
                e = r.estimate
                w.writerow([r.name, *(repr(float(v)) for v in e.pose), repr(float(e.residual)), int(e.valid)])
    n_valid = sum(r.valid for r in results)
    print(f"{n_valid} of {len(files)} frames valid; wrote {a.out}")
    if a.mcap:
        write_estimate_mcap(a.mcap, files, results, a.frame_rate, a.frames)
        print(f"wrote {a.mcap} (frames as foxglove.CompressedImage on /camera/image, poses on /signal/pose)")
    return 0


def cmd_check(a: argparse.Namespace) -> int:
    est, files, results = _estimate_folder(a)
    idx = pick(results, a.cells)
    images = {}
    for i in idx:
        try:
            images[i] = _read(files[i])
        except InvalidFrameError:
            images[i] = None
    write_check_sheet(a.out, results, images, est.camera, est.layout, est.cfg.max_residual_m, a.columns)
    n_valid = sum(r.valid for r in results)
    print(f"{n_valid} of {len(files)} frames valid; drew {len(idx)} of them and the residual histogram: {a.out}")
    return 0


def _estimate_args(e: argparse.ArgumentParser, out_help: str) -> None:
    e.add_argument("--camera", required=True, help="camera file from `calibrate`")
    e.add_argument("--markers", required=True,
                   help="marker layout: a YAML file (radius_m, face_height_m, positions_obj_m, polarity) or the "
                   "name of a markers config (conf/markers, or a user's config dir on hydra.searchpath)")
    e.add_argument("--frames", required=True, help="folder of frames")
    e.add_argument("--out", required=True, help=out_help)
    e.add_argument(
        "--reference", nargs="+", help="reference view(s) of a board on the plate (else the camera file's plate_pose)"
    )
    e.add_argument(
        "--origin", type=_xy, action="append", help="plate X,Y (m) of the reference board's origin corner (repeatable)"
    )
    _frame_flags(e)
    e.add_argument("--pattern", type=_pattern, help="reference board inner corners COLSxROWS")
    e.add_argument("--square", type=float, help="reference board square, m")
    e.add_argument(
        "--max-residual-mm",
        type=float,
        default=EstimatorConfig().max_residual_m * 1e3,
        help="RMS fit residual above which a frame is invalid, mm",
    )
    e.add_argument("--no-roi", action="store_true", help="search every frame in full (no tracking window)")
    e.add_argument(
        "--no-perspective-correction",
        action="store_true",
        help="one marker size for the whole image and no perspective bias correction of the circle centres",
    )


def _frame_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--origin-corner",
        choices=list(CORNERS),
        default=DEFAULT_CORNER,
        help="the reference board's inner corner nearest this image corner is at --origin (default %(default)s)",
    )
    p.add_argument(
        "--plate-x", choices=list(DIRECTIONS), default=DEFAULT_X, help="image direction of plate x (%(default)s)"
    )
    p.add_argument(
        "--plate-y", choices=list(DIRECTIONS), default=DEFAULT_Y, help="image direction of plate y (%(default)s)"
    )
    p.add_argument("--plate-check", help="where to draw the plate frame (default: plate_check.png beside --out)")


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m ilcframe.vision", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    c = sub.add_parser("calibrate", help="calibrate a camera from checkerboard images")
    c.add_argument("--images", required=True, help="folder of checkerboard images")
    c.add_argument("--pattern", required=True, type=_pattern, help="inner corners COLSxROWS, e.g. 9x6")
    c.add_argument("--square", required=True, type=float, help="square side, m")
    c.add_argument("--out", required=True, help="camera file to write (YAML)")
    c.add_argument(
        "--reference", nargs="+", help="image(s) of a board lying on the plate (give the plate pose and frame)"
    )
    c.add_argument(
        "--origin",
        type=_xy,
        action="append",
        help="plate X,Y (m) of the reference board's origin corner (--origin-corner); write a negative X as "
        "--origin=-0.1,0.02; repeat once per reference view if the board was moved between them",
    )
    _frame_flags(c)
    c.add_argument("--reference-pattern", type=_pattern, help="reference board inner corners (default --pattern)")
    c.add_argument("--reference-square", type=float, help="reference board square, m (default --square)")
    c.add_argument("--free-k3", action="store_true", help="also fit k3 (default: k3 = 0)")
    c.set_defaults(func=cmd_calibrate)
    e = sub.add_parser("estimate", help="estimate object poses from a folder of frames")
    _estimate_args(e, "CSV to write")
    e.add_argument("--mcap", help="also write the frames and poses as an MCAP (opens in Foxglove like a trial log)")
    e.add_argument(
        "--frame-rate", type=_positive(float), default=30.0, help="frames per second for the MCAP's time stamps"
    )
    e.set_defaults(func=cmd_estimate)
    k = sub.add_parser("check", help="draw detections and poses of a folder of frames and the residual histogram")
    _estimate_args(k, "sheet to write (PNG)")
    k.add_argument("--cells", type=_positive(int), default=9, help="frames to draw (invalid ones first, up to half)")
    k.add_argument("--columns", type=_positive(int), default=3, help="frames per row")
    k.set_defaults(func=cmd_check)
    return ap


def main(argv: list[str] | None = None) -> int:
    from ilcframe.config.store import take_searchpath_args

    # hydra.searchpath=[file:///abs/dir] anywhere: --camera/--markers may then name configs of the user's dir
    args = parser().parse_args(take_searchpath_args(sys.argv[1:] if argv is None else argv))
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args))
    except IlcError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
