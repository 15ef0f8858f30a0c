"""Loading a Hydra multirun (sweep) directory: every job's per-trial metrics joined with its overrides.

    <sweep_dir>/multirun.yaml
               0/ .hydra/overrides.yaml  ("- learner.kLP=0.2", ...), run.json, ledger.jsonl, logs/ ...
               1/ ...

A job is a sub-directory holding ``run.json`` or ``.hydra/``. Overrides are parsed with Hydra's own override
grammar, so ``learner.kLP=0.2`` gives the float 0.2 in column ``learner.kLP`` (``+key`` adds, ``~key``
deletes: None; ``group@pkg=x`` gives column ``group@pkg``; list/dict values are kept as their override text).
A job that cannot be loaded (no ledger, bad run.json, unparsable overrides) is reported in
``Sweep.problems`` and left out; it does not stop the others.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException

from ilcframe.errors import IlcError, RunDirError
from ilcframe.recording.run import RUN_JSON, Run, load_run

log = logging.getLogger(__name__)


@dataclass(eq=False)  # holds DataFrames, which do not compare to a bool
class Sweep:
    """A loaded sweep. Construct with :func:`load_sweep`.

    metrics:   DataFrame with MultiIndex (job, k); columns: each override key, run_status (run.json status),
               then the job's per-trial columns (status, metrics..., wall_s, fault).
    runs:      job name -> its :class:`Run` (only jobs that loaded).
    overrides: job name -> {override key: value}.
    problems:  job name -> why it was left out.
    """

    path: Path
    metrics: pd.DataFrame
    runs: dict[str, Run] = field(default_factory=dict)
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    problems: dict[str, str] = field(default_factory=dict)


def load_sweep(sweep_dir: str | Path, *, verify_digests: bool = True) -> Sweep:
    """Load every job of the Hydra multirun directory ``sweep_dir``.

    Raises RunDirError if ``sweep_dir`` does not exist or holds no job directory at all.
    """
    path = Path(sweep_dir)
    if not path.is_dir():
        raise RunDirError(f"sweep directory {path} does not exist (or is not a directory)")
    jobs = sorted(
        (d for d in path.iterdir() if d.is_dir() and ((d / RUN_JSON).is_file() or (d / ".hydra").is_dir())),
        key=_job_order,
    )
    if not jobs:
        raise RunDirError(
            f"{path} holds no job directories (sub-directories with run.json or .hydra/); "
            "for a single run use load_run"
        )
    sweep = Sweep(path=path, metrics=pd.DataFrame())
    frames: list[pd.DataFrame] = []
    for job_dir in jobs:
        job = job_dir.name
        try:
            run = load_run(job_dir, verify_digests=verify_digests)
            overrides = parse_overrides(run.overrides, job_dir)
        except IlcError as exc:
            sweep.problems[job] = str(exc)
            log.warning("sweep %s: job %s left out: %s", path, job, exc)
            continue
        status = run.info.get("status")
        if status == "failed":
            sweep.problems[job] = "run status 'failed' (its finished trials are included)"
            log.warning("sweep %s: job %s failed; its finished trials are included", path, job)
        sweep.runs[job] = run
        sweep.overrides[job] = overrides
        frames.append(_job_frame(job, run, overrides))
    keys: dict[str, None] = {}
    for ov in sweep.overrides.values():
        keys.update(dict.fromkeys(ov))
    if frames:
        table = pd.concat(frames)
        table = table[
            [*keys, "run_status", *[c for c in table.columns if c not in keys and c != "run_status"]]
        ]
    else:
        table = pd.DataFrame(index=pd.MultiIndex.from_arrays([[], []], names=["job", "k"]))
    sweep.metrics = table
    return sweep


def parse_overrides(lines: list[str], where: Path | str = "overrides") -> dict[str, Any]:
    """Hydra override strings -> {key: value} (typed by Hydra's grammar); RunDirError naming ``where``."""
    try:
        parsed = OverridesParser.create().parse_overrides(lines)
    except HydraException as exc:
        raise RunDirError(f"{where}: cannot parse the overrides {lines}: {exc}") from exc
    out: dict[str, Any] = {}
    for ov in parsed:
        if not ov.key_or_group:
            raise RunDirError(f"{where}: override {ov.input_line!r} has no key")
        key = ov.key_or_group + (f"@{ov.package}" if ov.package else "")
        if ov.is_delete():
            out[key] = None
            continue
        value = ov.value()
        out[key] = (
            value
            if value is None or isinstance(value, (bool, int, float, str))
            else str(ov.get_value_element_as_str())
        )
    return out


def _job_frame(job: str, run: Run, overrides: dict[str, Any]) -> pd.DataFrame:
    frame = run.metrics.copy()
    for key, value in overrides.items():
        frame[key] = [value] * len(frame)
    frame["run_status"] = run.info.get("status")
    frame.index = pd.MultiIndex.from_arrays([[job] * len(frame), frame.index], names=["job", "k"])
    return frame


def _job_order(d: Path) -> tuple[int, int, str]:
    # Hydra numbers jobs 0, 1, ..., 10: numeric order, then any other names alphabetically.
    return (0, int(d.name), "") if d.name.isdigit() else (1, 0, d.name)
