"""Loading a Hydra multirun (sweep) directory: every job's per-trial metrics joined with its overrides, and the
one-row-per-job table (job, overrides, status, trials done, primary metric first -> last).

    <sweep_dir>/multirun.yaml
               sweep.json  the manifest ilcframe's sweepers write (jobs, overrides, run dir, status); see
                           ilcframe.runner.sweep.manifest. Jobs that never wrote a run dir are known only there.
               0/ .hydra/overrides.yaml  ("- learner.kLP=0.2", ...), run.json, ledger.jsonl, logs/ ...
               1/ ...

A job is a sub-directory holding ``run.json`` or ``.hydra/``. Overrides are parsed with Hydra's own override
grammar, so ``learner.kLP=0.2`` gives the float 0.2 in column ``learner.kLP`` (``+key`` adds, ``~key``
deletes: None; ``group@pkg=x`` gives column ``group@pkg``; list/dict values are kept as their override text).
A job that cannot be loaded (no ledger, bad run.json, unparsable overrides) is reported in
``Sweep.problems`` and left out; it does not stop the others.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException

from ilcframe.errors import IlcError, RunDirError
from ilcframe.recording.run import Run, load_run, read_overrides
from ilcframe.rundir import HYDRA_DIR, HYDRA_OVERRIDES, LEDGER, RUN_JSON, SWEEP_MANIFEST, peek_run_json, read_ledger

log = logging.getLogger(__name__)


@dataclass(eq=False)  # holds DataFrames, which do not compare to a bool
class Sweep:
    """A loaded sweep. Construct with :func:`load_sweep`.

    metrics:   DataFrame with MultiIndex (job, k); columns: each override key, run_status (run.json status),
               then the job's per-trial columns (status, metrics..., wall_s, fault).
    runs:      job name -> its :class:`Run` (only jobs that loaded).
    overrides: job name -> {override key: value}.
    problems:  job name -> why it was left out.
    jobs:      one row per job, indexed by job: overrides (text), status, n_done, n_trials, primary metric name,
               first, last (the primary metric at the first and last committed trial), message. Built from the
               run dirs, and from sweep.json for jobs that have none (a job refused before it started).
    """

    path: Path
    metrics: pd.DataFrame
    jobs: pd.DataFrame = field(default_factory=pd.DataFrame)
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
        (d for d in path.iterdir() if d.is_dir() and ((d / RUN_JSON).is_file() or (d / HYDRA_DIR).is_dir())),
        key=job_order,
    )
    manifest = read_manifest(path)
    if not jobs and not manifest:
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
            overrides = override_values(run.overrides, job_dir)
        except IlcError as exc:
            sweep.problems[job] = str(exc)
            # a run that diverged in its first trial has nothing to show: expected in a study, not a damage
            status = peek_run_json(job_dir).get("status")
            first_diverged = status == "diverged" and not (job_dir / LEDGER).exists()
            (log.info if first_diverged else log.warning)("sweep %s: job %s left out: %s", path, job, exc)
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
    sweep.jobs = jobs_frame(path, manifest)
    return sweep


#: run statuses of a job that has nothing left to do with its config unchanged
FINISHED = ("done", "converged", "diverged", "stopped")
#: the statuses after which a sweep counts as successful
SUCCEEDED = ("done", "converged")
JOB_COLUMNS = ["overrides", "status", "n_done", "n_trials", "metric", "first", "last", "message"]


def read_manifest(sweep_dir: str | Path) -> dict[str, Any] | None:
    """The sweep's manifest (sweep.json) as a dict, or None if it has none; RunDirError if it is unreadable."""
    p = Path(sweep_dir) / SWEEP_MANIFEST
    if not p.is_file():
        return None
    try:
        data = json.loads(p.read_text())
    except (OSError, ValueError) as exc:
        raise RunDirError(f"{p} is not readable JSON ({exc}); it is rebuilt by re-running the sweep") from exc
    if not isinstance(data, dict) or not isinstance(data.get("jobs"), list):
        raise RunDirError(f"{p} is not an ilcframe sweep manifest (no 'jobs' list)")
    return data


def job_state(run_dir: str | Path) -> dict[str, Any]:
    """What a job's run dir says: status, n_done, n_trials, metric (the primary), first, last.

    status is run.json's (done / converged / diverged / stopped), ``incomplete`` for a run whose run.json still says
    running (killed, or running now), ``pending`` for a job dir without a run. Reads run.json and the ledger's lines
    only (a torn last line, as a kill leaves it, is not counted): this is called for every job of every sweep.
    """
    run_dir = Path(run_dir)
    state: dict[str, Any] = {"status": "pending", "n_done": 0, "n_trials": None, "metric": None,
                             "first": math.nan, "last": math.nan}
    if not (run_dir / RUN_JSON).is_file():
        return state
    info = peek_run_json(run_dir)
    status = info.get("status", "broken")
    try:
        entries = read_ledger(run_dir / LEDGER, tolerant=True).entries
    except IlcError:
        entries = []
    metric = info.get("primary_metric")  # the trial manager records it (a run made before it did has none)
    if metric is None and entries:
        metric = next(iter(entries[0].get("metrics", {})), None)
    ok = [e["metrics"].get(metric) for e in entries if e.get("status") == "ok" and metric in e.get("metrics", {})]
    state.update(status="incomplete" if status == "running" else status, n_done=len(entries),
                 n_trials=info.get("n_trials"), metric=metric)
    if ok:
        state.update(first=float(ok[0]), last=float(ok[-1]))
    return state


