"""``python -m ilcframe.bench planner``: the contact-state planner over 20 seeds per task.

For each task (``conf/task/*.yaml``, default both hexagons, tilted and rolled) and seed 0..n-1 with the default
planner config (``conf/planner/default.yaml``, budget 30 s / 400 subgoals / 3000 expansions): whether a plan was
found (phase 1 and phase 2), the planning time, the subgoals generated and on the path, the control-mode swaps
and the manipulation modes used; then each plan is run open loop in the Pymunk rig configured like the planner's model
and in one with the object twice as heavy (``--mismatch-mass``), and the final object errors against the goal
pose are summarised. One JSON line per task with the success rate, the time statistics and the open-loop
figures, and (``--per-seed``) one per run. Targets: every plan in under 30 s, success rate >= 90 %. Wall times
on a shared machine are noisy.

``--suite random`` instead plans the seeded random tasks of :mod:`ilcframe.wholearm.random_tasks` (``--random-tilts``
tilts on the default rig, ``--random-rolls`` rolls on the stop rig, objects drawn from ``--random-seed``), one
planner seed each, and prints per task whether it planned and, for a failure, the planner's diagnosis (its "why:"
line: which constraint blocks progress from the subgoals nearest the goal; or that no placement holds the goal,
``goal_not_held``), then one summary line: plan success (overall and by kind) beside the targets (80 % planned,
tilts 90 %, a mean under 30 s), time, the goals no placement holds, the draws redrawn because no grasp holds their
G_init (``redrawn_no_grasp``), and the share of the suite that planned or failed with a named reason.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import time

import numpy as np

from ilcframe.bench._util import emit
from ilcframe.errors import InfeasiblePlanError
from ilcframe.experiment import typed_section
from ilcframe.wholearm.planning.config import PlannerConfig, TaskConfig
from ilcframe.wholearm.planning.diagnosis import why_line
from ilcframe.wholearm.planning.open_loop import run_open_loop
from ilcframe.wholearm.planning.planner import plan_task
from ilcframe.wholearm.planning.task import load_group, setup_task


def _planner(name: str, seed: int) -> PlannerConfig:
    from omegaconf import OmegaConf

    raw = load_group("planner", name)
    if name != "default":  # a reduced config extends the default one
        raw = OmegaConf.to_container(OmegaConf.merge(load_group("planner", "default"), raw))
    raw.setdefault("search", {})["seed"] = seed
    return typed_section(raw, PlannerConfig, "planner")


def bench_task(
    task_name: str, seeds: int, planner: str, per_seed: bool, open_loop: bool, mass_factor: float
) -> None:
    task = typed_section(load_group("task", task_name), TaskConfig, "task")
    setup = setup_task(task)
    heavy = dataclasses.replace(
        setup.obj, mass=setup.obj.mass * mass_factor, inertia_com=setup.obj.inertia_com * mass_factor
    )
    times, subgoals, on_path, swaps, fails, modes = [], [], [], [], [], set()
    ol: dict[str, list] = {
        "matched_pos": [],
        "matched_ang": [],
        "matched_pass": [],
        "heavy_pos": [],
        "heavy_ang": [],
    }
    for seed in range(seeds):
        t0 = time.perf_counter()
        try:
            b = plan_task(task, _planner(planner, seed))
        except InfeasiblePlanError as e:
            wall = time.perf_counter() - t0
            fails.append(seed)
            if per_seed:
                emit(
                    "planner_run",
                    task=task_name,
                    seed=seed,
                    success=False,
                    wall_s=round(wall, 3),
                    reason=str(e).splitlines()[0],
                    why=why_line(str(e)),
                )
            continue
        wall = time.perf_counter() - t0
        times.append(wall)
        subgoals.append(b.info["search"]["subgoals"])
        on_path.append(len(b.info["subgoals"]))
        swaps.append(b.info["n_swaps"])
        used = sorted(set(b.plan.mode_names()))
        modes.update(used)
        extra = {}
        if open_loop:
            m = run_open_loop(b, setup.rig, setup.obj)
            h = run_open_loop(b, setup.rig, heavy)
            ol["matched_pos"].append(m.final_position_error_m)
            ol["matched_ang"].append(np.rad2deg(m.final_orientation_error_rad))
            ol["matched_pass"].append(m.all_subgoals_passed)
            ol["heavy_pos"].append(h.final_position_error_m)
            ol["heavy_ang"].append(np.rad2deg(h.final_orientation_error_rad))
            extra = dict(
                matched_final_mm=round(m.final_position_error_m * 1e3, 2),
                matched_final_deg=round(ol["matched_ang"][-1], 2),
                matched_subgoals_passed=m.all_subgoals_passed,
                heavy_final_mm=round(h.final_position_error_m * 1e3, 2),
                heavy_final_deg=round(ol["heavy_ang"][-1], 2),
            )
        if per_seed:
            emit(
                "planner_run",
                task=task_name,
                seed=seed,
                success=True,
                wall_s=round(wall, 3),
                subgoals=subgoals[-1],
                path_subgoals=on_path[-1],
                swaps=swaps[-1],
                modes=used,
                **extra,
            )
    ok = len(times)
    summary = {}
    if open_loop and ok:
        g = task.goal
        inside = [
            p <= g.tol_position_m and a <= g.tol_orientation_deg
            for p, a in zip(ol["matched_pos"], ol["matched_ang"])
        ]
        heavy_in = [
            p <= g.tol_position_m and a <= g.tol_orientation_deg
            for p, a in zip(ol["heavy_pos"], ol["heavy_ang"])
        ]
        summary = dict(
            open_loop_matched_final_mm_max=round(1e3 * max(ol["matched_pos"]), 2),
            open_loop_matched_final_deg_max=round(max(ol["matched_ang"]), 2),
            open_loop_matched_within_goal_tol=round(float(np.mean(inside)), 3),
            open_loop_matched_all_subgoals_passed=round(float(np.mean(ol["matched_pass"])), 3),
            open_loop_mismatch=f"object mass x{mass_factor}",
            open_loop_mismatch_final_deg_min=round(min(ol["heavy_ang"]), 2),
            open_loop_mismatch_within_goal_tol=round(float(np.mean(heavy_in)), 3),
        )
    emit(
        "planner",
        task=task_name,
        planner=planner,
        seeds=seeds,
        success_rate=round(ok / seeds, 3),
        failed_seeds=fails,
        wall_s_mean=round(float(np.mean(times)), 3) if ok else None,
        wall_s_median=round(float(np.median(times)), 3) if ok else None,
        wall_s_max=round(float(np.max(times)), 3) if ok else None,
        subgoals_mean=round(float(np.mean(subgoals)), 1) if ok else None,
        subgoals_max=int(np.max(subgoals)) if ok else None,
        path_subgoals_mean=round(float(np.mean(on_path)), 1) if ok else None,
        swaps_min=int(np.min(swaps)) if ok else None,
        manipulation_modes_used=sorted(modes),
        target_wall_s=30.0,
        target_success_rate=0.9,
        **summary,
    )


def bench_random(seed: int, n_tilt: int, n_roll: int, planner: str) -> None:
    """The random suite (module docstring): one line per task, one summary line."""
    from ilcframe.wholearm.planning.grasp_choice import NoGraspError
    from ilcframe.wholearm.random_tasks import draw_suite

    drawn = draw_suite(seed, n_tilt, n_roll)
    suite = drawn.tasks
    cfg = _planner(planner, 0)
    rows = []
    for rt in suite:
        t0 = time.perf_counter()
        row = dict(task=rt.task.name, kind=rt.kind, rig=rt.rig, vertices=len(rt.object_section["vertices_m"]))
        try:
            b = plan_task(rt.task, cfg, None, rt.object_section)
            row.update(success=True, swaps=b.info["n_swaps"], modes=sorted(set(b.plan.mode_names())))
        except InfeasiblePlanError as e:
            row.update(success=False, reason=str(e).splitlines()[0], why=why_line(str(e)))
            row["goal_not_held"] = isinstance(e, NoGraspError) and e.which == "goal"
        row["wall_s"] = round(time.perf_counter() - t0, 3)
        rows.append(row)
        emit("planner_random_task", **row)
    ok = [r for r in rows if r["success"]]
    named = [r for r in rows if not r["success"] and (r.get("why") or r.get("goal_not_held"))]
    emit(
        "planner_random",
        seed=seed,
        planner=planner,
        tasks=len(rows),
        tilts=n_tilt,
        rolls=n_roll,
        success_rate=round(len(ok) / max(len(rows), 1), 3),
        success_tilt=sum(r["success"] for r in rows if r["kind"] == "tilt"),
        success_roll=sum(r["success"] for r in rows if r["kind"] == "roll"),
        failed_with_named_reason=len(named),
        goal_not_held=sum(bool(r.get("goal_not_held")) for r in rows),
        redrawn_no_grasp=drawn.redrawn,
        planned_or_named_rate=round((len(ok) + len(named)) / max(len(rows), 1), 3),
        wall_s_mean_success=round(float(np.mean([r["wall_s"] for r in ok])), 3) if ok else None,
        wall_s_mean=round(float(np.mean([r["wall_s"] for r in rows])), 3) if rows else None,
        target_success_rate=0.8,
        target_tilt_success_rate=0.9,
        target_wall_s_mean=30.0,
    )


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(prog="python -m ilcframe.bench planner", description=__doc__.splitlines()[0])
    ap.add_argument(
        "--tasks",
        default="asym_hexagon,regular_hexagon,regular_hexagon_roll,asym_hexagon_roll",
        help="comma-separated conf/task names",
    )
    ap.add_argument("--suite", choices=("tasks", "random"), default="tasks", help="the named tasks or random ones")
    ap.add_argument("--random-seed", type=int, default=0, help="--suite random: the objects' generator seed")
    ap.add_argument("--random-tilts", type=int, default=10, help="--suite random: tilt tasks on the default rig")
    ap.add_argument("--random-rolls", type=int, default=10, help="--suite random: roll tasks on the stop rig")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--planner", default="default", help="conf/planner name")
    ap.add_argument("--per-seed", action="store_true", help="also print one line per run")
    ap.add_argument("--no-open-loop", action="store_true", help="skip the open-loop execution of each plan")
    ap.add_argument(
        "--mismatch-mass", type=float, default=2.0, help="object mass factor of the mismatched rig"
    )
    args = ap.parse_args(argv)
    logging.getLogger("ilcframe").setLevel(logging.WARNING)
    if args.suite == "random":
        bench_random(args.random_seed, args.random_tilts, args.random_rolls, args.planner)
        return
    for name in args.tasks.split(","):
        bench_task(
            name.strip(), args.seeds, args.planner, args.per_seed, not args.no_open_loop, args.mismatch_mass
        )
