"""Two processes on one run dir: the second is refused with a clear error before it touches anything, while the
first holds the dir (:mod:`ilcframe.rundir.lock`); a lock left by a killed process does not block a resume.

Deterministic: the first process stops itself (SIGSTOP) at a named crash point (``ILCFRAME_CRASH_AT=...:stop``)
while it holds its locks; the test waits until the kernel reports it stopped, then runs the second.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _support import ROOT, assert_runs_identical, run_cli

from ilcframe.rundir.crashpoints import ENV

pytestmark = pytest.mark.slow  # campaigns in subprocesses; the fast tier (-m "not slow") skips it

N = 4
ARGS = ["experiment=finger", f"campaign.n_trials={N}", "campaign.progress=false", "plant.physics_dt=0.002",
        "plant.control_dt=0.01"]
HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))  # sweep_toy_cli: the CLI with the toy experiment of the study


def _spawn(cmd: list[str], spec: str) -> subprocess.Popen:
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "MPLBACKEND": "Agg", ENV: spec})


def _wait_stopped(proc: subprocess.Popen) -> None:
    deadline = time.monotonic() + 120  # a hang guard, not a timing check
    while Path(f"/proc/{proc.pid}/stat").read_text().split(") ", 1)[1][0] != "T":
        assert proc.poll() is None, proc.communicate()[1][-2000:]
        assert time.monotonic() < deadline, "the first process never reached its stop point"
        time.sleep(0.01)


def _finish(proc: subprocess.Popen) -> str:
    """Let a stopped process go on until it ends (its stop point may be met again, in a later job); its stderr."""
    deadline = time.monotonic() + 300  # a hang guard
    while proc.poll() is None:
        proc.send_signal(signal.SIGCONT)
        try:
            return proc.communicate(timeout=5)[1]
        except subprocess.TimeoutExpired:
            assert time.monotonic() < deadline, "the first process did not finish"
    return proc.communicate()[1]


def _snapshot(d: Path) -> dict[str, tuple[bytes, int]]:
    return {str(p.relative_to(d)): (p.read_bytes(), p.stat().st_mtime_ns) for p in d.rglob("*") if p.is_file()}


def _refused(p: subprocess.CompletedProcess, holder: int) -> None:
    errors = [line for line in p.stderr.splitlines() if line.startswith("error:")]
    assert p.returncode == 2 and len(errors) == 1, p.stderr[-2000:]
    assert "in use by another process" in errors[0] and f"pid {holder}" in errors[0], errors


@pytest.fixture(scope="module")
def straight(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("straight") / "run"
    assert run_cli([f"hydra.run.dir={run}", *ARGS], cwd=ROOT).returncode == 0
    return run


def test_a_second_process_on_a_running_campaign_is_refused_and_touches_nothing(tmp_path, straight):
    run = tmp_path / "run"
    first = _spawn([sys.executable, "-m", "ilcframe", f"hydra.run.dir={run}", *ARGS], "trial.ledger_appended@2:stop")
    try:
        _wait_stopped(first)
        before = _snapshot(run)
        _refused(run_cli([f"resume={run}", "campaign.n_trials=6"], cwd=ROOT), first.pid)
        _refused(run_cli([f"hydra.run.dir={run}", *ARGS], cwd=ROOT), first.pid)  # the same start command
        assert _snapshot(run) == before
    finally:
        err = _finish(first)
    assert first.returncode == 0, err[-2000:]
    assert_runs_identical(straight, run, N)


def test_a_lock_left_by_a_killed_process_does_not_block_the_resume(tmp_path, straight):
    run = tmp_path / "run"
    first = _spawn([sys.executable, "-m", "ilcframe", f"hydra.run.dir={run}", *ARGS], "trial.memory_saved@2:stop")
    _wait_stopped(first)
    first.send_signal(signal.SIGKILL)  # killed while holding the lock (and stopped)
    first.communicate(timeout=60)
    assert (run / ".lock").is_file()
    p = run_cli([f"resume={run}", "campaign.progress=false"], cwd=ROOT)
    assert p.returncode == 0, p.stderr[-2000:]
    assert_runs_identical(straight, run, N)


def _second_driver_and_job_refused(cmd: list[str], sweep: Path) -> None:
    """The driver ``cmd`` stopped inside job 0; the same command again, and a resume of job 0's run dir, are
    refused and change nothing; the first then finishes."""
    first = _spawn(cmd, "trial.ledger_appended@2:stop")  # stops inside job 0 (and again in later jobs)
    try:
        _wait_stopped(first)
        before = _snapshot(sweep)
        second = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300,
                                env={**os.environ, "MPLBACKEND": "Agg"})
        _refused(second, first.pid)
        _refused(run_cli([f"resume={sweep / '0'}"], cwd=ROOT), first.pid)  # the job's own run dir is held too
        assert _snapshot(sweep) == before
    finally:
        err = _finish(first)
    assert first.returncode == 0, err[-2000:]


def test_a_second_sweep_and_a_second_process_on_a_running_job_are_refused(tmp_path):
    sweep = tmp_path / "sweep"
    _second_driver_and_job_refused([sys.executable, "-m", "ilcframe", "-m", *ARGS, "learner.kLP=0.5,1.0",
                                    "hydra/launcher=basic", f"hydra.sweep.dir={sweep}"], sweep)


def test_a_second_study_and_a_second_process_on_a_running_study_trial_are_refused(tmp_path):
    from sweep_toy_cli import SEARCH

    sweep = tmp_path / "study"
    _second_driver_and_job_refused([sys.executable, str(HERE / "sweep_toy_cli.py"), "-m", "experiment=tune_sweep_toy",
                                    SEARCH, f"hydra.sweep.dir={sweep}", "campaign.n_trials=3",
                                    "hydra.sweeper.study.n_trials=2"], sweep)
