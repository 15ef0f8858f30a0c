"""Grid sweeps (-m key=a,b) as a user runs them: re-run to extend, resume=<sweep_dir>, report, refusals, failures.

The CLI in-process (``ilcframe.cli.main``, as ``python -m ilcframe`` calls it) with the cheap ``sweep_toy``
experiment (tests/runner/sweep_toy.py) under the basic launcher; the finger, the other launchers and SIGKILL are in
test_sweep_launchers.py (subprocesses).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from _support import assert_runs_identical, ledger_entries
from sweep_toy_cli import SEARCH, toy_cli

from ilcframe.runner.sweep import load_sweep


def ledger_len(run: Path) -> int:
    return len((run / "ledger.jsonl").read_text().splitlines())


@pytest.mark.slow
def test_rerun_extends_resume_continues_report_lists_and_a_changed_sweep_is_refused(tmp_path, capsys):
    sweep = tmp_path / "S"
    cmd = ["-m", "experiment=sweep_toy", SEARCH, "learner.gain=0.3,0.6", f"hydra.sweep.dir={sweep}"]
    p = toy_cli(capsys, [*cmd, "campaign.n_trials=2"])
    assert p.code == 0, p.err
    assert [ledger_len(sweep / j) for j in "01"] == [2, 2]
    assert p.out.strip().splitlines()[-1] == str(sweep.resolve())
    manifest = json.loads((sweep / "sweep.json").read_text())
    assert [(j["job"], j["status"], j["n_done"]) for j in manifest["jobs"]] == [("0", "done", 2), ("1", "done", 2)]
    assert (sweep / "sweep.png").stat().st_size > 5_000

    # the same command with more trials: both jobs extended, trials 1-2 untouched
    log1 = (sweep / "0" / "logs" / "trial_000001.mcap").read_bytes()
    p = toy_cli(capsys, [*cmd, "campaign.n_trials=3"])
    assert p.code == 0, p.err
    assert [ledger_len(sweep / j) for j in "01"] == [3, 3]
    assert (sweep / "0" / "logs" / "trial_000001.mcap").read_bytes() == log1

    # resume=<sweep_dir> re-runs the saved command with the new stop rule
    p = toy_cli(capsys, [f"resume={sweep}", "campaign.n_trials=4"])
    assert p.code == 0, p.err
    assert [ledger_len(sweep / j) for j in "01"] == [4, 4]
    assert "0 finished (skipped)" in p.out

    # re-run of a finished sweep: nothing launched
    p = toy_cli(capsys, [*cmd, "campaign.n_trials=4"])
    assert p.code == 0 and "0 to launch, 2 finished (skipped)" in p.out, p.out

    # report lists every job; load_sweep gives the same table
    p = toy_cli(capsys, [f"report={sweep}"])
    assert p.code == 0, p.err
    rows = [line.split() for line in p.out.splitlines() if line[:1].isdigit()]
    assert [(r[0], r[1], r[2], r[3]) for r in rows] == [("0", "learner.gain=0.3", "done", "4/4"),
                                                          ("1", "learner.gain=0.6", "done", "4/4")]
    jobs = load_sweep(sweep).jobs
    assert list(jobs.index) == ["0", "1"] and list(jobs["n_done"]) == [4, 4]
    assert jobs.loc["0", "metric"] == "rms_error" and jobs.loc["0", "last"] < jobs.loc["0", "first"]

    # a different experiment in the same sweep dir: refused by job and key, nothing touched
    p = toy_cli(capsys, ["-m", "experiment=sweep_toy", SEARCH, "learner.gain=0.3,0.7", f"hydra.sweep.dir={sweep}",
                 "campaign.n_trials=4"])
    assert p.code == 2 and "job 1" in p.err and "learner.gain: 0.6 -> 0.7" in p.err, p.err
    assert "Traceback" not in p.err
    p = toy_cli(capsys, [f"resume={sweep}", "learner.gain=0.1"])
    assert p.code == 2 and "campaign.n_trials" in p.err


@pytest.mark.slow
def test_a_finger_sweep_extended_from_3_to_5_trials_equals_one_run_5_straight(tmp_path, capsys):
    # the same 2-job finger sweep twice: run to 3 trials then re-run with 5 (each job extended from its memory after
    # trial 3), and run to 5 in one go; each job's ledger metrics, MCAP logs (sha256) and every memory step's
    # arrays are equal bit for bit
    grid = ["-m", "experiment=finger", "campaign.progress=false", "learner.kLP=0.5,1.0", "hydra/launcher=basic"]
    extended, straight = tmp_path / "extended", tmp_path / "straight"
    first_three = {}
    for sweep, n in ((extended, 3), (extended, 5), (straight, 5)):
        p = toy_cli(capsys, [*grid, f"hydra.sweep.dir={sweep}", f"campaign.n_trials={n}"])
        assert p.code == 0, p.err
        assert [ledger_len(sweep / j) for j in "01"] == [n, n]
        if n == 3:
            first_three = {j: ledger_entries(extended / j) for j in "01"}
    for job in "01":
        assert ledger_entries(extended / job)[:3] == first_three[job]  # extended, not re-run
        assert_runs_identical(straight / job, extended / job, 5)
    # the comparison can tell two runs apart: the jobs' gains differ, and so do their trials 2-5
    a, b = ledger_entries(straight / "0"), ledger_entries(straight / "1")
    assert a[0]["metrics"] == b[0]["metrics"] and a[-1]["metrics"] != b[-1]["metrics"]
    assert a[-1]["log_sha256"] != b[-1]["log_sha256"]


def test_a_failing_job_fails_the_sweep_by_name_and_the_others_finish(tmp_path, capsys):
    sweep = tmp_path / "F"
    p = toy_cli(capsys, ["-m", "experiment=sweep_toy", SEARCH, "learner.gain=0.5,-1", f"hydra.sweep.dir={sweep}",
                 "campaign.n_trials=1"])
    assert p.code == 4, p.err
    assert "job 1 (" in p.err and "learner.gain=-1" in p.err and "): failed" in p.err
    assert "Traceback" not in p.err
    assert ledger_len(sweep / "0") == 1 and not (sweep / "1" / "run.json").exists()
    jobs = load_sweep(sweep).jobs
    assert list(jobs["status"]) == ["done", "failed"]
    assert "learner.gain" in jobs.loc["1", "message"]
    table = toy_cli(capsys, [f"report={sweep}"]).out
    assert "failed" in table and "must be >= 0" in table
