"""Render what the camera sees of the whole-arm rig (SPEC §1): plate, palm, object with its three markers, fingers.

Painter's order: plate (uniform), palm polygons (z = palm_height), the object face with its markers
(z = markers.face_height), the finger links on top (z = finger_height: they occlude the object). Every outline is
projected through the true :class:`~ilcframe.vision.camera_model.PinholeCamera` with its edges subdivided so lens
distortion bends them; marker discs are equal-area polygons.

Motion blur: the frame integrates the object over the exposure T centred on the capture instant,

    L = (1/n) Σ_j L(pose + s_j · twist),   s_j = ((j + 1/2)/n − 1/2) T,   n = ceil(travel_px / step_px)

so a frame's markers are centred on the mid-exposure pose. The fingers are drawn at the capture instant.

Only what moves is redrawn: the plate and palm are rendered and exposed once (their noise is then a fixed
pattern), and each frame re-renders and re-exposes only the rects around the object and the finger links, with
fresh noise there (``full_frame_noise`` re-exposes the whole frame instead). Regions around the markers are drawn
``supersample``× for sub-pixel accuracy (see :mod:`ilcframe.vision.raster`).
"""

from __future__ import annotations

import math

import numpy as np

from ilcframe.vision.camera_model import PinholeCamera
from ilcframe.vision.config import RenderConfig
from ilcframe.vision.raster import Layer, Rect, Sensor, bbox, circle, grow, paint, subdivide
from ilcframe.vision.scene import SceneGeometry


def _dn(level: float) -> int:
    return round(255 * level)


def _paste(dst: np.ndarray, rect: Rect, outer: Rect, src: np.ndarray) -> None:
    """Write the ``rect`` part of ``src`` (which covers ``outer``) into ``dst``."""
    x0, y0, w, h = rect
    ox, oy = x0 - outer[0], y0 - outer[1]
    dst[y0 : y0 + h, x0 : x0 + w] = src[oy : oy + h, ox : ox + w]


