"""Raster primitives shared by the scene and checkerboard renderers: sub-pixel polygon fill, the sensor's
photometric model and its noise.

Sub-pixel fill: a region of the image is drawn at ``S`` times the resolution (pixel centre u maps to
``(u + 0.5) S - 0.5``), with vertices in 8-bit fixed point (``cv2.fillPoly(..., shift=8)``), then area-averaged
back (``cv2.INTER_AREA``): each pixel gets the covered fraction of its area, quantised to 1/S² (S = 4 gives
marker centroids within about 0.01 px of the truth). ``S = 1`` uses OpenCV's anti-aliased fill.

Sensor model for a radiance image L (DN, 0..255) on pixel (u, v):

    I = G(u, v) · (g_σ * L) + n,   n ~ N(0, read² + k · G (g_σ * L)),   then rounded and clipped to 0..255
    G(u, v) = (1 + g_u û + g_v v̂) (1 − a r̂²)         û, v̂ ∈ [−1, 1] from the image centre, r̂ = 1 at the corners

with g_σ a Gaussian optical blur, a the vignetting and (g_u, g_v) a lighting gradient.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

SHIFT = 8
_ONE = 1 << SHIFT
NOISE_TABLE_SIZE = 1 << 20

Rect = tuple[int, int, int, int]  # x0, y0, width, height (px)


def gain_map(width: int, height: int, vignetting: float, gradient: Sequence[float]) -> np.ndarray:
    """The illumination × vignetting gain G, shape (height, width), float32."""
    u = (np.arange(width, dtype=np.float32) - (width - 1) / 2) / ((width - 1) / 2)
    v = (np.arange(height, dtype=np.float32) - (height - 1) / 2) / ((height - 1) / 2)
    uu, vv = np.meshgrid(u, v)
    r2 = (uu**2 + vv**2) / 2.0
    return ((1.0 + gradient[0] * uu + gradient[1] * vv) * (1.0 - vignetting * r2)).astype(np.float32)


def bbox(points: np.ndarray, pad: float, width: int, height: int) -> Rect | None:
    """Integer rect around pixel points (n, 2) padded by ``pad`` px and clipped to the image; None if outside."""
    lo = np.floor(points.min(axis=0) - pad).astype(int)
    hi = np.ceil(points.max(axis=0) + pad).astype(int) + 1
    x0, y0 = max(lo[0], 0), max(lo[1], 0)
    x1, y1 = min(hi[0], width), min(hi[1], height)
    if x1 <= x0 or y1 <= y0:
        return None
    return (int(x0), int(y0), int(x1 - x0), int(y1 - y0))


def grow(rect: Rect, pad: int, width: int, height: int) -> Rect:
    """``rect`` grown by ``pad`` px on every side, clipped to the image."""
    x0, y0 = max(rect[0] - pad, 0), max(rect[1] - pad, 0)
    x1, y1 = min(rect[0] + rect[2] + pad, width), min(rect[1] + rect[3] + pad, height)
    return (x0, y0, x1 - x0, y1 - y0)


class Layer:
    """Polygons (each (m, 2) pixel coordinates) filled with one level (DN), drawn in one call.

    Fixed-point vertices are computed once per scale; ``paint`` then moves them with fillPoly's offset.
    Polygons of one layer must not overlap (fillPoly would treat the overlap as a hole).
    """

    __slots__ = ("_fixed", "hi", "level", "lo", "polys")

    def __init__(self, polys: list[np.ndarray], level: int):
        self.polys, self.level = polys, int(level)
        allpts = np.concatenate(polys)
        self.lo, self.hi = allpts.min(axis=0), allpts.max(axis=0)
        self._fixed: dict[int, list[np.ndarray]] = {}

    def fixed(self, scale: int) -> list[np.ndarray]:
        if scale not in self._fixed:
            # pixel centre u ↦ (u + 1/2) S − 1/2; the non-AA fill rounds vertices to whole sub-pixels and fills
            # both end pixels of every span, so a further −1/2 sub-pixel makes it fill [x_l − 1/2, x_r + 1/2]
            # in expectation: symmetric, hence unbiased centroids and corners
            k = 0.5 * scale - 0.5
            self._fixed[scale] = [np.round((p * scale + k) * _ONE).astype(np.int32) for p in self.polys]
        return self._fixed[scale]

    def meets(self, rect: Rect) -> bool:
        x0, y0, w, h = rect
        return not (self.hi[0] < x0 - 1 or self.lo[0] > x0 + w or self.hi[1] < y0 - 1 or self.lo[1] > y0 + h)


def paint(under: np.ndarray, origin: tuple[int, int], layers: Sequence[Layer], scale: int) -> np.ndarray:
    """Draw ``layers`` in painter's order over the region ``under`` ((h, w) uint8, its top-left pixel at image
    coordinates ``origin``) at ``scale``× and return the new region, uint8 (h, w)."""
    h, w = under.shape
    x0, y0 = origin
    if scale == 1:
        canvas = under.copy()
        line = cv2.LINE_AA
    else:
        canvas = cv2.resize(under, (w * scale, h * scale), interpolation=cv2.INTER_NEAREST)
        line = cv2.LINE_8
    offset = (-x0 * scale * _ONE, -y0 * scale * _ONE)
    rect = (x0, y0, w, h)
    for layer in layers:
        if layer.meets(rect):
            cv2.fillPoly(canvas, layer.fixed(scale), layer.level, line, SHIFT, offset)
    if scale == 1:
        return canvas
    return cv2.resize(canvas, (w, h), interpolation=cv2.INTER_AREA)


class Sensor:
    """Blur, gain, noise and quantisation of radiance into an 8-bit frame (the model in the module docstring).

    The Gaussian noise comes from a table of NOISE_TABLE_SIZE standard normals drawn once from ``seed``; each
    region takes a contiguous slice at an offset drawn from the caller's generator, which keeps frames
    deterministic for a seed while costing a slice instead of fresh normals.
    """

    def __init__(
        self,
        width: int,
        height: int,
        blur_sigma_px: float,
        vignetting: float,
        gradient: Sequence[float],
        read_noise_dn: float,
        shot_noise_gain: float,
        seed: int,
    ):
        self.width, self.height = width, height
        self.blur_sigma = float(blur_sigma_px)
        self.read_var = float(read_noise_dn) ** 2
        self.shot_gain = float(shot_noise_gain)
        self.gain = gain_map(width, height, vignetting, gradient)
        self._std_lut = np.sqrt(self.read_var + self.shot_gain * np.arange(256, dtype=np.float32)).astype(np.float32)
        self._table = np.random.default_rng(seed).standard_normal(NOISE_TABLE_SIZE, dtype=np.float32)

    def blur_margin(self) -> int:
        """Pixels a region must extend beyond what changed so the blur sees its surroundings."""
        return int(np.ceil(3.0 * self.blur_sigma)) + 2

    def expose(self, radiance: np.ndarray, rect: Rect, rng: np.random.Generator) -> np.ndarray:
        """Radiance of ``rect`` ((h, w), DN, uint8 or float32) → the sensor's uint8 output for that rect.

        8-bit radiance is blurred in 8 bits (the noise that follows dithers the rounding); the noise std comes
        from a 256-entry table of sqrt(read² + k·I) at the integer part of the gained signal.
        """
        x0, y0, w, h = rect
        img = radiance
        if self.blur_sigma > 0:
            img = cv2.GaussianBlur(img, (0, 0), self.blur_sigma, borderType=cv2.BORDER_REPLICATE)
        img = cv2.multiply(img, self.gain[y0 : y0 + h, x0 : x0 + w], dtype=cv2.CV_32F)
        if self.read_var > 0 or self.shot_gain > 0:
            std = cv2.LUT(img.astype(np.uint8), self._std_lut)  # img >= 0 here, so the cast truncates
            noise = cv2.multiply(std, self._normals(h * w, rng).reshape(h, w))
            return cv2.add(img, noise, dtype=cv2.CV_8U)  # rounds and saturates to 0..255
        return cv2.add(img, np.zeros_like(img), dtype=cv2.CV_8U)

    def _normals(self, n: int, rng: np.random.Generator) -> np.ndarray:
        if n > self._table.size // 2:
            return rng.standard_normal(n, dtype=np.float32)
        off = int(rng.integers(0, self._table.size - n))
        return self._table[off : off + n]


def subdivide(poly: np.ndarray, step: float) -> np.ndarray:
    """Closed polygon (n, 2) with each edge split into pieces no longer than ``step``, (m, 2)."""
    n = len(poly)
    edge = poly[np.r_[1:n, 0]] - poly
    k = np.ceil(np.hypot(edge[:, 0], edge[:, 1]) / step).astype(np.intp)
    np.maximum(k, 1, out=k)
    idx = np.repeat(np.arange(n), k)
    frac = (np.arange(idx.size) - np.repeat(np.cumsum(k) - k, k)) / k[idx]
    return poly[idx] + edge[idx] * frac[:, None]


def circle(centre: np.ndarray, radius: float, n: int) -> np.ndarray:
    """n points on a circle, (n, 2), counter-clockwise."""
    a = np.arange(n) * (2 * np.pi / n)
    return centre + radius * np.c_[np.cos(a), np.sin(a)]