def jobs_frame(sweep_dir: str | Path, manifest: dict[str, Any] | None = None, *, reread: bool = True,
               ) -> pd.DataFrame:
    """One row per job of the sweep (see :attr:`Sweep.jobs`); the run dirs win over the manifest's copy
    (``reread=False``: the manifest was just written from them; trust it)."""
    path = Path(sweep_dir)
    manifest = read_manifest(path) if manifest is None else manifest
    rows: dict[str, dict[str, Any]] = {}
    dirs: dict[str, Path] = {}
    for job in (manifest or {}).get("jobs", []):
        name = str(job["job"])
        rows[name] = {c: job.get(c) for c in JOB_COLUMNS} | {"overrides": " ".join(job.get("overrides", []))}
        dirs[name] = path / job.get("run_dir", name)
    for d in path.iterdir():
        if d.is_dir() and d.name not in rows and ((d / RUN_JSON).is_file() or (d / HYDRA_DIR).is_dir()):
            rows[d.name] = {"overrides": " ".join(_read_overrides(d)), "status": None, "message": None}
            dirs[d.name] = d
    for name, row in rows.items():
        if (reread or row.get("status") is None) and (dirs[name] / RUN_JSON).is_file():
            row.update(job_state(dirs[name]))  # the run dir is the truth; the manifest may be older
        elif row.get("status") is None:
            row["status"] = "pending"
    frame = pd.DataFrame.from_dict(rows, orient="index", columns=JOB_COLUMNS)
    frame = frame.loc[sorted(frame.index, key=lambda j: job_order(Path(j)))]
    frame.index.name = "job"
    return frame


def format_jobs(jobs: pd.DataFrame) -> str:
    """The sweep table as text: job, overrides, status, trials done, primary metric first -> last.

    Overrides shared by every job are printed once above the table, so each row shows what it sweeps."""
    tokens = [str(o).split() for o in jobs["overrides"]]
    common = [t for t in tokens[0] if all(t in other for other in tokens)] if len(tokens) > 1 else []
    swept = [[t for t in own if t not in common] for own in tokens]
    prefix = _shared_key_prefix([t for own in swept for t in own])
    lines = []
    for (job, r), own in zip(jobs.iterrows(), swept, strict=True):
        r = r.copy()
        r["overrides"] = " ".join(_short_override(t, prefix) for t in own)
        n_trials = "?" if r["n_trials"] is None or pd.isna(r["n_trials"]) else int(r["n_trials"])
        first, last = _num(r["first"]), _num(r["last"])
        metric = f"{r['metric']}: {first} -> {last}" if isinstance(r["metric"], str) else "-"
        line = [str(job), r["overrides"] or "(none)", str(r["status"]), f"{int(r['n_done'] or 0)}/{n_trials}", metric]
        if isinstance(r["message"], str) and r["status"] not in SUCCEEDED:
            line.append(r["message"].splitlines()[0][:160])
        lines.append(line)
    header = ["job", "overrides", "status", "trials", "primary metric first -> last", "note"]
    widths = [max(len(x[i]) for x in [header, *lines] if i < len(x)) for i in range(len(header))]
    out = [f"every job: {' '.join(common)}"] if common else []
    if prefix:
        out.append(f"swept keys under {prefix} (values to 4 significant digits; the run dirs hold them exactly)")
    out += ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)).rstrip()]
    out += ["  ".join(c.ljust(w) for c, w in zip(line, widths, strict=False)).rstrip() for line in lines]
    return "\n".join(out)


def _shared_key_prefix(tokens: list[str]) -> str:
    """The dotted prefix (of two parts or more, e.g. ``controller.gains.index.``) shared by the keys of ``tokens``
    when they are two keys or more, else ''."""
    keys = {t.partition("=")[0] for t in tokens if "=" in t}
    if len(keys) < 2:
        return ""
    parts = [k.split(".") for k in keys]
    shared = []
    for column in zip(*parts, strict=False):
        if len(set(column)) > 1:
            break
        shared.append(column[0])
    shared = shared[: min(len(p) for p in parts) - 1]  # leave every key its own last part
    return ".".join(shared) + "." if len(shared) >= 2 else ""


def _short_override(token: str, prefix: str) -> str:
    """``token`` for the table: ``prefix`` dropped from its key, a long float value to 4 significant digits."""
    key, sep, value = token.partition("=")
    key = key.removeprefix(prefix) if prefix else key
    if sep and len(value) > 8:
        try:
            value = f"{float(value):.4g}"
        except ValueError:
            pass
    return f"{key}{sep}{value}"


def _num(x: Any) -> str:
    return "nan" if x is None or not math.isfinite(float(x)) else f"{float(x):.4g}"


def _read_overrides(job_dir: Path) -> list[str]:
    try:
        return read_overrides(job_dir / HYDRA_OVERRIDES)
    except RunDirError:  # the table shows the job anyway; report= on the job names the damage
        return []


def override_values(lines: list[str], where: Path | str = "overrides") -> dict[str, Any]:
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


def job_order(d: Path) -> tuple[int, int, str]:
    # Hydra numbers jobs 0, 1, ..., 10: numeric order, then any other names alphabetically.
    return (0, int(d.name), "") if d.name.isdigit() else (1, 0, d.name)
