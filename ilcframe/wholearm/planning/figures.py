"""Figures of a plan, like the paper's (seed 001, Figs. 5, 6, 8, 13), as PNG files next to the plan.

- ``network.png`` (Fig. 5): every subgoal of the network at its object pose (x, phi), joined to its parent;
  the chosen path from G_init to G_goal in bold with its subgoal numbers, colour = the velocity finger of the
  motion; markers by how the motion ended (contact made, slid off an edge, equilibrium boundary, simulated
  push/release).
- ``contact_states.png`` (Figs. 6, 13): the path's subgoals as a strip of rig drawings (the mechanics module's
  renderer, :func:`ilcframe.wholearm.draw.draw_scene`), contact points and normals in red, each titled
  with its number, time, and which finger is velocity-controlled (theta_V).
- ``torque_range.png`` (Fig. 8): per finger, while it is torque-controlled, its torque range (hatched), the
  trial-1 (solid red) and trial-2 (dashed) reference torques, the manipulation modes as coloured bands,
  control-mode swaps (black dashed) and manipulation-mode changes (grey dotted) as vertical lines; below,
  the desired object pose.

A failed search (``plan_failed.json``, :func:`write_failure_figures`) gets the first two, with the path to its
closest subgoal in place of the plan's. Everything draws on its own Agg canvas (no pyplot state).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ilcframe.wholearm.draw import FINGER_COLOURS, draw_scene
from ilcframe.wholearm.mechanics.layout import FINGERS, object_layout, rig_layout
from ilcframe.wholearm.mechanics.modes import ManipulationMode
from ilcframe.wholearm.mechanics.scene import scene_of
from ilcframe.wholearm.planning.features import Geometry
from ilcframe.wholearm.planning.plan_file import PlanBundle, features_from_rows

#: the band colour of each manipulation mode, by label
MODE_COLOURS = dict(zip(ManipulationMode.labels(), ("#dfeedd", "#f6d3c9", "#d6def4")))
EVENT_MARKERS = {
    "contact_made": "o",
    "slide_off": "s",
    "equilibrium_lost": "v",
    "travel": ".",
    "goal": "*",
    "dynamic": "D",
    "caging": "P",
    "init": "^",
}


def _canvas(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h))
    FigureCanvasAgg(fig)
    return fig


def network_figure(info: dict, path: Path) -> Path:
    """Fig. 5 of a plan's (or a failed search's) info: the path drawn is the plan's (the closest subgoal's)."""
    nodes = info["network"]
    fig = _canvas(7.5, 5.0)
    ax = fig.add_subplot()
    xy = np.array([[n["q"][2] * 1e3, np.rad2deg(n["q"][4])] for n in nodes])
    for n, p in zip(nodes, xy):
        if n["parent"] is not None:
            a = xy[n["parent"]]
            ax.plot(
                [a[0], p[0]], [a[1], p[1]], color=FINGER_COLOURS[n["velocity_finger"]], lw=0.6, alpha=0.45
            )
    for ev, mk in EVENT_MARKERS.items():
        sel = [i for i, n in enumerate(nodes) if n["event"] == ev]
        if sel:
            ax.plot(xy[sel, 0], xy[sel, 1], mk, ms=4, color="0.35", ls="none", label=ev)
    chain = [s["network_index"] for s in info["subgoals"]]
    for k in range(1, len(chain)):
        a, b = xy[chain[k - 1]], xy[chain[k]]
        V = 0 if info["subgoals"][k]["velocity_finger"] == "left" else 1
        ax.plot([a[0], b[0]], [a[1], b[1]], color=FINGER_COLOURS[V], lw=2.6)
    for k, i in enumerate(chain):
        ax.annotate(f"#{k + 1}", xy[i], textcoords="offset points", xytext=(4, 4), fontsize=8, weight="bold")
    goal = info["goal_pose"]
    ax.plot(goal[0] * 1e3, np.rad2deg(goal[2]), "x", color="k", ms=10, mew=2, label="G_goal")
    for V in (0, 1):
        ax.plot([], [], color=FINGER_COLOURS[V], lw=2.6, label=f"theta_V = {FINGERS[V]}")
    s = info["search"]
    what = "no plan, the path to the closest subgoal in bold; " if info.get("failed") else ""
    ax.set_title(
        f"subgoal network: {what}{s['subgoals']} subgoals, {s['contact_states']} contact states "
        f"(seed {info['seed']})",
        fontsize=10,
    )
    ax.set_xlabel("object x [mm]")
    ax.set_ylabel("object orientation [deg]")
    ax.legend(fontsize=7, ncol=2, loc="best", framealpha=0.85)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


def contact_states_figure(info: dict, path: Path) -> Path:
    """The path's contact states; for a failed search, the path to its closest subgoal."""
    rig, obj = rig_layout(info["rig_config"]), object_layout(info["object_config"])
    geo = Geometry(rig, obj)
    subs = info["subgoals"]
    cols = min(len(subs), 4)
    rows = int(np.ceil(len(subs) / cols))
    fig = _canvas(3.3 * cols, 3.0 * rows)
    for k, s in enumerate(subs):
        q = np.asarray(s["q"], dtype=float)
        ax = fig.add_subplot(rows, cols, k + 1)
        nxt = subs[k + 1]["velocity_finger"] if k + 1 < len(subs) else s["velocity_finger"]
        modes = ["theta_V" if f == nxt else "tau_T" for f in FINGERS]
        contacts = geo.contacts_at(features_from_rows(s["touching_features"]), q)
        draw_scene(ax, scene_of(rig, obj, q[:2], q[2:]), contacts, modes=modes)
        when = f"t = {s['time_s']:.2f} s" if "time_s" in s else f"goal distance {s['goal_distance']:.2f}"
        ax.set_title(f"#{k + 1}  {when}  ({s['event']})\nV: {nxt}", fontsize=8)
        ax.tick_params(labelsize=6)
        ax.set_xlabel("")
        ax.set_ylabel("")
    end = "the closest subgoal (no plan)" if info.get("failed") else "G_goal"
    fig.suptitle(f"contact states from G_init (#1) to {end} (#{len(subs)}): {info['task']['name']}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def _bands(ax, t: np.ndarray, names: np.ndarray, mask: np.ndarray) -> None:
    i = 0
    while i < len(t):
        j = i
        while j + 1 < len(t) and names[j + 1] == names[i] and mask[j + 1] == mask[i]:
            j += 1
        if mask[i]:
            ax.axvspan(t[i], t[min(j + 1, len(t) - 1)], color=MODE_COLOURS[names[i]], lw=0, zorder=0)
        i = j + 1


def torque_range_figure(bundle: PlanBundle, path: Path) -> Path:
    plan = bundle.plan
    t = plan.t
    names = plan.mode_names()
    fig = _canvas(9.0, 8.0)
    axes = [fig.add_subplot(3, 1, k + 1) for k in range(3)]
    mode_changes = t[1:][plan.manipulation_mode[1:] != plan.manipulation_mode[:-1]]
    for f in (0, 1):
        ax = axes[f]
        on = plan.torque_finger == f
        _bands(ax, t, names, on)
        lo = np.where(on, plan.tau_range[:, 0], np.nan)
        hi = np.where(on, plan.tau_range[:, 1], np.nan)
        ax.fill_between(
            t,
            lo,
            hi,
            where=np.isfinite(lo),
            facecolor="none",
            edgecolor="0.4",
            hatch="////",
            lw=0.5,
            label="torque range",
        )
        ax.plot(t, lo, color="0.3", lw=0.8)
        ax.plot(t, hi, color="0.3", lw=0.8)
        ax.plot(t, np.where(on, plan.tau_trial1, np.nan), color="tab:red", lw=1.6, label="reference, trial 1")
        ax.plot(t, np.where(on, plan.tau_trial2, np.nan), color="tab:red", lw=1.0, ls="--", label="trial 2")
        for ts in plan.switch_times:
            ax.axvline(ts, color="k", ls="--", lw=0.9)
        for ts in mode_changes:
            ax.axvline(ts, color="0.5", ls=":", lw=0.9)
        vals = np.r_[plan.tau_trial1[on], plan.tau_trial2[on], lo[np.isfinite(lo)], hi[np.isfinite(hi)]]
        if vals.size:
            pad = 0.15 * max(np.ptp(np.clip(vals, -2.5, 2.5)), 0.2)
            ax.set_ylim(np.clip(vals, -2.5, 2.5).min() - pad, np.clip(vals, -2.5, 2.5).max() + pad)
        ax.set_ylabel(f"{FINGERS[f]} torque [N m]")
        ax.set_title(
            f"{FINGERS[f]} finger while torque-controlled (range clipped to +-2.5 N m for display)",
            fontsize=9,
        )
    for m, c in MODE_COLOURS.items():
        axes[0].axvspan(np.nan, np.nan, color=c, label=m)
    axes[0].legend(fontsize=7, ncol=3, loc="upper right")
    ax = axes[2]
    ax.plot(t, plan.object_pose[:, 0] * 1e3, label="x [mm]")
    ax.plot(t, plan.object_pose[:, 1] * 1e3, label="y [mm]")
    ax2 = ax.twinx()
    ax2.plot(t, np.rad2deg(plan.object_pose[:, 2]), color="tab:green", label="phi [deg]")
    ax2.set_ylabel("orientation [deg]")
    for ts in plan.switch_times:
        ax.axvline(ts, color="k", ls="--", lw=0.9)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position [mm]")
    ax.set_title(
        "desired object pose; V = "
        + " -> ".join(
            FINGERS[int(v)]
            for v in plan.velocity_finger[np.r_[0, np.flatnonzero(np.diff(plan.velocity_finger)) + 1]]
        ),
        fontsize=9,
    )
    ax.legend(fontsize=7, loc="upper left")
    ax2.legend(fontsize=7, loc="upper right")
    for a in axes:
        a.set_xlim(t[0], t[-1])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def write_failure_figures(info: dict, out_dir: str | Path) -> list[Path]:
    """A failed search's network and the contact states on the path to its closest subgoal."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [network_figure(info, out / "network.png"), contact_states_figure(info, out / "contact_states.png")]


def write_figures(bundle: PlanBundle, out_dir: str | Path) -> list[Path]:
    """Write the three figures into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [
        network_figure(bundle.info, out / "network.png"),
        contact_states_figure(bundle.info, out / "contact_states.png"),
        torque_range_figure(bundle, out / "torque_range.png"),
    ]
