"""The sweep manifest, ``<sweep_dir>/sweep.json``: what a sweep is (its command line) and where each job stands.

    {"version": 1, "sweeper": "grid" | "study", "argv": [the sweep's overrides, hydra's first],
     "updated": "<UTC time>",
     "jobs": [{"job": "0", "num": 0, "overrides": ["learner.kLP=0.2", ...], "run_dir": "0",
               "status": "done", "n_done": 3, "n_trials": 3, "metric": "rms_joint_error_rad",
               "first": 0.12, "last": 0.01, "message": null}, ...]}

It is an index, written atomically (temp file, fsync, rename) before the jobs are launched and after each batch;
the run dirs stay the truth (a job's status is re-read from its run.json and ledger whenever the manifest is
written, and by ``load_sweep``). ``resume=<sweep_dir>`` re-runs ``argv``; ``report=<sweep_dir>`` prints the table.
Job statuses: pending (never started), incomplete (killed, or running now), done, converged, diverged, stopped,
failed (refused before its run started: bad config, ...; ``message`` says why).
"""

from __future__ import annotations

import datetime
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ilcframe.errors import RunDirError
from ilcframe.recording.run import HYDRA_OVERRIDES, read_overrides
from ilcframe.rundir import SWEEP_MANIFEST, write_json_atomic
from ilcframe.runner.sweep.load import job_state, read_manifest

VERSION = 1


@dataclass
class Job:
    num: int
    overrides: list[str]
    run_dir: Path
    message: str | None = None  # why it failed without a run, from its last launch
    state: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.run_dir.name

    def refresh(self, *, cached: bool = False) -> dict[str, Any]:
        """Re-read the job's run dir (``cached``: only if not read since its last launch); a job without a run keeps
        its failure message (status failed)."""
        if cached and self.state:
            return self.state
        self.state = job_state(self.run_dir)
        if self.state["status"] == "pending" and self.message:
            self.state["status"] = "failed"
        return self.state


def write_manifest(sweep_dir: Path, sweeper: str, argv: list[str], jobs: list[Job], **extra: Any) -> None:
    """Refresh the jobs launched since they were last read from their run dirs, and write sweep.json atomically."""
    records = []
    for job in sorted(jobs, key=lambda j: j.num):
        state = job.refresh(cached=True)
        try:
            rel = str(job.run_dir.relative_to(sweep_dir))
        except ValueError:  # a subdir pattern pointing outside the sweep dir
            rel = str(job.run_dir.resolve())
        records.append({"job": job.name, "num": job.num, "overrides": list(job.overrides), "run_dir": rel,
                        **state, "message": job.message if state["status"] == "failed" else state.get("message")})
    now = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    sweep_dir.mkdir(parents=True, exist_ok=True)
    write_json_atomic(sweep_dir / SWEEP_MANIFEST, {"version": VERSION, "sweeper": sweeper, "argv": list(argv),
                                             "updated": now, **extra, "jobs": records})


def saved_overrides(run_dir: Path) -> list[str] | None:
    """The overrides Hydra saved for the job's last launch (``.hydra/overrides.yaml``), or None (none, or damaged)."""
    path = run_dir / HYDRA_OVERRIDES
    if not path.is_file():
        return None
    try:
        return read_overrides(path)
    except RunDirError:
        return None


def saved_argv(sweep_dir: Path) -> list[str] | None:
    manifest = read_manifest(sweep_dir)
    return None if manifest is None else list(manifest.get("argv", []))
