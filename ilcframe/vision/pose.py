"""Object pose (x, y, theta) from the three marker centres in one frame (SPEC §1).

Marker image centres are undistorted with the *calibrated* intrinsics and back-projected onto the marker face
plane z = h of the plate (:meth:`PinholeCamera.backproject_to_plane`), giving plate points q_i. The pose is the
least-squares proper rigid map of the layout p_i onto them (2-D Kabsch, closed form):

    min_{θ, t} Σ_i |R(θ) p_i + t − q_i|²,   p̃ = p − p̄, q̃ = q − q̄
    θ = atan2( Σ p̃_x q̃_y − p̃_y q̃_x ,  Σ p̃_x q̃_x + p̃_y q̃_y ),   t = q̄ − R(θ) p̄
    residual = sqrt( (1/3) Σ_i |R p_i + t − q_i|² )

Identity: the layout is a scalene triangle whose wrong assignments misfit by millimetres
(:meth:`MarkerLayout.identity_margin`), so every assignment of the detected blobs to the markers is fitted and the
best kept — which fixes theta over the full circle. A frame is valid only when three markers are accepted, the best
residual is at most ``max_residual_m`` and no other assignment comes within twice that.

Perspective (``perspective_correction``, on for real frames): blob areas are checked against the size expected
at each position, and the fit is redone with the bias of the projected circles' centroids removed
(:mod:`ilcframe.vision.circle_centre`).

Search: with a hint (the last pose) the markers are refined in windows around their predicted positions; if that
fails the whole frame is searched.

Polarity: the detector looks for markers darker than their surroundings; bright markers (white or retro-reflective
dots) are found in the negative image 255 − I. With ``polarity: auto`` a frame is searched in the polarity of the
last valid frame first (dark at the start) and, when that gives no valid pose, in the other: the three markers of
one object share their polarity, so the frame's contrast around the candidates decides, not a flag.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass, field

import cv2
import numpy as np

from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.circle_centre import centroid_bias_px, expected_area_px
from ilcframe.vision.config import EstimatorConfig
from ilcframe.vision.detect import MarkerBlob, MarkerDetector, as_gray
from ilcframe.vision.scene import MarkerLayout, transform_points

_PERMS = np.array(list(itertools.permutations(range(3))))


def rigid_fit(p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares proper rigid fits of layout p (3, 2) onto point sets q (m, 3, 2).

    Returns poses (m, 3) as (x, y, theta) with theta in (−π, π], and RMS residuals (m,) in q's unit.
    """
    q = np.asarray(q, float)
    pbar, qbar = p.mean(axis=0), q.mean(axis=1)
    pc, qc = p - pbar, q - qbar[:, None, :]
    s = np.sum(pc[:, 0] * qc[..., 1] - pc[:, 1] * qc[..., 0], axis=1)
    c = np.sum(pc[:, 0] * qc[..., 0] + pc[:, 1] * qc[..., 1], axis=1)
    th = np.arctan2(s, c)
    cos, sin = np.cos(th), np.sin(th)
    rp_x = cos[:, None] * p[:, 0] - sin[:, None] * p[:, 1]
    rp_y = sin[:, None] * p[:, 0] + cos[:, None] * p[:, 1]
    tx = qbar[:, 0] - (cos * pbar[0] - sin * pbar[1])
    ty = qbar[:, 1] - (sin * pbar[0] + cos * pbar[1])
    rx = rp_x + tx[:, None] - q[..., 0]
    ry = rp_y + ty[:, None] - q[..., 1]
    res = np.sqrt(np.mean(rx * rx + ry * ry, axis=1))
    return np.stack([tx, ty, th], axis=1), res


@dataclass(frozen=True)
class PoseEstimate:
    """One frame's estimate. pose (3,) x, y, theta (NaN when not valid); residual m; markers_px (3, 2) the
    marker centres in layout order (NaN where unknown); reason says why a frame is invalid ("" when valid);
    polarity the one the markers were searched in; blobs_px (k, 2) the markers found in an invalid frame."""

    pose: np.ndarray
    residual: float
    valid: bool
    reason: str = ""
    markers_px: np.ndarray = field(default_factory=lambda: np.full((3, 2), np.nan))
    n_found: int = 0
    used_roi: bool = False
    polarity: str = ""
    blobs_px: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


def _invalid(
    reason: str, n_found: int = 0, residual: float = np.nan, used_roi: bool = False, blobs: object = None
) -> PoseEstimate:
    b = np.zeros((0, 2)) if blobs is None else np.asarray(blobs, float).reshape(-1, 2)
    return PoseEstimate(np.full(3, np.nan), residual, False, reason, np.full((3, 2), np.nan), n_found, used_roi, "", b)


