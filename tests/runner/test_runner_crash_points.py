"""A crash at every step of the commit sequence, deterministic: the campaign is killed (SIGKILL) at one named crash
point (``ILCFRAME_CRASH_AT``, :mod:`ilcframe.rundir.crashpoints`), then continued as a user would, and must end
bit-identical to a run that was never killed (ledger metrics, every log's SHA-256, every memory step's arrays:
``assert_runs_identical``). Nothing that held data is deleted: what the resume did not use is in ``uncommitted/``.

The same for a sweep job (the driver killed inside a job, the sweep re-run) and a study trial. The seeded
random-delay kill tests (test_runner_kill_resume.py) stay as a second line.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from _support import ROOT, assert_runs_identical, run_cli

from ilcframe.rundir.crashpoints import ENV, POINTS

pytestmark = pytest.mark.slow  # 17 campaigns in subprocesses; the fast tier (-m "not slow") skips it

N = 4
ARGS = ["experiment=finger", f"campaign.n_trials={N}", "campaign.progress=false", "plant.physics_dt=0.002",
        "plant.control_dt=0.01"]
#: (crash spec, how the user continues: "resume" or "rerun" the same command). Trial 2 is mid-campaign; the figure
#: is drawn once, when the run stops, so its write is hit after the last trial (4).
CASES = [
    ("start.config_saved", "rerun"),
    ("start.memory_saved", "rerun"),
    ("write:run.json@0", "rerun"),
    ("write:trial_000002.mcap@2", "resume"),
    ("trial.log_written@2", "resume"),
    ("write:meta.json@2", "resume"),
    ("trial.memory_saved@2", "resume"),
    ("trial.ledger_appended@2", "resume"),
    ("write:last@2", "resume"),
    ("trial.last_set@2", "resume"),
    ("write:summary.json@2", "resume"),
    ("write:convergence.png@4", "resume"),
    ("trial.outputs_written@2", "resume"),
    ("write:run.json@4", "resume"),  # the final status
]


def test_every_named_point_is_tested():
    named = {spec.split("@")[0] for spec, _ in CASES}
    assert set(POINTS) <= named


@pytest.fixture(scope="module")
def straight(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("straight") / "run"
    p = run_cli([f"hydra.run.dir={run}", *ARGS], cwd=ROOT)
    assert p.returncode == 0, p.stderr[-2000:]
    return run


def _files(run: Path) -> dict[int, str]:
    """inode -> path of every file holding recorded data (logs, memory steps, the ledger)."""
    out = {}
    for p in run.rglob("*"):
        if p.is_file() and (p.suffix in (".mcap", ".npz") or p.name in ("meta.json", "ledger.jsonl")):
            out[p.stat().st_ino] = str(p.relative_to(run))
    return out


@pytest.mark.parametrize(("spec", "then"), CASES, ids=[c[0] for c in CASES])
def test_a_kill_at_a_crash_point_then_resume_ends_bit_identical(tmp_path, straight, spec, then):
    run = tmp_path / "run"
    p = run_cli([f"hydra.run.dir={run}", *ARGS], cwd=ROOT, env={ENV: spec})
    assert p.returncode == -9, f"not killed at {spec}: {p.stderr[-1500:]}"
    before = _files(run)
    if then == "resume":
        p = run_cli([f"resume={run}", "campaign.progress=false"], cwd=ROOT)
    else:  # a start killed before run.json: resume says so, and the same command starts the run anew
        refused = run_cli([f"resume={run}"], cwd=ROOT)
        assert refused.returncode == 2 and "start was interrupted" in refused.stderr, refused.stderr
        p = run_cli([f"hydra.run.dir={run}", *ARGS], cwd=ROOT)
    assert p.returncode == 0, p.stderr[-2000:]
    assert_runs_identical(straight, run, N)
    after = _files(run)
    assert set(before) <= set(after), f"files deleted: {[before[i] for i in set(before) - set(after)]}"


def test_a_sweep_job_killed_at_a_crash_point_and_the_sweep_rerun_ends_bit_identical(tmp_path):
    sweep = ["-m", *ARGS, "learner.kLP=0.5,1.0", "hydra/launcher=basic"]
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    assert run_cli([*sweep, f"hydra.sweep.dir={straight}"], cwd=ROOT, timeout=300).returncode == 0
    p = run_cli([*sweep, f"hydra.sweep.dir={killed}"], cwd=ROOT, timeout=300, env={ENV: "trial.memory_saved@3"})
    assert p.returncode == -9  # the driver died inside job 0, trial 3
    p = run_cli([*sweep, f"hydra.sweep.dir={killed}"], cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    for job in ("0", "1"):
        assert_runs_identical(straight / job, killed / job, N)


def test_a_study_trial_killed_at_a_crash_point_resumes_bit_identical(tmp_path):
    here = Path(__file__).parent
    sys.path.insert(0, str(here))
    from sweep_toy_cli import SEARCH

    def study(sweep: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
        cmd = ["-m", "experiment=tune_sweep_toy", SEARCH, f"hydra.sweep.dir={sweep}", "campaign.n_trials=3",
               "hydra.sweeper.study.n_trials=3"]
        return subprocess.run([sys.executable, str(here / "sweep_toy_cli.py"), *cmd], cwd=tmp_path, timeout=300,
                              capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg", **(env or {})})

    straight, killed = tmp_path / "straight", tmp_path / "killed"
    assert study(straight).returncode == 0
    assert study(killed, {ENV: "trial.ledger_appended@2"}).returncode == -9  # study trial 0, its campaign's trial 2
    p = study(killed)
    assert p.returncode == 0, p.stderr[-2000:]
    assert_runs_identical(straight / "0", killed / "0", 3)  # the same draw (TPE, seed 0) resumed in its own dir
