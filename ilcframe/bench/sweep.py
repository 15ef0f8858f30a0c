"""``python -m ilcframe.bench sweep``: what sweeps cost beyond their jobs.

Prints JSON lines, for a grid of ``--jobs`` finger campaigns (short task, ``--trials`` trials each, basic launcher):
- ``sweep_first_run``: wall time of the whole ``python -m ilcframe -m ...`` command that runs every job.
- ``jobs_one_by_one``: the same jobs run one after another in this process (compose, TrialManager start + run),
  no sweeper, after one untimed warm-up job (imports): the work itself. ``overhead_per_job_s`` =
  (first run - start-up - this) / jobs: what the sweeper, the launcher's per-job set-up and the manifest add.
- ``startup``: wall time of ``python -m ilcframe --cfg job ...`` (interpreter, imports, schema registration, one
  composition, no job), median of 3, each measured right before one re-run below.
- ``sweep_rerun_finished``: wall time of re-running the same command once every job is done (target: < 5 s beyond
  start-up), median of 3, and ``beyond_startup_s``: the median of (re-run - its start-up) over the pairs.

Options: ``--jobs N`` (default 20), ``--trials K`` (default 1), ``--dir PATH`` (default: a temporary dir).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ilcframe.bench._util import emit

SHORT = ["experiment=finger", "task.hold_before=0.05", "task.move_time=0.3", "task.hold_after=0.1",
         "campaign.progress=false"]


def _cli(args: list[str]) -> float:
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "ilcframe", *args], capture_output=True, text=True,
                       env={**os.environ, "MPLBACKEND": "Agg"})
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"python -m ilcframe {' '.join(args)} exited {p.returncode}:\n{p.stderr[-2000:]}")
    return wall


def _gains(n: int) -> list[str]:
    return [f"{0.2 + 1.0 * i / max(n - 1, 1):.4f}" for i in range(n)]


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(prog="python -m ilcframe.bench sweep")
    ap.add_argument("--jobs", type=int, default=20)
    ap.add_argument("--trials", type=int, default=1)
    ap.add_argument("--dir", type=Path, default=None)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        root = args.dir or Path(tmp)
        sweep = root / "sweep"
        fixed = [*SHORT, f"campaign.n_trials={args.trials}"]
        cmd = ["-m", *fixed, "learner.kLP=" + ",".join(_gains(args.jobs)), f"hydra.sweep.dir={sweep}"]

        startup = _cli(["--cfg", "job", *fixed])
        first = _cli(cmd)
        emit("sweep_first_run", jobs=args.jobs, trials_per_job=args.trials, wall_s=round(first, 3))

        from ilcframe.config.store import compose_config
        from ilcframe.runner.manager import TrialManager

        TrialManager.start(root / "warm-up", compose_config("config", fixed)).run()  # imports, schemas: start-up
        t0 = time.perf_counter()
        for i, gain in enumerate(_gains(args.jobs)):
            cfg = compose_config("config", [*fixed, f"learner.kLP={gain}"])
            TrialManager.start(root / "single" / str(i), cfg).run()
        alone = time.perf_counter() - t0
        emit("jobs_one_by_one", jobs=args.jobs, wall_s=round(alone, 3),
             overhead_per_job_s=round((first - startup - alone) / args.jobs, 3))

        # start-up and re-run in pairs, back to back: on a shared machine the load drifts between minutes
        pairs = [(_cli(["--cfg", "job", *fixed]), _cli(cmd)) for _ in range(3)]
        emit("startup", wall_s=round(statistics.median(p[0] for p in pairs), 3), runs_s=[round(p[0], 3) for p in pairs])
        emit("sweep_rerun_finished", jobs=args.jobs, wall_s=round(statistics.median(p[1] for p in pairs), 3),
             runs_s=[round(p[1], 3) for p in pairs],
             beyond_startup_s=round(statistics.median(p[1] - p[0] for p in pairs), 3), target_beyond_startup_s=5.0)
