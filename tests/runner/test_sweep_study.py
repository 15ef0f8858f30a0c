"""Tuning studies: a study killed mid-way resumes toward its total, in SQLite, each study trial one run dir.

The toy experiment's learning gain is tuned by TPE (tests/runner/sweep_conf/experiment/tune_sweep_toy.yaml): the
driver is SIGKILLed after 7 of its 20 study trials have completed, while the 8th runs; the same command then
finishes the study with exactly 20 complete study trials, numbers 0..19, the 8th resumed from its own ledger.
"""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
from optuna.trial import TrialState

sys.path.insert(0, str(Path(__file__).parent))
from sweep_toy_cli import HERE, SEARCH, toy_cli

from ilcframe.runner.sweep.storage import open_storage

pytestmark = pytest.mark.slow  # end-to-end: the fast tier (-m 'not slow') skips it

N_CAMPAIGN = 2


def _n_complete(db: Path) -> int:
    if not db.is_file():
        return 0
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1) as con:
            return con.execute("select count(*) from trials where state = 'COMPLETE'").fetchone()[0]
    except sqlite3.Error:  # tables not created yet
        return 0


def _ledger_len(run: Path) -> int:
    try:
        return len((run / "ledger.jsonl").read_text().splitlines())
    except OSError:
        return 0


def test_killed_study_resumes_to_exactly_its_total(tmp_path, capsys):
    sweep = tmp_path / "study"
    cmd = ["-m", "experiment=tune_sweep_toy", SEARCH, f"hydra.sweep.dir={sweep}", f"campaign.n_trials={N_CAMPAIGN}"]
    proc = subprocess.Popen([sys.executable, str(HERE / "sweep_toy_cli.py"), *cmd], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "MPLBACKEND": "Agg"})
    deadline = time.monotonic() + 240
    # kill once 7 study trials are complete and the 8th (job 7) has committed a trial of its campaign
    while not (_n_complete(sweep / "study.db") >= 7 and _ledger_len(sweep / "7") >= 1):
        assert proc.poll() is None, "the study finished or died before it could be killed"
        assert time.monotonic() < deadline
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    storage = open_storage(f"sqlite:///{sweep / 'study.db'}")
    killed = optuna.load_study(study_name="tune_toy", storage=storage).get_trials()
    assert sum(t.state == TrialState.COMPLETE for t in killed) == 7
    assert [t.number for t in killed if t.state == TrialState.RUNNING] == [7]
    log_k1 = (sweep / "7" / "logs" / "trial_000001.mcap").read_bytes()

    p = toy_cli(capsys, cmd)
    assert p.code == 0, p.out + p.err
    trials = optuna.load_study(study_name="tune_toy", storage=open_storage(f"sqlite:///{sweep / 'study.db'}"),
                               ).get_trials()
    assert [t.number for t in trials] == list(range(20))
    assert all(t.state == TrialState.COMPLETE for t in trials)
    jobs = sorted((d.name for d in sweep.iterdir() if d.is_dir() and not d.name.startswith(".")), key=int)
    assert jobs == [str(n) for n in range(20)]  # one run dir per study trial, none reused
    for t in trials:
        run = sweep / t.user_attrs["job_dir"]
        assert _ledger_len(run) == N_CAMPAIGN, run
        assert f"learner.gain={t.params['learner.gain']}" in t.user_attrs["overrides"]
    # the interrupted study trial was resumed in its run dir (its committed first trial kept), not re-drawn
    assert (sweep / "7" / "logs" / "trial_000001.mcap").read_bytes() == log_k1
    assert trials[7].params == killed[7].params

    # the study is done: re-running it launches nothing; a changed search space is refused by name
    p = toy_cli(capsys, cmd)
    assert p.code == 0 and "20 of 20 study trials finished" in p.out
    p = toy_cli(capsys, [*cmd, "learner.gain=interval(0.1,0.5)"])
    assert p.code == 2 and "learner.gain" in p.err and "resume refused" in p.err, p.err
