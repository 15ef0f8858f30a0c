"""A seeded generator of planner tasks on objects that are not the paper's hexagons.

Objects: convex polygons of 4-8 vertices (the convex hull of points drawn on a perturbed circle; redrawn until
the hull keeps every point and no interior angle exceeds 165 deg), scaled to 80-120 mm across (the largest
vertex distance), 0.2-0.5 kg of uniform density, three 5 mm markers inside (on the polygon shrunk to 45 % about
its centroid, at three different vertices of it, so the layout is asymmetric and at least the marker radius from
every edge for these sizes). Vertices are given about the centroid, counter-clockwise (m).

Tasks, each on a statically stable resting edge (the centre of mass above the edge's interior):

- ``tilt``: on the default rig (``two_finger``), from resting on the edge to the same edge turned by 8-15 deg about
  one of its two floor vertices (either sign: counter-clockwise about the first, clockwise about the second
  vertex), with at least one control-mode swap; both grasps ``auto``: the goal where the links hold the tilted
  object nearest x = 0, the start where they hold it resting nearest the goal
  (:mod:`ilcframe.wholearm.planning.grasp_choice`);
- ``roll``: on the stop rig (``two_finger_stop_left``, stop face at x = -0.02 m), from resting on the edge with
  the previous edge 0.6 mm right of the stop's top corner, to resting on the previous edge with the edge before
  it against that corner (a counter-clockwise roll about the edge's first vertex, as ``asym_hexagon_roll``).

A draw whose G_init no placement on the rig holds (the grasp scan shows it) is redrawn and counted
(:attr:`RandomSuite.redrawn`); a goal that no placement holds is kept: the planner reports it as the reason of
its failure. :func:`draw_suite` returns the tasks (task config, object section, rig name) for
:func:`ilcframe.wholearm.planning.planner.plan_task`; ``python -m ilcframe.bench planner --suite random`` plans
them and reports, for each failure, the planner's diagnosis.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq
from scipy.spatial import ConvexHull

from ilcframe.wholearm.mechanics.geometry import centroid, rot
from ilcframe.wholearm.mechanics.grasp import resting_pose
from ilcframe.wholearm.mechanics.layout import ObjectConfig, object_layout
from ilcframe.wholearm.planning.config import GoalConfig, GraspConfig, TaskConfig

TILT_RIG = "two_finger"
ROLL_RIG = "two_finger_stop_left"
#: the stop's top corner on ROLL_RIG (m)
STOP_CORNER = np.array([-0.02, 0.01])
MARKER_RADIUS_M = 0.005
START_GAP_M = 6e-4


@dataclass(frozen=True)
class RandomTask:
    """One generated task: its kind ("tilt" / "roll"), the task config, the object section, the rig's name."""

    kind: str
    task: TaskConfig
    object_section: dict[str, Any]
    rig: str


def random_polygon(rng: np.random.Generator) -> np.ndarray:
    """(n, 2) convex CCW vertices about the centroid, n in 4..8, 80-120 mm across (module docstring)."""
    while True:
        n = int(rng.integers(4, 9))
        ang = np.sort(rng.uniform(0, 2 * np.pi, n))
        pts = np.c_[np.cos(ang), np.sin(ang)] * rng.uniform(0.7, 1.0, n)[:, None]
        hull = ConvexHull(pts)
        if len(hull.vertices) != n:
            continue
        v = pts[hull.vertices]  # scipy gives 2-D hull vertices counter-clockwise
        e_in, e_out = v - np.roll(v, 1, axis=0), np.roll(v, -1, axis=0) - v
        cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
        turn = np.arctan2(cross, np.einsum("ij,ij->i", e_in, e_out))
        if np.rad2deg(np.pi - turn).max() > 165.0 or np.linalg.norm(e_out, axis=1).min() < 0.15:
            continue
        across = max(np.linalg.norm(a - b) for a in v for b in v)
        v = v * rng.uniform(0.080, 0.120) / across
        return v - centroid(v)


def object_section(rng: np.random.Generator, name: str) -> dict[str, Any]:
    """An object config (conf/object layout) for a random polygon."""
    v = random_polygon(rng)
    inner = 0.45 * v
    picks = sorted(rng.choice(len(v), size=3, replace=False).tolist())
    return {
        "name": name,
        "vertices_m": v.round(6).tolist(),
        "mass_kg": round(float(rng.uniform(0.2, 0.5)), 4),
        "com_m": None,
        "inertia_kgm2": None,
        "markers_m": inner[picks].round(6).tolist(),
        "marker_radius_m": MARKER_RADIUS_M,
        "rest_edge": 0,
        "rest_x_m": 0.0,
    }


def stable_edges(obj) -> list[int]:
    """Edges the object rests on stably: the centroid's projection lies inside the edge (5 % margin)."""
    out = []
    for e in range(len(obj.vertices)):
        pose = resting_pose(obj, e, 0.0)
        w = obj.vertices @ rot(pose[2]).T + pose[:2]
        com = rot(pose[2]) @ obj.com + pose[:2]
        a, b = w[e, 0], w[(e + 1) % len(w), 0]
        lo, hi = min(a, b), max(a, b)
        if lo + 0.05 * (hi - lo) < com[0] < hi - 0.05 * (hi - lo):
            out.append(e)
    return out


