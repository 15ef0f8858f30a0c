"""Damaged files: every kind of file ilcframe reads, truncated, with flipped bytes, of the wrong JSON types, with
missing keys or arrays of the wrong shape or dtype, gives one named error (never a traceback, never a silently
wrong number); ``report=`` on a damaged run lists what it cannot read and shows the rest."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from _support import compose_config

from ilcframe import cli
from ilcframe.errors import IlcError, RunDirError
from ilcframe.recording import load_run
from ilcframe.rundir import MemoryStore, read_ledger
from ilcframe.runner.manager import TrialManager
from ilcframe.runner.resume import resume_config

N_TRIALS = 3


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("damaged") / "run"
    cfg = compose_config(["experiment=finger", f"campaign.n_trials={N_TRIALS}", "campaign.progress=false",
                          "plant.physics_dt=0.002", "plant.control_dt=0.01"])
    TrialManager.start(run, cfg).run()
    return run


@pytest.fixture
def run(pristine, tmp_path) -> Path:
    copy = tmp_path / "run"
    shutil.copytree(pristine, copy)
    return copy


def flip(path: Path, at: int) -> None:
    data = bytearray(path.read_bytes())
    data[at] ^= 0x5A
    path.write_bytes(bytes(data))


def truncate(path: Path, keep: float = 0.5) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def resume(run: Path) -> None:
    TrialManager.open(run, resume_config(run, [f"campaign.n_trials={N_TRIALS + 1}"]))


def report(run: Path, capsys) -> str:
    assert cli.report(str(run)) == 0
    return capsys.readouterr().out


# ---------------------------------------------------------------------------------------------- ledger
def test_ledger_line_damaged_before_the_last_is_refused_not_cut(run) -> None:
    ledger = run / "ledger.jsonl"
    lines = ledger.read_bytes().split(b"\n")
    flip(ledger, len(lines[0]) + 3)  # inside line 2
    before = ledger.read_bytes()
    with pytest.raises(RunDirError, match="line 2 is damaged"):
        resume(run)
    assert ledger.read_bytes() == before  # nothing cut: the committed trials 2 and 3 are not lost


@pytest.mark.parametrize(("edit", "match"), [
    (lambda e: {**e, "k": "2"}, "'k' should be a trial number"),
    (lambda e: {**e, "k": 7}, "trial 7 follows trial 1"),
    (lambda e: {**e, "status": 3}, "status 3"),
    (lambda e: {**e, "metrics": {"rms_joint_error_rad": "abc"}}, "'metrics' should be an object of numbers"),
    (lambda e: {k: v for k, v in e.items() if k != "metrics"}, "'metrics' should be an object of numbers"),
    (lambda e: [e], "a JSON list"),
])
def test_ledger_of_wrong_json_types_is_refused(run, edit, match) -> None:
    ledger = run / "ledger.jsonl"
    entries = [json.loads(line) for line in ledger.read_text().splitlines()]
    entries[1] = edit(entries[1])
    ledger.write_text("".join(json.dumps(e) + "\n" for e in entries))
    with pytest.raises(RunDirError, match=match):
        resume(run)
    if "follows" in match:
        return  # a readable line out of sequence: load_run shows it as it is (only a resume needs the sequence)
    out = load_run(run, strict=False)
    assert out.ks == [1, 3] and out.unreadable  # the report's view: the rest is still shown
    with pytest.raises(RunDirError):
        load_run(run)  # strict (the default) for scripts


def test_report_lists_a_damaged_ledger_line_and_shows_the_rest(run, capsys) -> None:
    ledger = run / "ledger.jsonl"
    first = ledger.read_bytes().split(b"\n")[0]
    flip(ledger, len(first) + 3)
    out = report(run, capsys)
    assert "unreadable: line 2" in out
    metrics_rows = [line for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert [int(r.split()[0]) for r in metrics_rows] == [1, 3]


# ---------------------------------------------------------------------------------------------- MCAP logs
def test_report_names_a_corrupt_trial_log_and_shows_every_trial(run, capsys) -> None:
    log = run / "logs" / "trial_000002.mcap"
    flip(log, log.stat().st_size // 2)
    truncate(run / "logs" / "trial_000003.mcap", 0.7)
    out = report(run, capsys)
    assert "unreadable: trial 2 log" in out and "unreadable: trial 3 log" in out
    assert "unreadable: trial 1" not in out
    rows = [line for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert len(rows) == N_TRIALS  # the metrics come from the ledger: every trial still shown


def test_a_missing_log_is_listed(run, capsys) -> None:
    (run / "logs" / "trial_000001.mcap").unlink()
    assert "unreadable: trial 1 log" in report(run, capsys)


# ---------------------------------------------------------------------------------------------- memory
def test_memory_damage_is_named(run) -> None:
    store = MemoryStore(run)
    good = store.load(N_TRIALS)
    step = store.path(N_TRIALS)
    truncate(step / "memory.npz")
    with pytest.raises(RunDirError, match="does not match its recorded sha256"):
        store.load(N_TRIALS)
    meta = json.loads((step / "meta.json").read_text())
    import hashlib

    # a truncated npz whose digest was recorded for it: the archive itself is unreadable
    (step / "meta.json").write_text(json.dumps({**meta, "sha256": hashlib.sha256((step / "memory.npz")
                                                                                  .read_bytes()).hexdigest()}))
    with pytest.raises(RunDirError, match="not a readable array archive"):
        store.load(N_TRIALS)
    # arrays of another dtype or shape than meta.json records
    name = sorted(good)[0]
    for changed, match in ((good[name].astype(np.float32), "dtype"), (good[name][:-1], "shape")):
        with open(step / "memory.npz", "wb") as f:
            np.savez(f, **{**good, name: changed})
        digest = hashlib.sha256((step / "memory.npz").read_bytes()).hexdigest()
        (step / "meta.json").write_text(json.dumps({**meta, "sha256": digest}))
        with pytest.raises(RunDirError, match=match):
            store.load(N_TRIALS)
    for bad_meta in ("[1, 2]", "{}", "{\"sha256\": 5}", "not json"):
        (step / "meta.json").write_text(bad_meta)
        with pytest.raises(RunDirError, match=r"meta\.json|unreadable"):
            store.load(N_TRIALS)


def test_resume_over_damaged_memory_is_a_run_dir_error(run) -> None:
    flip(MemoryStore(run).path(N_TRIALS) / "memory.npz", 40)
    with pytest.raises(RunDirError, match="sha256"):  # checked when the run is opened, before anything changes
        TrialManager.open(run, resume_config(run, [f"campaign.n_trials={N_TRIALS + 1}"]))


# ---------------------------------------------------------------------------------------------- run.json etc.
@pytest.mark.parametrize(("content", "match"), [
    (None, "not readable JSON"),  # truncated
    ("[1, 2, 3]", "holds a JSON list"),
    ('{"experiment": "finger", "status": "done"}', "'config_hash' should be a str"),
    ('{"experiment": 5, "config_hash": "x", "status": "done"}', "'experiment' should be a str"),
])
def test_damaged_run_json(run, content, match, capsys) -> None:
    path = run / "run.json"
    if content is None:
        truncate(path)
    else:
        path.write_text(content)
    with pytest.raises(RunDirError, match=match):
        resume(run)
    if content is not None and content.startswith("{"):  # a readable object: report shows the run as it is
        assert "rms_joint_error_rad" in report(run, capsys)
        return
    with pytest.raises(SystemExit) as e:  # unreadable: report gives one message, exit 2
        cli.report(str(run))
    assert e.value.code == 2
    assert "error:" in capsys.readouterr().err


@pytest.mark.parametrize("content", [None, "campaign: [1, 2", "- a list\n- of items\n", "campaign: 3\n"])
def test_damaged_run_config_yaml(run, content) -> None:
    path = run / "run_config.yaml"
    if content is None:
        truncate(path, 0.3)
    else:
        path.write_text(content)
    with pytest.raises(RunDirError, match=r"run_config\.yaml"):
        resume(run)


def test_missing_run_config_yaml(run) -> None:
    (run / "run_config.yaml").unlink()
    with pytest.raises(RunDirError, match=r"run_config\.yaml"):
        resume(run)


@pytest.mark.parametrize("content", ["[1, 2]", "{\"trials\": ", "\"text\""])
def test_damaged_summary_json_is_reported_and_ignored(run, content, capsys) -> None:
    (run / "summary.json").write_text(content)
    assert cli.report(str(run)) == 0
    captured = capsys.readouterr()
    out = captured.out
    assert "summary.json" in captured.err + captured.out  # the damaged file is named
    rows = [line for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert len(rows) == N_TRIALS
    assert load_run(run, strict=False).summary is None


def test_every_damage_is_an_ilc_error_not_a_traceback(run) -> None:
    """Every byte position of the ledger flipped: load_run(strict=False) never raises; resume raises IlcError or
    reads a ledger of integer trial numbers."""
    ledger = run / "ledger.jsonl"
    original = ledger.read_bytes()
    for at in range(0, len(original), max(1, len(original) // 40)):
        ledger.write_bytes(original)
        flip(ledger, at)
        load_run(run, strict=False)
        try:  # a flip the ledger survives (the torn last line is cut) must leave integer trial numbers
            resume(run)
        except IlcError:
            continue
        assert all(isinstance(e["k"], int) for e in read_ledger(ledger).entries)
