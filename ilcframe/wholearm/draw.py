"""Drawing a whole-arm rig configuration (SPEC §1 "Rig"): palm, finger links, object, contacts, normals, forces.

Used by the docs, the planner's contact-state strips and the notebooks. Works from a
:class:`~ilcframe.wholearm.mechanics.scene.Scene` (from ``rig.scene()`` or ``scene_of``) and any contacts with
``point`` (2,) and ``normal`` (2,) attributes (model :class:`Contact` or Pymunk :class:`RigContact`); force arrows
come from the contacts' ``force`` (Pymunk) or from an explicit ``forces`` (n,) array (e.g. eq. 2's f_n).
The arrow of a contact force starts at the contact point and points along the normal into the object, with length
``force_scale`` metres per newton. :func:`render_png` draws on its own Agg canvas (no pyplot state, no display),
so it leaves a notebook's backend alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from ilcframe.wholearm.mechanics.layout import FINGERS
from ilcframe.wholearm.mechanics.scene import Scene

FINGER_COLOURS = ("tab:blue", "tab:orange")


def draw_scene(
    ax: Axes,
    scene: Scene,
    contacts: Sequence[Any] = (),
    forces: np.ndarray | None = None,
    force_scale: float = 0.01,
    normal_length: float = 0.015,
    marker_radius: float = 0.005,
    modes: Sequence[object] | None = None,
    title: str | None = None,
) -> Axes:
    """Draw ``scene`` on ``ax``; contact points (dots), normals (thin lines), forces (arrows). Returns ``ax``."""
    for name, poly in zip(scene.environment_names, scene.environment):
        ax.add_patch(Polygon(poly, closed=True, fc="0.75", ec="0.35", lw=1.0, label=name))
    for f, poly in enumerate(scene.fingers):
        label = FINGERS[f] + (f" ({modes[f]})" if modes else "")
        ax.add_patch(Polygon(poly, closed=True, fc=FINGER_COLOURS[f], ec="k", lw=0.8, alpha=0.55, label=label))
        ax.plot(*scene.joints[f], "o", color="k", ms=4)
    ax.add_patch(Polygon(scene.object, closed=True, fc="tab:green", ec="k", lw=1.0, alpha=0.45, label="object"))
    ax.plot(*scene.com, "+", color="k", ms=8)
    for m in scene.markers:
        ax.add_patch(Circle(m, marker_radius, fc="w", ec="k", lw=0.6))
    for i, c in enumerate(contacts):
        p, n = np.asarray(c.point), np.asarray(c.normal)
        ax.plot(*p, "o", color="tab:red", ms=3.5, zorder=5)
        ax.plot([p[0], p[0] + normal_length * n[0]], [p[1], p[1] + normal_length * n[1]], color="tab:red", lw=0.8)
        f = forces[i] if forces is not None else getattr(c, "force", None)
        if f is not None and np.isfinite(f) and f > 0:
            d = force_scale * f * n
            ax.annotate(
                "",
                xy=(p[0] + d[0], p[1] + d[1]),
                xytext=(p[0], p[1]),
                arrowprops=dict(arrowstyle="->", color="tab:purple", lw=1.4),
                zorder=6,
            )
    pts = np.vstack([scene.object, *scene.fingers, *scene.environment])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.1 * float(np.max(hi - lo))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    return ax


def render_png(path: str | Path, scene: Scene, contacts: Sequence[Any] = (), dpi: int = 120, **kw: Any) -> Path:
    """Write a PNG of ``scene`` (see :func:`draw_scene` for ``kw``) to ``path``; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(5.0, 4.2))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw_scene(ax, scene, contacts, **kw)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return path