def _signed_gap(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance of p from segment a-b, negative when p lies left of a -> b (inside a CCW polygon's edge)."""
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    d = float(np.linalg.norm(a + t * (b - a) - p))
    cross = (b - a)[0] * (p - a)[1] - (b - a)[1] * (p - a)[0]
    return d if cross < 0 else -d


def _edge_x(obj, rest: int, edge: int, target: float) -> float | None:
    """Origin x with the object resting on ``rest`` and ``edge`` at ``target`` (m) from the stop corner."""
    n = len(obj.vertices)

    def gap(x: float) -> float:
        pose = resting_pose(obj, rest, x)
        w = obj.vertices @ rot(pose[2]).T + pose[:2]
        return _signed_gap(STOP_CORNER, w[edge], w[(edge + 1) % n]) - target

    xs = np.linspace(-0.06, 0.12, 181)
    g = np.array([gap(x) for x in xs])
    k = np.flatnonzero((g[:-1] < 0) & (g[1:] >= 0))
    return None if not k.size else float(brentq(gap, xs[k[0]], xs[k[0] + 1], xtol=1e-9))


def tilt_task(rng: np.random.Generator, obj_section: dict[str, Any], name: str) -> TaskConfig | None:
    obj = object_layout(ObjectConfig(**obj_section))
    edges = stable_edges(obj)
    if not edges:
        return None
    e = int(rng.choice(edges))
    tilt = float(rng.uniform(8.0, 15.0) * rng.choice([-1.0, 1.0]))
    return TaskConfig(
        name=name,
        rig=TILT_RIG,
        object=obj_section["name"],
        initial=GraspConfig(rest_edge=e, x_m=0.0, grasp="auto"),
        goal=GoalConfig(rest_edge=e, x_m=0.0, tilt_deg=round(tilt, 3), min_swaps=1, grasp="auto"),
    )


def roll_task(rng: np.random.Generator, obj_section: dict[str, Any], name: str) -> TaskConfig | None:
    obj = object_layout(ObjectConfig(**obj_section))
    n = len(obj.vertices)
    stable = set(stable_edges(obj))
    edges = [e for e in stable if (e - 1) % n in stable]  # it must rest on the next edge too
    if not edges:
        return None
    e = int(rng.choice(edges))
    prev = (e - 1) % n
    x0 = _edge_x(obj, e, prev, START_GAP_M)
    xg = _edge_x(obj, prev, (prev - 1) % n, 0.0)
    if x0 is None or xg is None:
        return None
    return TaskConfig(
        name=name,
        rig=ROLL_RIG,
        object=obj_section["name"],
        initial=GraspConfig(rest_edge=e, x_m=round(x0, 6)),
        goal=GoalConfig(rest_edge=prev, x_m=round(xg, 6), tilt_deg=0.0, min_swaps=1),
    )


@dataclass(frozen=True)
class RandomSuite:
    """The drawn tasks, and how many draws were redrawn because no grasp on the rig holds their G_init (by kind)."""

    tasks: list[RandomTask]
    redrawn: dict[str, int]


def draw_suite(seed: int, n_tilt: int, n_roll: int) -> RandomSuite:
    """``n_tilt`` tilt and ``n_roll`` roll tasks on fresh random objects from ``np.random.default_rng(seed)``
    (an object without a suitable edge is drawn again; one whose G_init no grasp holds is redrawn and counted)."""
    rng = np.random.default_rng(seed)
    out: list[RandomTask] = []
    redrawn = {"tilt": 0, "roll": 0}
    for kind, count, make, rig in (("tilt", n_tilt, tilt_task, TILT_RIG), ("roll", n_roll, roll_task, ROLL_RIG)):
        k = 0
        while k < count:
            name = f"random_{kind}_{seed}_{k}"
            sec = object_section(rng, f"polygon_{kind}_{seed}_{k}")
            task = make(rng, sec, name)
            if task is None:
                continue
            if _sets_up(task, sec):
                out.append(RandomTask(kind, task, sec, rig))
                k += 1
            else:
                redrawn[kind] += 1
    return RandomSuite(out, redrawn)


def random_suite(seed: int, n_tilt: int, n_roll: int) -> list[RandomTask]:
    """The tasks of :func:`draw_suite`."""
    return draw_suite(seed, n_tilt, n_roll).tasks


def _sets_up(task: TaskConfig, obj_section: dict[str, Any]) -> bool:
    """G_init can be built and held on the rig (else the task is redrawn); a goal no grasp holds is kept."""
    from ilcframe.errors import ConfigError, GeometryError
    from ilcframe.wholearm.planning.grasp_choice import NoGraspError
    from ilcframe.wholearm.planning.task import setup_task

    try:
        setup_task(task, None, obj_section)
    except NoGraspError as e:
        return e.which == "goal"
    except (ConfigError, GeometryError):
        return False
    return True
