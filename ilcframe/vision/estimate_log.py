"""Real frames beside simulated trials: ``estimate --mcap`` writes a folder's frames and poses as one MCAP trial log.

The log is the project's trial format (:func:`ilcframe.recording.write_trial`, read back by
:func:`ilcframe.recording.reader.read_trial` and opened in Foxglove like any trial): frame k is stamped
t_k = k / frame_rate (s; a folder of image files carries no times), and

    /signal/pose      (N, 3) x, y, theta in the plate frame (m, m, rad), NaN for invalid frames
    /signal/valid     (N,) 1 / 0
    /signal/residual  (N,) RMS fit residual, m
    /camera/image     foxglove.CompressedImage: each readable frame's file bytes as they are (png / jpeg),
                      other formats re-encoded as PNG

with the frame names and the reasons of invalid frames in the summary's ``info``.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ilcframe.recording.writer import write_trial
from ilcframe.signals import CameraFrame, TrialRecord
from ilcframe.vision.check_sheet import FrameResult

_AS_IS = {".png": "png", ".jpg": "jpeg", ".jpeg": "jpeg"}


def _frame_bytes(path: Path) -> tuple[bytes, str] | None:
    fmt = _AS_IS.get(path.suffix.lower())
    if fmt is not None:
        data = path.read_bytes()
        if cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED) is not None:
            return data, fmt
        return None
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        return None
    ok, buf = cv2.imencode(".png", img)
    return (buf.tobytes(), "png") if ok else None


def estimate_record(files: list[Path], results: list[FrameResult], frame_rate_hz: float) -> TrialRecord:
    """The trial record of a folder's estimates (see the module docstring)."""
    if not frame_rate_hz > 0:
        raise ValueError(f"--frame-rate must be > 0, got {frame_rate_hz}")
    n = len(results)
    t = np.arange(n) / frame_rate_hz
    pose = np.full((n, 3), np.nan)
    valid = np.zeros(n)
    residual = np.full(n, np.nan)
    frames = []
    for k, (p, r) in enumerate(zip(files, results)):
        if r.estimate is not None:
            pose[k], residual[k], valid[k] = r.estimate.pose, r.estimate.residual, float(r.estimate.valid)
        enc = _frame_bytes(p)
        if enc is not None:
            frames.append(CameraFrame(t=float(t[k]), data=enc[0], format=enc[1], frame_id="camera"))
    ok = valid > 0
    metrics = {
        "valid_fraction": float(ok.mean()) if n else 0.0,
        "residual_median_m": float(np.median(residual[ok])) if ok.any() else float("nan"),
    }
    info = {
        "units": {"pose": "m, m, rad", "valid": "1", "residual": "m"},
        "channel_names": {"pose": ["x", "y", "theta"], "valid": ["valid"], "residual": ["residual"]},
        "frame_names": [r.name for r in results],
        "reasons": {r.name: r.reason for r in results if not r.valid},
        "frame_rate_hz": float(frame_rate_hz),
    }
    return TrialRecord(t, {"pose": pose, "valid": valid, "residual": residual}, metrics, "ok", info, frames)


def write_estimate_mcap(
    path: str | Path, files: list[Path], results: list[FrameResult], frame_rate_hz: float, source: str
) -> str:
    """Write the estimates of ``files`` as the MCAP ``path`` (trial 0); returns the file's SHA-256."""
    record = estimate_record(files, results, frame_rate_hz)
    return write_trial(path, record, 0, {"experiment": "vision.estimate", "frames": str(source)})
