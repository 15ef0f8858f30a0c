"""The end of a sweep: its outcome (exit code, table) for the CLI, and ``sweep.png``.

A sweep succeeds when every job is done or converged; any job failed, diverged, stopped, incomplete or pending
makes it exit :data:`EXIT_JOBS_FAILED` (a refused resume: 2, bad input), and the table names the job.

``sweep.png``: left, the primary metric per trial for every job (log scale when it spans a decade); right, one
panel per swept parameter with each job's final value against that parameter's value (numbers on a numeric axis,
anything else as categories).
"""

from __future__ import annotations

import contextlib
import io
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from ilcframe.errors import RunDirError
from ilcframe.rundir import exclusive, write_bytes_atomic
from ilcframe.runner.sweep.load import SUCCEEDED, format_jobs, jobs_frame, load_sweep

log = logging.getLogger(__name__)

EXIT_JOBS_FAILED = 4
EXIT_REFUSED = 2


@dataclass
class SweepOutcome:
    sweep_dir: Path
    code: int
    table: str
    error: str | None = None  # the sweep was refused before any job ran
    bad: tuple[str, ...] = ()  # "job 1 (learner.kLP=-1): failed", one per job that did not succeed


#: the outcome of the last sweep run in this process, read by the CLI once Hydra returns
LAST: SweepOutcome | None = None


def driving(sweep_dir: Path, sweep: Callable[[], Any], when_refused: Any) -> Any:
    """Run ``sweep()`` as the one driver of ``sweep_dir`` (its lock held); another driver there: refused, and
    ``when_refused`` is returned to Hydra."""
    global LAST
    LAST = None
    with contextlib.ExitStack() as held:
        try:
            held.enter_context(exclusive(sweep_dir))
        except RunDirError as e:
            refused(sweep_dir, str(e))
            return when_refused
        return sweep()


def refused(sweep_dir: Path, error: str) -> SweepOutcome:
    global LAST
    LAST = SweepOutcome(Path(sweep_dir), EXIT_REFUSED, "", error)
    log.error("%s", error)
    return LAST


def finish(sweep_dir: Path, *, plot: bool = True) -> SweepOutcome:
    """Write sweep.png and record the outcome, from the manifest the caller has just written."""
    global LAST
    jobs = jobs_frame(sweep_dir, reread=False)
    bad = jobs[~jobs["status"].isin(SUCCEEDED)]
    table = format_jobs(jobs)
    if plot:
        try:
            write_sweep_png(Path(sweep_dir))
        except Exception as e:  # a figure never fails a sweep whose runs are all on disk
            log.warning("sweep.png not written: %s", e)
    names = tuple(f"job {job} ({row['overrides']}): {row['status']}" for job, row in bad.iterrows())
    LAST = SweepOutcome(Path(sweep_dir), EXIT_JOBS_FAILED if len(bad) else 0, table, bad=names)
    for job, row in bad.iterrows():
        log.error("sweep job %s (%s) ended %s%s", job, row["overrides"], row["status"],
                  f": {row['message']}" if isinstance(row["message"], str) else "")
    return LAST


def write_sweep_png(sweep_dir: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sweep = load_sweep(sweep_dir, verify_digests=False)
    table, jobs = sweep.metrics, sweep.jobs
    metric = next((m for m in jobs["metric"] if isinstance(m, str)), None)
    if metric is None or table.empty or metric not in table:
        return
    params = [k for ov in sweep.overrides.values() for k in ov]
    params = [p for p in dict.fromkeys(params) if table[p].nunique(dropna=False) > 1]
    fig, axes = plt.subplots(1, 1 + len(params), figsize=(5.5 + 3.2 * len(params), 4.0), squeeze=False)
    ax = axes[0, 0]
    values = []
    for job in sweep.runs:
        rows = table.loc[job]
        rows = rows[rows["status"] == "ok"] if "status" in rows else rows
        y = rows[metric].to_numpy(float)
        values.extend(v for v in y if math.isfinite(v))
        ax.plot(rows.index, y, "o-", ms=3, label=f"{job}: {jobs.loc[job, 'overrides']}"[:48])
    if values and min(values) > 0 and max(values) > 10 * min(values):
        ax.set_yscale("log")
    ax.set_xlabel("trial k")
    ax.set_ylabel(metric)
    ax.set_title("primary metric per trial", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    if len(sweep.runs) <= 12:
        ax.legend(fontsize=6, loc="best")
    last = jobs.loc[list(sweep.runs), "last"].astype(float)
    for ax, p in zip(axes[0, 1:], params, strict=True):
        x = pd.Series({job: sweep.overrides[job].get(p) for job in sweep.runs})
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in x)
        if numeric:
            ax.plot(x.to_numpy(float), last.to_numpy(), "o", color="C0")
        else:
            cats = sorted({str(v) for v in x})
            ax.plot([cats.index(str(v)) for v in x], last.to_numpy(), "o", color="C0")
            ax.set_xticks(range(len(cats)), cats, rotation=30, fontsize=7)
        ax.set_xlabel(p)
        ax.set_ylabel(f"{metric} at the last trial", fontsize=8)
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"sweep {sweep_dir.name}: {len(jobs)} jobs", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    write_bytes_atomic(sweep_dir / "sweep.png", buf.getvalue())
