"""``python -m ilcframe.plan task=<name> [overrides]``: plan a whole-arm task and save the plan with its
figures.

Composes ``conf/plan.yaml`` with Hydra (groups ``task`` = ``conf/task/*.yaml``, ``planner`` =
``conf/planner/*.yaml``), plans with :func:`ilcframe.wholearm.planning.planner.plan_task` and writes to ``out_dir``
(default ``trials/plans/<task>``): ``plan.json`` + ``plan.npz`` (:mod:`ilcframe.wholearm.planning.plan_file`) and,
unless ``figures=false``, ``network.png``, ``contact_states.png`` and ``torque_range.png``
(:mod:`ilcframe.wholearm.planning.figures`); and the same plan into the campaigns' cache (``cache_dir``, default
``trials/plans/cache``; :mod:`ilcframe.wholearm.planning.plan_cache`), so a campaign on the task with the same
task, planner, rig and object settings runs this plan. Examples::

    python -m ilcframe.plan task=asym_hexagon
    python -m ilcframe.plan task=regular_hexagon planner.search.seed=7 out_dir=/tmp/reg7
    python -m ilcframe.plan task=asym_hexagon planner=fast +object_overrides.mass_kg=0.4

The rig and object are the configs ``rig/<task.rig>`` and ``object/<task.object>`` on Hydra's search path (the
package's and any ``hydra.searchpath=[file:///your/dir]``) with
``rig_overrides`` / ``object_overrides`` merged on top; the plan records the result and its hashes, and
:func:`~ilcframe.wholearm.planning.plan_file.load_plan` refuses it for any other rig or object. A task without a plan
in its budget exits with status 2 and the planner's explanation
(:class:`~ilcframe.errors.InfeasiblePlanError`), and writes ``plan_failed.json`` into ``out_dir``: the task, planner,
rig and object configs, the diagnosis (message, ``why``, the closest subgoal), the search statistics, the network
and the path to the closest subgoal, with ``network.png`` and ``contact_states.png`` of them (a task whose grasp
no placement holds has no network: the file then holds the configs and the message). A later successful plan in
the same ``out_dir`` removes it. The search logs its progress every few seconds.
"""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from ilcframe.config.store import check_before_hydra
from ilcframe.errors import IlcError, InfeasiblePlanError
from ilcframe.experiment import typed_section
from ilcframe.wholearm.planning.config import PlannerConfig, TaskConfig
from ilcframe.wholearm.planning.task import load_group

log = logging.getLogger("ilcframe.plan")
#: what ``python -m ilcframe.plan`` writes for a task without a plan
PLAN_FAILED_JSON = "plan_failed.json"


def run(cfg: DictConfig) -> Path:
    """Plan the composed config and write the files; returns the plan's JSON path."""
    from ilcframe.wholearm.mechanics.layout import ObjectConfig, RigConfig
    from ilcframe.wholearm.planning.figures import write_figures
    from ilcframe.wholearm.planning.plan_cache import cache_stem
    from ilcframe.wholearm.planning.plan_file import save_plan
    from ilcframe.wholearm.planning.planner import plan_task

    task = typed_section(cfg.task, TaskConfig, "task")
    planner = typed_section(cfg.planner, PlannerConfig, "planner")
    rig = OmegaConf.merge(load_group("rig", task.rig), cfg.get("rig_overrides") or {})
    obj = OmegaConf.merge(load_group("object", task.object), cfg.get("object_overrides") or {})
    out = Path(cfg.out_dir)
    failed = out / PLAN_FAILED_JSON
    try:
        bundle = plan_task(task, planner, rig, obj)
    except InfeasiblePlanError as e:
        write_failure(e, task, planner, out, bool(cfg.get("figures", True)))
        raise
    failed.unlink(missing_ok=True)
    jpath, npath = save_plan(bundle, out / "plan")
    log.info("plan written to %s and %s", jpath, npath)
    if cfg.get("cache_dir"):  # the campaigns' cache: a campaign with these settings loads this plan
        stem = cache_stem(
            cfg.cache_dir,
            task,
            planner,
            typed_section(rig, RigConfig, "rig"),
            typed_section(obj, ObjectConfig, "object"),
        )
        save_plan(bundle, stem)
        log.info("plan filed for campaigns with these settings in %s", stem.parent)
    if cfg.get("figures", True):
        for p in write_figures(bundle, out):
            log.info("figure %s", p)
    s = bundle.info["search"]
    log.info(
        "%s: %d subgoals generated (%d on the path), %d control-mode swaps at %s s, planning %.2f s",
        task.name,
        s["subgoals"],
        len(bundle.info["subgoals"]),
        bundle.info["n_swaps"],
        [round(float(t), 2) for t in bundle.plan.switch_times],
        bundle.info["planning_time_s"],
    )
    return jpath


def write_failure(e: InfeasiblePlanError, task: TaskConfig, planner: PlannerConfig, out: Path, figures: bool) -> None:
    """``plan_failed.json`` (and the failure figures where the search grew a network) for a task without a plan."""
    import dataclasses

    from ilcframe.rundir.atomic import write_bytes_atomic
    from ilcframe.wholearm.planning.figures import write_failure_figures

    info = getattr(e, "info", None) or {
        "task": dataclasses.asdict(task),
        "planner": dataclasses.asdict(planner),
        "failed": True,
        "message": str(e),
    }
    out.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(out / PLAN_FAILED_JSON, (json.dumps(info, indent=1) + "\n").encode())
    log.error("the diagnosis is in %s", out / PLAN_FAILED_JSON)
    if figures and "network" in info:
        for p in write_failure_figures(info, out):
            log.info("figure %s", p)


def _task(cfg: DictConfig) -> None:
    try:
        run(cfg)
    except IlcError as e:
        log.error("%s: %s", type(e).__name__, e)
        sys.exit(2)


def main() -> None:
    """The ``python -m ilcframe.plan`` command (Hydra's command line: overrides, ``hydra.searchpath=[...]``)."""
    try:
        config_path = check_before_hydra("plan", sys.argv[1:])
    except IlcError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    hydra.main(config_path=config_path, config_name="plan", version_base="1.3")(_task)()


if __name__ == "__main__":
    main()
