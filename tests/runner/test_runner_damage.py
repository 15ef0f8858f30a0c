"""Damaged run dirs, through the commands a user types: ``resume=`` and ``report=`` each give one ``error:`` line
(exit 2) naming what is damaged, or a correct result; and no file that held recorded data is gone afterwards.

"Gone" is judged by inode: a log, memory step or ledger moved aside (``uncommitted/``) or kept by a hard link
keeps its inode; one deleted and written again, even with the same bytes, does not. Each damage is applied to a copy
of one 3-trial finger run; a correct resume to 4 trials must equal a run of 4 trials that was never damaged.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from _support import ROOT, assert_runs_identical, run_cli

pytestmark = pytest.mark.slow  # two dozen CLI calls; the fast tier (-m "not slow") skips it

ARGS = ["experiment=finger", "campaign.progress=false", "plant.physics_dt=0.002", "plant.control_dt=0.01"]


def truncate(path: Path, keep: float = 0.5) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def tear_ledger(run: Path) -> None:  # a crash in the middle of appending trial 3's line
    data = (run / "ledger.jsonl").read_bytes()
    (run / "ledger.jsonl").write_bytes(data[: data.rindex(b"\n", 0, len(data) - 1) + 30])


def garbage_mid_ledger(run: Path) -> None:
    lines = (run / "ledger.jsonl").read_text().splitlines(keepends=True)
    lines[1] = '{"k": 2, "status": "ok", garbage\n'
    (run / "ledger.jsonl").write_text("".join(lines))


def flip_byte(path: Path, at: int = 60) -> None:
    data = bytearray(path.read_bytes())
    data[at] ^= 0xFF
    path.write_bytes(bytes(data))


#: name -> (damage, resume: "ok" or the text its one error line must hold, report: "ok" or the error text)
DAMAGES = {
    "run.json truncated": (lambda r: truncate(r / "run.json"), "run.json", "run.json"),
    "run.json empty": (lambda r: (r / "run.json").write_bytes(b""), "run.json", "run.json"),
    "run_config.yaml garbage": (lambda r: (r / "run_config.yaml").write_text("{: [\n"), "run_config.yaml", "ok"),
    "run_config.yaml missing": (lambda r: (r / "run_config.yaml").unlink(), "run_config.yaml", "ok"),
    "ledger torn": (tear_ledger, "ok", "ok"),
    "ledger garbage mid-file": (garbage_mid_ledger, "line 2 is damaged", "ok"),
    "ledger missing": (lambda r: (r / "ledger.jsonl").unlink(), "ledger lines are lost", "record of the committed"),
    "memory pointer dangling": (lambda r: (r / "memory" / "last").write_text("000009\n"), "ok", "ok"),
    "a memory file changed": (lambda r: flip_byte(r / "memory" / "000003" / "memory.npz"), "sha256", "ok"),
    "memory/ missing": (lambda r: shutil.rmtree(r / "memory"), "memory is missing", "ok"),
    "an MCAP log truncated": (lambda r: truncate(r / "logs" / "trial_000002.mcap"), "ok", "ok"),
    "summary.json and .hydra/ missing": (lambda r: ((r / "summary.json").unlink(), shutil.rmtree(r / ".hydra")),
                                         "ok", "ok"),
    "ledger and summary missing": (lambda r: ((r / "ledger.jsonl").unlink(), (r / "summary.json").unlink()),
                                   "ledger lines are lost", "record of the committed"),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("runs")
    for name, n in (("three", 3), ("four", 4)):
        p = run_cli([f"hydra.run.dir={base / name}", *ARGS, f"campaign.n_trials={n}"], cwd=ROOT)
        assert p.returncode == 0, p.stderr[-2000:]
    return base / "three", base / "four"


def _data_inodes(run: Path) -> dict[int, str]:
    return {p.stat().st_ino: str(p.relative_to(run)) for p in run.rglob("*")
            if p.is_file() and (p.suffix in (".mcap", ".npz") or p.name in ("meta.json", "ledger.jsonl"))}


def _one_error(p, expected: str) -> None:
    errors = [line for line in p.stderr.splitlines() if line.startswith("error:")]
    assert p.returncode == 2 and len(errors) == 1 and "Traceback" not in p.stderr, p.stderr[-2000:]
    assert expected in errors[0], errors[0]


@pytest.mark.parametrize("name", list(DAMAGES))
def test_resume_and_report_of_a_damaged_run(tmp_path, runs, name):
    three, four = runs
    damage, on_resume, on_report = DAMAGES[name]
    run = tmp_path / "run"
    shutil.copytree(three, run)
    damage(run)
    before = _data_inodes(run)

    p = run_cli([f"report={run}"], cwd=ROOT)
    if on_report == "ok":
        assert p.returncode == 0 and "rms_joint_error_rad" in p.stdout, p.stderr[-2000:]
    else:
        _one_error(p, on_report)

    p = run_cli([f"resume={run}", "campaign.n_trials=4", "campaign.progress=false"], cwd=ROOT)
    if on_resume == "ok":
        assert p.returncode == 0, p.stderr[-2000:]
        assert_runs_identical(four, run, 4)
    else:
        _one_error(p, on_resume)
    gone = [before[i] for i in set(before) - set(_data_inodes(run))]
    assert not gone, f"{name}: files that held data are gone: {gone}"
