"""Find the dark circular markers on the brighter object face (bright markers: in the negative image, see
:mod:`ilcframe.vision.pose`) and locate their centres to sub-pixel accuracy.

1. Candidates (full frame): every D-th pixel (D ≈ r/2.5, so a marker keeps ~15 samples) and the morphological
   black-hat ``close(I) − I`` with a square a little wider than a marker, which responds to small dark features
   only; its local maxima above a contrast threshold are the candidates.
2. Refinement (a window of half-size ≈ r + 9 px around a candidate or a predicted position): levels from order
   statistics (face = 70th, marker = 3rd percentile), the blob below their midpoint nearest the window centre,
   then the intensity-weighted centroid

       c = Σ w_i x_i / Σ w_i,   w_i = max(0, face − I_i − 1.5 σ),   over pixels within r_eff + 2 of the blob,

   where σ is the robust noise of the ring around the marker (its median absolute deviation × 1.4826).
   Anti-aliased edges carry the sub-pixel information.
3. Acceptance (a marker partly hidden by a finger or cut by the image edge must not pass): the blob area within
   ``area_tolerance`` of π r² (or of the area expected at that position: :mod:`ilcframe.vision.circle_centre`),
   its second moments those of a filled ellipse (area ≈ 4π √det Σ), and the ring r_eff + 2 … r_eff + 4 around
   it uniform face (≤ 3 % of its pixels off by more than ``ring_tolerance`` of the contrast): an occluder
   touching the marker breaks the ring.

Frames must be 8-bit: grayscale (H, W) or BGR/BGRA (H, W, 3|4), which are converted to gray.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from ilcframe.errors import IlcError
from ilcframe.vision.config import EstimatorConfig


class InvalidFrameError(IlcError, ValueError):
    """A frame cannot be used at all (not an image, empty, wrong dtype, shape or size)."""


def as_gray(image: object, size: tuple[int, int] | None = None, name: str = "frame") -> np.ndarray:
    """Validate a frame and return it as a contiguous (H, W) uint8 array.

    size: the (width, height) the camera was calibrated for, or None to accept any size.
    """
    if not isinstance(image, np.ndarray):
        raise InvalidFrameError(f"{name}: expected a numpy array (H, W) or (H, W, 3), got {type(image).__name__}")
    if image.size == 0:
        raise InvalidFrameError(f"{name}: the image is empty (shape {image.shape})")
    if image.dtype != np.uint8:
        raise InvalidFrameError(
            f"{name}: expected dtype uint8 (an 8-bit frame), got {image.dtype}; scale and convert it, "
            "e.g. (img * 255).round().astype(np.uint8) for floats in [0, 1]"
        )
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim == 3 and image.shape[2] in (3, 4):
        code = cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        image = cv2.cvtColor(np.ascontiguousarray(image), code)
    if image.ndim != 2:
        raise InvalidFrameError(f"{name}: expected shape (H, W) or (H, W, 3|4), got {image.shape}")
    if size is not None and (image.shape[1], image.shape[0]) != tuple(size):
        raise InvalidFrameError(
            f"{name}: frame is {image.shape[1]}x{image.shape[0]} px but the camera is calibrated for "
            f"{size[0]}x{size[1]}; recalibrate at this resolution or resize the frames"
        )
    return np.ascontiguousarray(image)


@dataclass(frozen=True)
class MarkerBlob:
    """A detected marker: centre (2,) px, area px², contrast (face − marker) DN."""

    centre: np.ndarray
    area_px: float
    contrast_dn: float


@lru_cache(maxsize=8)
def _grid(half: int) -> tuple[np.ndarray, np.ndarray]:
    g = np.arange(-half, half + 1, dtype=np.float32)
    return np.meshgrid(g, g)


class MarkerDetector:
    """Detects markers of expected radius ``radius_px`` with the thresholds of ``cfg``."""

    def __init__(self, radius_px: float, cfg: EstimatorConfig):
        if not radius_px >= 1.5:
            raise ValueError(f"markers appear {radius_px:.2f} px in radius; at least 1.5 px is needed to detect them")
        self.r, self.cfg = float(radius_px), cfg
        # the ring (r_eff + 4 px) of the largest accepted blob, plus 5 px for the error of the guess
        self.half = int(np.ceil(self.r * np.sqrt(1 + cfg.area_tolerance) + 4 + 5))
        self.down = max(1, round(self.r / 2.5))
        k = 2 * int(np.ceil(1.3 * self.r / self.down)) + 1  # wider than a marker, so closing fills it
        self._kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))
        self._peak_sep = max(1.0, self.r / self.down)
        kp = 2 * int(np.ceil(self._peak_sep)) + 1
        self._peak_kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (kp, kp))

    # -- candidates ------------------------------------------------------------------------------------
    def candidates(self, gray: np.ndarray) -> np.ndarray:
        """Coarse positions (k, 2) px of dark spots of about the marker's size, strongest first."""
        d = self.down
        small = gray if d == 1 else np.ascontiguousarray(gray[d // 2 :: d, d // 2 :: d])
        hat = cv2.morphologyEx(small, cv2.MORPH_BLACKHAT, self._kernel)
        peak = float(hat.max())
        if peak < 0.5 * self.cfg.min_contrast_dn:
            return np.zeros((0, 2))
        thr = max(0.5 * self.cfg.min_contrast_dn, 0.35 * peak)
        # local maxima of the response over a marker-sized neighbourhood
        peaks = cv2.bitwise_and(
            cv2.compare(hat, cv2.dilate(hat, self._peak_kernel), cv2.CMP_EQ),
            cv2.threshold(hat, thr, 255, cv2.THRESH_BINARY)[1],
        )
        found = cv2.findNonZero(peaks)
        if found is None:
            return np.zeros((0, 2))
        found = found.reshape(-1, 2)
        xs, ys = found[:, 0], found[:, 1]
        strength = hat[ys, xs].astype(float)
        order = np.argsort(-strength, kind="stable")
        picked: list[np.ndarray] = []
        for i in order:  # plateaus give neighbouring maxima of equal height: keep one per marker
            p = np.array([xs[i], ys[i]], float)
            if all(np.abs(p - q).max() > self._peak_sep for q in picked):
                picked.append(p)
                if len(picked) == self.cfg.max_candidates:
                    break
        return np.array(picked) * d + d // 2

    # -- refinement ------------------------------------------------------------------------------------
    def refine(self, gray: np.ndarray, guess: np.ndarray, expected_area: float | None = None) -> MarkerBlob | str:
        """The marker near ``guess`` (2,) px, or a string saying why none was accepted there. expected_area: the
        marker's image area there (px², from the camera and the layout), or None for π radius_px²."""
        h = self.half
        H, W = gray.shape
        c = np.asarray(guess, float)
        for _ in range(2):
            cx, cy = round(float(c[0])), round(float(c[1]))
            if not (h <= cx < W - h and h <= cy < H - h):
                return "too close to the image border"
            win = gray[cy - h : cy + h + 1, cx - h : cx + h + 1]
            flat = win.reshape(-1)
            lo_i, hi_i = int(0.03 * flat.size), int(0.70 * flat.size)
            part = np.partition(flat, (lo_i, hi_i))
            lo, hi = float(part[lo_i]), float(part[hi_i])
            if hi - lo < self.cfg.min_contrast_dn:
                return "no marker contrast"
            mask = (win < 0.5 * (hi + lo)).view(np.uint8)
            nl, labels, stats, cents = cv2.connectedComponentsWithStats(mask, connectivity=8)
            if nl <= 1:
                return "no dark blob"
            dist = np.hypot(cents[1:, 0] - h, cents[1:, 1] - h)
            lab = 1 + int(np.argmin(dist))
            blob_c = cents[lab] - h  # relative to the window centre
            r_eff = np.sqrt(stats[lab, cv2.CC_STAT_AREA] / np.pi)
            if np.abs(blob_c).max() + r_eff + 4.5 <= h:  # its ring lies inside the window
                break
            c = np.array([cx, cy], float) + blob_c  # re-centre once on the blob
        expected = np.pi * self.r**2 if expected_area is None else float(expected_area)
        return self._accept(win, labels == lab, stats[lab], blob_c, lo, np.array([cx, cy], float), expected)

    def _accept(
        self,
        win: np.ndarray,
        blob: np.ndarray,
        stat: np.ndarray,
        blob_c: np.ndarray,
        lo: float,
        origin: np.ndarray,
        expected: float,
    ) -> MarkerBlob | str:
        cfg, h = self.cfg, self.half
        x, y, w, hh, area = (int(v) for v in stat)
        if x == 0 or y == 0 or x + w == win.shape[1] or y + hh == win.shape[0]:
            return "blob larger than a marker (touches its search window)"
        if abs(area / expected - 1.0) > cfg.area_tolerance:
            return f"blob area {area} px² is not a marker's ({expected:.0f} px² ± {100 * cfg.area_tolerance:.0f} %)"
        m = cv2.moments(blob.view(np.uint8), binaryImage=True)
        det = (m["mu20"] * m["mu02"] - m["mu11"] ** 2) / m["m00"] ** 2
        ratio = area / (4 * np.pi * np.sqrt(max(det, 1e-12)))
        if not 0.85 <= ratio <= 1.15:
            return f"blob is not elliptical (area/moment ratio {ratio:.2f}): partly hidden?"
        gx, gy = _grid(h)
        r_eff = np.sqrt(area / np.pi)
        dx, dy = gx - np.float32(blob_c[0]), gy - np.float32(blob_c[1])
        d2 = dx * dx + dy * dy
        inner = d2 <= (r_eff + 2.0) ** 2
        wv = win.astype(np.float32)
        ring = wv[~inner & (d2 <= (r_eff + 4.0) ** 2)]
        half = ring.size // 2
        face = float(np.partition(ring, half)[half])
        contrast = face - lo
        if contrast < cfg.min_contrast_dn:
            return f"marker contrast {contrast:.0f} DN below min_contrast_dn"
        dev = np.abs(ring - face)
        if np.count_nonzero(dev > cfg.ring_tolerance * contrast) > 0.03 * ring.size:
            return "the ring around the marker is not uniform: occluded or at an edge"
        sigma = 1.4826 * float(np.partition(dev, half)[half])
        wgt = np.float32(face - 1.5 * sigma) - wv
        np.maximum(wgt, 0.0, out=wgt)
        wgt *= inner
        tot = float(wgt.sum())
        if tot <= 0:
            return "empty marker weights"
        centre = np.array([float((wgt * gx).sum()), float((wgt * gy).sum())]) / tot
        return MarkerBlob(origin + centre, float(area), contrast)