class PoseEstimator:
    """Marker detection + back-projection + rigid fit with a calibrated camera.

    camera: intrinsics from calibration and the plate pose (from a reference view or the config), never the
    renderer's ground truth. layout: the marker layout (its ``polarity``). cfg: thresholds.

    With ``polarity: auto`` the estimator remembers the polarity of the last valid frame and searches it first;
    the result of a frame does not depend on that order unless the frame would be valid in both polarities.
    """

    def __init__(self, camera: PinholeCamera, layout: MarkerLayout, cfg: EstimatorConfig):
        self.camera, self.layout, self.cfg = camera, layout, cfg
        self.radius_px = layout.radius * camera.pixels_per_metre(layout.face_height)
        self.detector = MarkerDetector(self.radius_px, cfg)
        self._polarities = ["dark", "bright"] if layout.polarity == "auto" else [layout.polarity]

    def estimate(self, image: np.ndarray, hint: np.ndarray | None = None) -> PoseEstimate:
        """Pose of the object in ``image`` ((H, W) or (H, W, 3) uint8). hint: (3,) a recent pose, or None.

        Raises InvalidFrameError for frames that are not usable images; returns an invalid estimate (with the
        reason) when the markers are not all found or do not fit the layout.
        """
        gray = as_gray(image, self.camera.size)
        views: dict[str, np.ndarray] = {}
        first = self._polarities[0]
        if hint is not None and self.cfg.use_roi and np.all(np.isfinite(hint)):
            est = self._around(self._view(gray, first, views), np.asarray(hint, float))
            if est.valid:
                return dataclasses.replace(est, polarity=first)
        tried = []
        for pol in self._polarities:
            est = dataclasses.replace(self._search(self._view(gray, pol, views)), polarity=pol)
            if est.valid:
                if pol != first:  # auto: the next frame starts with this polarity
                    self._polarities.remove(pol)
                    self._polarities.insert(0, pol)
                return est
            tried.append(est)
        if len(tried) == 1:
            return tried[0]
        best = max(tried, key=lambda e: e.n_found)  # the first polarity on a tie
        return dataclasses.replace(best, reason=f"{best.reason} (searched for dark and bright markers)")

    @staticmethod
    def _view(gray: np.ndarray, polarity: str, cache: dict[str, np.ndarray]) -> np.ndarray:
        """The frame in which the markers are dark: ``gray`` itself, or its negative for bright markers."""
        if polarity not in cache:
            cache[polarity] = gray if polarity == "dark" else cv2.bitwise_not(gray)
        return cache[polarity]

    def _areas(self, px: np.ndarray) -> list[float | None]:
        """Expected marker areas (px²) at pixels (n, 2), or None each without perspective correction."""
        if not self.cfg.perspective_correction or len(px) == 0:
            return [None] * len(px)
        lay = self.layout
        return list(expected_area_px(self.camera, np.asarray(px, float), lay.radius, lay.face_height))

    def _corrected(self, px: np.ndarray, pose: np.ndarray, res: float) -> tuple[np.ndarray, float]:
        """The fit again with the perspective bias of the circle centres removed (when configured)."""
        if not self.cfg.perspective_correction:
            return pose, res
        lay, cam = self.layout, self.camera
        delta = centroid_bias_px(cam, transform_points(lay.positions_obj, pose), lay.radius, lay.face_height)
        q = cam.backproject_to_plane(px - delta, lay.face_height)
        poses, r = rigid_fit(lay.positions_obj, q[None])
        return poses[0], float(r[0])

    def _around(self, gray: np.ndarray, hint: np.ndarray) -> PoseEstimate:
        lay = self.layout
        guess = self.camera.project_at_height(transform_points(lay.positions_obj, hint), lay.face_height)
        blobs = [self.detector.refine(gray, g, a) for g, a in zip(guess, self._areas(guess))]
        if not all(isinstance(b, MarkerBlob) for b in blobs):
            return _invalid("not all markers near the hint", used_roi=True)
        px = np.array([b.centre for b in blobs])  # type: ignore[union-attr]
        q = self.camera.backproject_to_plane(px, lay.face_height)
        poses, res = rigid_fit(lay.positions_obj, q[None])
        pose, r = self._corrected(px, poses[0], float(res[0]))
        if r > self.cfg.max_residual_m:
            return _invalid("residual too large near the hint", 3, r, True)
        return PoseEstimate(pose, r, True, "", px, 3, True)

    def _search(self, gray: np.ndarray) -> PoseEstimate:
        lay, cfg = self.layout, self.cfg
        found: list[np.ndarray] = []
        reasons: list[str] = []
        cands = self.detector.candidates(gray)
        for g, a in zip(cands, self._areas(cands)):
            b = self.detector.refine(gray, g, a)
            if isinstance(b, str):
                reasons.append(b)
            elif all(np.hypot(*(b.centre - f)) > self.radius_px for f in found):
                found.append(b.centre)
        if len(found) < 3:
            why = f"; rejected: {sorted(set(reasons))}" if reasons else ""
            return _invalid(f"marker lost: found {len(found)} of 3 markers{why}", len(found), blobs=found)
        px = np.array(found)
        q = self.camera.backproject_to_plane(px, lay.face_height)
        triples = np.array(list(itertools.combinations(range(len(px)), 3)))
        assign = triples[:, _PERMS].reshape(-1, 3)  # every ordered triple: detected index for marker 0, 1, 2
        poses, res = rigid_fit(lay.positions_obj, q[assign])
        order = np.argsort(res)
        best = order[0]
        if res[best] > cfg.max_residual_m:
            return _invalid(
                f"markers do not fit the layout: residual {res[best] * 1e3:.2f} mm", len(px), float(res[best]), blobs=px
            )
        if len(order) > 1 and res[order[1]] < 2 * cfg.max_residual_m:
            return _invalid("ambiguous marker assignment", len(px), float(res[best]), blobs=px)
        pose, r = self._corrected(px[assign[best]], poses[best], float(res[best]))
        if r > cfg.max_residual_m:
            return _invalid(f"markers do not fit the layout: residual {r * 1e3:.2f} mm", len(px), r, blobs=px)
        return PoseEstimate(pose, r, True, "", px[assign[best]], len(px), False)
