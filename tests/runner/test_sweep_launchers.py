"""The cluster path and crash safety, with the real finger experiment (short task) and real launcher processes.

- ``hydra/launcher=submitit_local`` runs the same submitit code path as the SLURM launcher; a re-run submits only
  the job that did not finish.
- SIGKILL of the driver of a running joblib sweep: re-running the command finishes every job, each run dir
  bit-identical to a sweep that was never killed (ledger metrics, MCAP digests, every memory step).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _support import ROOT, assert_runs_identical, run_cli

from ilcframe.bench.sweep import SHORT  # the benchmark's short finger task

pytestmark = pytest.mark.slow  # end-to-end: the fast tier (-m 'not slow') skips it


def _ledger_len(run: Path) -> int:
    try:
        return len((run / "ledger.jsonl").read_text().splitlines())
    except OSError:
        return 0


def _submitted(sweep: Path) -> set[str]:
    """The submitit job ids of the sweep (one folder each under .submitit/)."""
    folder = sweep / ".submitit"
    return {p.name for p in folder.iterdir() if p.is_dir() and p.name.isdigit()} if folder.is_dir() else set()


def test_submitit_local_sweep_and_a_rerun_that_submits_only_the_unfinished_job(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    sweep = tmp_path / "S"
    cmd = ["-m", *SHORT, "learner.kLP=0.5,1.0", "hydra/launcher=submitit_local", f"hydra.sweep.dir={sweep}",
           "hydra.launcher.timeout_min=5"]
    p = run_cli([*cmd, "campaign.n_trials=2"], cwd=ROOT, timeout=400)
    assert p.returncode == 0, p.stdout + p.stderr
    assert [_ledger_len(sweep / j) for j in "01"] == [2, 2]
    assert len(_submitted(sweep)) == 2
    info = json.loads((sweep / "1" / "run.json").read_text())
    lines = (sweep / "1" / "ledger.jsonl").read_text().splitlines()
    (sweep / "1" / "ledger.jsonl").write_text(lines[0] + "\n")  # what a kill during job 1's trial 2 leaves
    (sweep / "1" / "run.json").write_text(json.dumps({**info, "status": "running"}))
    before = _submitted(sweep)
    p = run_cli([*cmd, "campaign.n_trials=2"], cwd=ROOT, timeout=400)
    assert p.returncode == 0, p.stdout + p.stderr
    assert len(_submitted(sweep) - before) == 1  # job 1 only: job 0 was finished
    assert [_ledger_len(sweep / j) for j in "01"] == [2, 2]
    assert json.loads((sweep / "1" / "run.json").read_text())["status"] == "done"


def test_sigkill_of_a_joblib_sweep_driver_then_rerun_is_bit_identical(tmp_path):
    n = 3
    args = [*SHORT, "learner.kLP=0.5,1.0", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
            f"campaign.n_trials={n}"]
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    p = run_cli(["-m", *args, f"hydra.sweep.dir={straight}"], cwd=ROOT, timeout=400)
    assert p.returncode == 0, p.stdout + p.stderr
    proc = subprocess.Popen([sys.executable, "-m", "ilcframe", "-m", *args, f"hydra.sweep.dir={killed}"], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "MPLBACKEND": "Agg"}, start_new_session=True)
    deadline = time.monotonic() + 300
    while _ledger_len(killed / "0") + _ledger_len(killed / "1") < 2:
        assert proc.poll() is None and time.monotonic() < deadline, "the sweep ended before it could be killed"
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)  # the driver only: its joblib workers are left to die or finish on their own
    proc.wait()
    assert _ledger_len(killed / "0") < n or _ledger_len(killed / "1") < n
    p = run_cli(["-m", *args, f"hydra.sweep.dir={killed}"], cwd=ROOT, timeout=400)
    assert p.returncode == 0, p.stdout + p.stderr
    for job in "01":
        assert_runs_identical(straight / job, killed / job, n)
    assert json.loads((killed / "sweep.json").read_text())["jobs"][1]["status"] == "done"
