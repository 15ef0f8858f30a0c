"""load_run / load_sweep on synthetic run and sweep directories built here with write_trial.

The layout mirrors what the trial manager writes (run.json, ledger.jsonl, logs/, summary.json, .hydra/).
Values are compared exactly (metrics are the floats written to the ledger; arrays by bit pattern).
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ilcframe.errors import CorruptTrialError, RunDirError
from ilcframe.recording.run import TrialNotFoundError, load_run
from ilcframe.recording.writer import write_trial
from ilcframe.runner.sweep.load import load_sweep, override_values
from ilcframe.signals import TrialRecord

N = 25


def trial_record(k: int, status: str, scale: float) -> TrialRecord:
    rng = np.random.default_rng(k)
    t = np.arange(N) * 0.02
    metrics = {"rms_joint_error_rad": scale / k, "max_error_rad": 2 * scale / k} if status == "ok" else {}
    info = {"fault": "object dropped"} if status == "failed" else {}
    return TrialRecord(
        t=t,
        signals={"q": rng.standard_normal((N, 2)), "e": scale * rng.standard_normal(N) / k},
        metrics=metrics,
        status=status,
        info=info,
    )


def make_run(
    root: Path,
    trials: list[tuple[int, str]],
    *,
    scale: float = 1.0,
    run_status: str = "done",
    overrides: list[str] | None = None,
    truncated_tail: bool = True,
) -> dict[int, TrialRecord]:
    """Write a run directory like the trial manager does; return the records by k."""
    (root / "logs").mkdir(parents=True)
    (root / "run.json").write_text(
        json.dumps({"experiment": "finger", "seed": 7, "config_hash": "c0ffee", "status": run_status})
    )
    records, lines = {}, []
    for k, status in trials:
        rec = trial_record(k, status, scale)
        rel = f"logs/trial_{k:06d}.mcap"
        sha = write_trial(root / rel, rec, k, {"experiment": "finger", "seed": 7})
        records[k] = rec
        entry = {"k": k, "status": status, "metrics": rec.metrics, "log": rel, "log_sha256": sha,
                 "memory": f"memory/{k:06d}", "wall_s": 0.25 * k,
                 "fault": rec.info.get("fault")}  # fmt: skip
        lines.append(json.dumps(entry))
    text = "\n".join(lines) + "\n"
    if truncated_tail:
        text += '{"k": 99, "status": "ok", "metrics": {"rms_jo'  # a crash during the append
    (root / "ledger.jsonl").write_text(text)
    summary = {
        "experiment": "finger",
        "status": run_status,
        "n_trials": len(trials),
        "metrics": {},
        "trials": [],
    }
    (root / "summary.json").write_text(json.dumps(summary))
    (root / ".hydra").mkdir()
    (root / ".hydra" / "config.yaml").write_text(
        "experiment_name: finger\ncampaign: {n_trials: 3, seed: 7}\n"
        "learner:\n  kLP: 0.2\n  gain: ${learner.kLP}\n"
    )
    # Hydra writes "[]" for a job without overrides
    (root / ".hydra" / "overrides.yaml").write_text(
        "".join(f"- {o}\n" for o in overrides) if overrides else "[]\n"
    )
    return records


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


@pytest.fixture
def run_dir(tmp_path) -> tuple[Path, dict[int, TrialRecord]]:
    root = tmp_path / "trials" / "finger" / "2026-01-01_00-00-00"
    records = make_run(root, [(1, "ok"), (2, "failed"), (3, "ok"), (4, "ok")])
    # trial 3's log is cut short (disk trouble after the ledger line was written)
    log3 = root / "logs" / "trial_000003.mcap"
    log3.write_bytes(log3.read_bytes()[:-100])
    return root, records


def test_metrics_table_from_the_ledger(run_dir, caplog) -> None:
    root, records = run_dir
    with caplog.at_level(logging.WARNING):
        run = load_run(root)
    m = run.metrics
    assert list(m.index) == [1, 2, 3, 4] and m.index.name == "k" and m.index.dtype == np.int64
    assert list(m.columns) == ["status", "rms_joint_error_rad", "max_error_rad", "wall_s", "fault"]
    assert list(m["status"]) == ["ok", "failed", "ok", "ok"]
    assert m.loc[1, "rms_joint_error_rad"] == 1.0 and m.loc[4, "max_error_rad"] == 0.5
    assert m.loc[3, "rms_joint_error_rad"] == records[3].metrics["rms_joint_error_rad"] == 1 / 3
    assert math.isnan(m.loc[2, "rms_joint_error_rad"])  # a failed trial has no metrics
    assert list(m["wall_s"]) == [0.25, 0.5, 0.75, 1.0]
    assert m.loc[2, "fault"] == "object dropped" and pd.isna(m.loc[1, "fault"])
    assert m["rms_joint_error_rad"].dtype == np.float64
    # the truncated last ledger line is ignored with a warning
    assert 99 not in run.ledger
    assert any("torn last line (line 5)" in p for p in run.problems)
    assert any("torn last line" in r.getMessage() for r in caplog.records)
    assert run.trials_ok() == [1, 3, 4] and run.ks == [1, 2, 3, 4]
    assert run.info["seed"] == 7 and run.summary["n_trials"] == 4
    assert run.config["learner"] == {"kLP": 0.2, "gain": 0.2}  # interpolation resolved
    assert run.overrides == []


def test_metrics_need_no_trial_log(run_dir) -> None:
    # load_run reads only the ledger: garbage in every log must not matter until a trial is asked for.
    root, _ = run_dir
    for f in (root / "logs").iterdir():
        f.write_bytes(b"garbage")
    run = load_run(root)
    assert len(run.metrics) == 4
    with pytest.raises(CorruptTrialError):
        run.trial(1)


def test_trials_load_lazily_and_a_corrupt_one_is_isolated(run_dir) -> None:
    root, records = run_dir
    run = load_run(root)
    for k in (1, 2, 4):
        got = run.trial(k)
        assert got.status == records[k].status and got.metrics == records[k].metrics
        assert all(same_bits(got.signals[n], records[k].signals[n]) for n in records[k].signals)
    log3 = root / "logs" / "trial_000003.mcap"
    with pytest.raises(CorruptTrialError, match="SHA-256") as err:
        run.trial(3)
    assert str(log3) in str(err.value)
    with pytest.raises(CorruptTrialError, match="corrupt or truncated") as err:
        load_run(root, verify_digests=False).trial(3)
    assert str(log3) in str(err.value)
    assert run.trial(4).metrics == records[4].metrics  # still fine after the failure


def test_signal_across_trials(run_dir) -> None:
    root, records = run_dir
    run = load_run(root)
    with pytest.raises(CorruptTrialError, match="trial_000003"):
        run.signal("e")
    got = run.signal("e", skip_corrupt=True)
    assert sorted(got) == [1, 4]
    assert all(same_bits(got[k], records[k].signals["e"]) for k in got)
    assert any("trial 3 skipped" in p for p in run.problems)
    got = run.signal("q", ks=[2])  # failed trials can be asked for explicitly
    assert same_bits(got[2], records[2].signals["q"])
    with pytest.raises(KeyError, match="no signal 'nope'"):
        run.signal("nope", ks=[1])


def test_changed_log_is_caught_by_the_ledger_digest(run_dir) -> None:
    root, _ = run_dir
    # A complete, valid log of trial 1 with other data: only the ledger's SHA-256 can tell.
    write_trial(root / "logs" / "trial_000001.mcap", trial_record(1, "ok", 5.0), 1, {})
    with pytest.raises(CorruptTrialError, match="SHA-256"):
        load_run(root).trial(1)
    assert load_run(root, verify_digests=False).trial(1).metrics["rms_joint_error_rad"] == 5.0


def test_bad_run_dirs_raise_run_dir_error(tmp_path, run_dir) -> None:
    root, _ = run_dir
    with pytest.raises(RunDirError, match="does not exist"):
        load_run(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(RunDirError, match=r"no run\.json"):
        load_run(tmp_path / "empty")
    ledger = (root / "ledger.jsonl").read_text()
    (root / "ledger.jsonl").unlink()
    with pytest.raises(RunDirError, match=r"ledger\.jsonl is missing although 4 trial log\(s\) exist"):
        load_run(root)
    lines = ledger.splitlines()
    (root / "ledger.jsonl").write_text("\n".join([lines[0], "{broken", *lines[1:]]))
    with pytest.raises(RunDirError, match=r"line 2 is damaged \(not JSON"):
        load_run(root)
    (root / "ledger.jsonl").write_text('{"status": "ok"}\n')
    with pytest.raises(RunDirError, match="line 1 is damaged: 'k' should be a trial number"):
        load_run(root)
    (root / "run.json").write_text("{not json")
    with pytest.raises(RunDirError, match=r"run\.json is unreadable"):
        load_run(root)


def test_missing_trial_and_missing_log(run_dir) -> None:
    root, _ = run_dir
    run = load_run(root)
    with pytest.raises(TrialNotFoundError, match=r"no trial 7 in its ledger \(trials: 1..4\)"):
        run.trial(7)
    (root / "logs" / "trial_000004.mcap").unlink()
    with pytest.raises(
        CorruptTrialError, match=r"trial_000004\.mcap is listed in the ledger but does not exist"
    ):
        run.trial(4)


def test_duplicate_ledger_entry_uses_the_later_one(run_dir) -> None:
    root, _ = run_dir
    text = (root / "ledger.jsonl").read_text().splitlines()[:-1]  # drop the truncated tail
    again = json.loads(text[0]) | {"wall_s": 9.0}
    (root / "ledger.jsonl").write_text("\n".join([*text, json.dumps(again)]) + "\n")
    with pytest.raises(RunDirError, match="trial 1 follows trial 4"):  # no crash makes this: strict refuses it
        load_run(root)
    run = load_run(root, strict=False)  # a report shows what is there
    assert run.metrics.loc[1, "wall_s"] == 9.0
    assert any("trial 1 appears again" in p for p in run.problems)


# ---- sweeps -----------------------------------------------------------------------------------------------


@pytest.fixture
def sweep_dir(tmp_path) -> Path:
    root = tmp_path / "multirun" / "2026-01-01" / "00-00-00"
    root.mkdir(parents=True)
    (root / "multirun.yaml").write_text("hydra: {}\n")
    make_run(root / "0", [(1, "ok"), (2, "ok")], scale=1.0, overrides=["learner.kLP=0.1", "campaign.seed=3"])
    make_run(root / "1", [(1, "ok"), (2, "ok")], scale=2.0, overrides=["learner.kLP=0.2", "campaign.seed=3"])
    make_run(root / "10", [(1, "ok")], scale=4.0, overrides=["learner.kLP=0.4", "+learner.extra=x"])
    # job 2 crashed before its first trial finished: run.json and .hydra only
    make_run(root / "2", [], overrides=["learner.kLP=0.3"], truncated_tail=False)
    (root / "2" / "ledger.jsonl").unlink()
    # job 3 failed after one good trial
    make_run(root / "3", [(1, "ok")], scale=8.0, run_status="failed", overrides=["learner.kLP=0.5"])
    (root / "notes").mkdir()  # not a job
    return root


def test_sweep_joins_metrics_with_overrides(sweep_dir) -> None:
    sweep = load_sweep(sweep_dir)
    table = sweep.metrics
    assert list(sweep.runs) == ["0", "1", "3", "10"]  # numeric job order; job 2 left out
    assert set(sweep.problems) == {"2", "3"}
    assert "no ledger.jsonl" in sweep.problems["2"] and "failed" in sweep.problems["3"]
    assert table.index.names == ["job", "k"]
    assert list(table.index) == [("0", 1), ("0", 2), ("1", 1), ("1", 2), ("3", 1), ("10", 1)]
    assert list(table.columns[:4]) == ["learner.kLP", "campaign.seed", "learner.extra", "run_status"]
    assert list(table.columns[4:]) == ["status", "rms_joint_error_rad", "max_error_rad", "wall_s", "fault"]
    assert list(table["learner.kLP"]) == [0.1, 0.1, 0.2, 0.2, 0.5, 0.4]  # floats, parsed by Hydra's grammar
    assert table.loc[("10", 1), "learner.extra"] == "x" and pd.isna(table.loc[("0", 1), "learner.extra"])
    assert table.loc[("3", 1), "run_status"] == "failed"
    # rms = scale / k with scale 1, 2 for kLP 0.1, 0.2
    best = table.groupby("learner.kLP")["rms_joint_error_rad"].min()
    assert best.loc[0.1] == 0.5 and best.loc[0.2] == 1.0
    assert sweep.overrides["0"] == {"learner.kLP": 0.1, "campaign.seed": 3}


def test_sweep_errors(tmp_path) -> None:
    with pytest.raises(RunDirError, match="does not exist"):
        load_sweep(tmp_path / "missing")
    (tmp_path / "empty" / "notes").mkdir(parents=True)
    with pytest.raises(RunDirError, match="holds no job directories"):
        load_sweep(tmp_path / "empty")


def test_parse_overrides_uses_hydra_grammar() -> None:
    got = override_values(["a.b=3", "+c=true", "~d", "l=[1,2]", "db@pkg=mysql", "s='0.5'", "n=null"])
    assert got == {"a.b": 3, "c": True, "d": None, "l": "[1,2]", "db@pkg": "mysql", "s": "0.5", "n": None}
    with pytest.raises(RunDirError, match="cannot parse the overrides"):
        override_values(["a=[1,"], "job 7")
    with pytest.raises(RunDirError, match="job 7: override '=oops' has no key"):
        override_values(["=oops"], "job 7")
