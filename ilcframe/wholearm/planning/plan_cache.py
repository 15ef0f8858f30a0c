"""The plan cache that ``python -m ilcframe.plan`` and the whole-arm campaigns share: one directory, one key.

A plan is filed under ``<cache_dir>/<task name>-<key[:16]>/plan.{json,npz}``. The key is the SHA-256 of the task,
planner, rig and object configs (validated, as JSON) and of the planner's and the whole-arm mechanics' sources:
the same configs and code give the same plan (the search is seeded), so a campaign loads the plan that
``python -m ilcframe.plan`` wrote with the same settings instead of planning again. Where it has to plan,
:func:`why_not_cached` says why, by comparing its configs with the plan ``python -m ilcframe.plan`` last wrote for
the task (``trials/plans/<task>/plan.json`` by default): the config keys that differ, or the code.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Any

from ilcframe.wholearm.mechanics.layout import ObjectConfig, RigConfig

#: where both write and read plans by default (relative to the working directory)
DEFAULT_CACHE_DIR = "trials/plans/cache"
#: where ``python -m ilcframe.plan`` writes a task's plan by default: ``<PLANS_DIR>/<task>/plan.json``
PLANS_DIR = "trials/plans"


def planner_source_digest() -> str:
    """sha256 of the planner's sources and of the whole-arm mechanics it plans with (contacts, eq. 1, torque range)."""
    import ilcframe.wholearm.mechanics as mechanics
    import ilcframe.wholearm.planning as planning

    h = hashlib.sha256()
    for pkg in (planning, mechanics):
        for f in sorted(Path(pkg.__path__[0]).glob("*.py")):
            h.update(f"{pkg.__name__}.{f.name}".encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def cache_key(task: Any, planner: Any, rig: RigConfig, obj: ObjectConfig) -> str:
    """sha256 over the task, planner, rig and object configs and the planner's and whole-arm mechanics' sources."""
    blob = json.dumps(
        [dataclasses.asdict(x) for x in (task, planner, rig, obj)] + [planner_source_digest()],
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(blob.encode()).hexdigest()


def cache_stem(cache_dir: str | Path, task: Any, planner: Any, rig: RigConfig, obj: ObjectConfig) -> Path:
    """The stem (``.../plan``) of the task's plan with these configs in ``cache_dir``."""
    return Path(cache_dir) / f"{task.name}-{cache_key(task, planner, rig, obj)[:16]}" / "plan"


def why_not_cached(written: str | Path, task: Any, planner: Any, rig: RigConfig, obj: ObjectConfig) -> str:
    """Why the plan file ``written`` (a stem or .json, e.g. ``python -m ilcframe.plan``'s) is not the plan of these
    configs: the keys that differ (``task.goal.x_m``, ``planner.search.seed``, ``rig.tilt_deg`` ...), or that the
    planner's code changed since; "" if there is no such file."""
    from ilcframe.wholearm.planning.plan_file import _diff, read_info

    path = Path(written)
    path = path if path.suffix == ".json" else path.with_suffix(".json")
    if not path.is_file():
        return ""
    info = read_info(path)
    keys: list[str] = []
    for name, recorded, given in (
        ("task", info.get("task"), task),
        ("planner", info.get("planner"), planner),
        ("rig", info.get("rig_config"), rig),
        ("object", info.get("object_config"), obj),
    ):
        now = json.loads(json.dumps(dataclasses.asdict(given), default=str))
        keys += [f"{name}.{k}" for k in _diff(recorded or {}, now)]
    if keys:
        shown = ", ".join(keys[:8]) + (f" and {len(keys) - 8} more" if len(keys) > 8 else "")
        return f"the plan in {path} was made with other settings ({shown})"
    return f"the plan in {path} has these settings but was made by other planner code (or is not in the cache)"