class Renderer:
    """Renders :class:`SceneGeometry` into (H, W) uint8 grayscale frames, deterministic for (seed, rng)."""

    def __init__(self, camera: PinholeCamera, cfg: RenderConfig, seed: int = 0):
        self.camera, self.cfg = camera, cfg
        self.width, self.height = camera.size
        self.sensor = Sensor(
            self.width,
            self.height,
            cfg.blur_sigma_px,
            cfg.vignetting,
            cfg.gradient,
            cfg.read_noise_dn,
            cfg.shot_noise_gain,
            seed,
        )
        self._bg_rng = np.random.default_rng([seed, 1])
        self._palm_key: bytes | None = None
        self._radiance: np.ndarray = np.empty(0)
        self._exposed: np.ndarray = np.empty(0)
        self._px_per_m = camera.pixels_per_metre(0.0)
        # equal-area polygon for a circle (a regular n-gon inscribed in radius r has area n r² sin(2π/n) / 2)
        n = cfg.circle_vertices
        self._circle_scale = float(np.sqrt(2 * np.pi / (n * np.sin(2 * np.pi / n))))
        self._unit_circle = circle(np.zeros(2), 1.0, n)
        self._object_key: bytes | None = None
        self._object = np.empty((0, 2))
        self._n_outline = 0
        self._r_max = 0.0

    # -- static background -------------------------------------------------------------------------------
    def _background(self, palm: list[np.ndarray]) -> None:
        key = b"".join(p.tobytes() for p in palm) + bytes(len(palm))
        if key == self._palm_key:
            return
        full: Rect = (0, 0, self.width, self.height)
        plate = np.full((self.height, self.width), _dn(self.cfg.plate_level), np.uint8)
        layers = [Layer([self._project_poly(p, self.cfg.palm_height_m)], _dn(self.cfg.palm_level)) for p in palm]
        self._radiance = paint(plate, (0, 0), layers, self.cfg.body_supersample) if layers else plate
        self._exposed = self.sensor.expose(self._radiance, full, self._bg_rng)
        self._palm_key = key

    def _project_poly(self, poly_xy: np.ndarray, height: float) -> np.ndarray:
        step = self.cfg.edge_step_px / self._px_per_m
        return self.camera.project_at_height(subdivide(poly_xy, step), height)

    # -- per frame ---------------------------------------------------------------------------------------
    def blur_samples(self, scene: SceneGeometry, exposure_s: float) -> int:
        """Number of exposure sub-samples for the object's travel during ``exposure_s``."""
        if exposure_s <= 0:
            return 1
        self._object_points(scene)  # refreshes the cached extent r_max
        vx, vy, w = (float(v) for v in scene.object_twist)
        travel_px = (math.hypot(vx, vy) + abs(w) * self._r_max) * exposure_s * self._px_per_m
        n = math.ceil(travel_px / self.cfg.motion_blur_step_px)
        return min(max(n, 1), self.cfg.motion_blur_max_samples)

    def _object_points(self, scene: SceneGeometry) -> np.ndarray:
        """The object's outline (subdivided) followed by its three marker discs, object frame, (m + 3k, 2).

        Cached per object and layout: subdivision commutes with the pose. The non-AA fill covers half a
        sub-pixel beyond an outline, so the discs are drawn that much smaller.
        """
        mk = scene.markers
        key = scene.object_vertices_obj.tobytes() + mk.positions_obj.tobytes() + np.float64(mk.radius).tobytes()
        if key != self._object_key:
            v = scene.object_vertices_obj
            outline = subdivide(v, self.cfg.edge_step_px / self._px_per_m)
            r_draw = mk.radius * self._circle_scale - 0.5 / (self.cfg.supersample * self._px_per_m)
            discs = (mk.positions_obj[:, None, :] + r_draw * self._unit_circle).reshape(-1, 2)
            self._object = np.concatenate([outline, discs])
            self._n_outline = len(outline)
            self._r_max = float(np.max(np.linalg.norm(v, axis=1)))
            self._object_key = key
        return self._object

    def _project_frame(self, scene: SceneGeometry, offsets: np.ndarray) -> tuple[list[list[Layer]], list[Rect]]:
        """Project one frame's outlines in one call. Returns, per exposure sub-pose, the layers in painter's
        order (object, markers, fingers), and the rects around the markers that are drawn supersampled."""
        cfg, mk = self.cfg, scene.markers
        obj = self._object_points(scene)
        step = cfg.edge_step_px / self._px_per_m
        links = [subdivide(p, step) for p in scene.finger_links]
        n, m = len(offsets), len(obj)
        poses = scene.object_pose + offsets[:, None] * scene.object_twist
        c, s_ = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        moved = np.empty((n, m, 2))  # R(theta_j) p + (x_j, y_j) for every sub-pose j
        moved[..., 0] = c[:, None] * obj[:, 0] - s_[:, None] * obj[:, 1] + poses[:, :1]
        moved[..., 1] = s_[:, None] * obj[:, 0] + c[:, None] * obj[:, 1] + poses[:, 1:2]
        xy = np.concatenate([moved.reshape(-1, 2), *links]) if links else moved.reshape(-1, 2)
        z = np.full(len(xy), cfg.finger_height_m)
        z[: n * m] = mk.face_height
        uv = self.camera.project(np.column_stack([xy, z]))
        k, no = cfg.circle_vertices, self._n_outline
        fingers, start = [], n * m
        for link in links:
            fingers.append(Layer([uv[start : start + len(link)]], _dn(cfg.finger_level)))
            start += len(link)
        obj_uv = uv[: n * m].reshape(n, m, 2)
        discs = obj_uv[:, no:].reshape(n, 3, k, 2)
        frames = [
            [Layer([obj_uv[j, :no]], _dn(cfg.object_level)), Layer(list(discs[j]), _dn(cfg.marker_level)), *fingers]
            for j in range(n)
        ]
        lo = discs.min(axis=(0, 2)) - 2.0  # (3, 2): each marker over the whole exposure, 2 px around
        hi = discs.max(axis=(0, 2)) + 2.0
        tiles = [bbox(np.array([lo[i], hi[i]]), 0.0, self.width, self.height) for i in range(3)]
        return frames, [t for t in tiles if t is not None]

    def render(self, scene: SceneGeometry, rng: np.random.Generator, exposure_s: float = 0.0) -> np.ndarray:
        """The frame for ``scene`` (object pose at mid-exposure), (H, W) uint8."""
        self._background(scene.palm)
        n = self.blur_samples(scene, exposure_s)
        frames, tiles = self._project_frame(scene, ((np.arange(n) + 0.5) / n - 0.5) * exposure_s)

        # rects of the pixels that change (bodies + blur spill); each is composed and exposed with one more
        # margin around it so the blur there sees the true surroundings, and only the rect is written back
        m = self.sensor.blur_margin()
        W, H = self.width, self.height
        bodies = [frames[0][0], *frames[0][2:]]
        lo = np.min([f[0].lo for f in frames], axis=0)
        hi = np.max([f[0].hi for f in frames], axis=0)
        rects = [bbox(np.array([lo, hi]), m, W, H)] + [bbox(np.array([b.lo, b.hi]), m, W, H) for b in bodies[1:]]
        rects = [r for r in rects if r is not None]

        if self.cfg.full_frame_noise:
            radiance = self._radiance.astype(np.float32)
            for r in rects:
                outer = grow(r, m, W, H)
                _paste(radiance, r, outer, self._compose(outer, frames, tiles))
            return self.sensor.expose(radiance, (0, 0, W, H), rng)
        frame = self._exposed.copy()
        for r in rects:
            outer = grow(r, m, W, H)
            _paste(frame, r, outer, self.sensor.expose(self._compose(outer, frames, tiles), outer, rng))
        return frame

    def _compose(self, rect: Rect, frames: list[list[Layer]], tiles: list[Rect]) -> np.ndarray:
        """Radiance of ``rect`` averaged over the exposure sub-poses, (h, w) uint8 or float32.

        The bodies are drawn at ``body_supersample``; each marker tile is then redrawn from that canvas at
        ``supersample`` with the marker and any finger over it (the object face under a tile is already there).
        """
        x0, y0, w, h = rect
        inside = []
        for t in tiles:  # the part of each marker tile inside this rect, in rect coordinates
            tx0, ty0 = max(t[0], x0), max(t[1], y0)
            tx1, ty1 = min(t[0] + t[2], x0 + w), min(t[1] + t[3], y0 + h)
            if tx1 > tx0 and ty1 > ty0:
                inside.append((tx0 - x0, ty0 - y0, tx1 - tx0, ty1 - ty0))
        base = self._radiance[y0 : y0 + h, x0 : x0 + w]
        acc = None
        for obj, markers, *fingers in frames:
            canvas = paint(base, (x0, y0), [obj, *fingers], self.cfg.body_supersample)
            if not inside:  # the markers are outside the image: draw them plainly
                canvas = paint(canvas, (x0, y0), [markers, *fingers], self.cfg.body_supersample)
            for tx, ty, tw, th in inside:
                sub = canvas[ty : ty + th, tx : tx + tw]
                sub[:] = paint(sub, (x0 + tx, y0 + ty), [markers, *fingers], self.cfg.supersample)
            if len(frames) == 1:
                return canvas
            acc = canvas.astype(np.float32) if acc is None else acc + canvas
        return acc / len(frames)

    def marker_pixels(self, scene: SceneGeometry) -> np.ndarray:
        """Ground-truth image positions of the marker centres (3, 2) (for tests and diagnostics)."""
        return self.camera.project_at_height(scene.marker_centres(), scene.markers.face_height)
