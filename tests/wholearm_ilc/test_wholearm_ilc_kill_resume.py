"""A whole-arm campaign killed with SIGKILL during its trials and resumed ends bit-identical to an uninterrupted one.

Real subprocesses (``python -m ilcframe experiment=wholearm_asym_hexagon``, the short push reference, few trials),
killed at seeded random instants after a trial commits; each resume must discard the half-done trial and continue.
Compared exactly: every ledger entry's metrics and status, the sha256 of every MCAP log (signals, camera frames),
every memory step (all learner state: both feedforwards, the secant's points, the update count).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from _support import ROOT, run_cli

N_TRIALS = 5
ARGS = [
    "experiment=wholearm_asym_hexagon",
    f"campaign.n_trials={N_TRIALS}",
    "campaign.progress=false",
    "reference.kind=push",
    "reference.push.move_s=0.5",
    "reference.push.duration_s=1.0",
    "trial.camera_rate_hz=20",
]


def _ledger_len(run: Path) -> int:
    try:
        return (run / "ledger.jsonl").read_text().count("\n")
    except OSError:
        return 0


def _spawn(args: list[str]) -> subprocess.Popen:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.Popen(
        [sys.executable, "-m", "ilcframe", *args],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def _kill_after_progress(proc: subprocess.Popen, run: Path, rng: np.random.Generator) -> bool:
    """Wait for one more committed trial, then a random delay inside the next one, then SIGKILL."""
    start = _ledger_len(run)
    deadline = time.monotonic() + 60
    while _ledger_len(run) <= start and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.002)
    time.sleep(rng.uniform(0.0, 0.25))
    if proc.poll() is not None:
        return False
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return True


def _entries(run: Path) -> list[dict]:
    return [json.loads(x) for x in (run / "ledger.jsonl").read_text().splitlines()]


def test_wholearm_sigkill_then_resume_is_bit_identical(tmp_path):
    straight = tmp_path / "straight"
    done = run_cli([f"hydra.run.dir={straight}", *ARGS], cwd=ROOT)
    assert done.returncode == 0, done.stderr

    killed = tmp_path / "killed"
    rng = np.random.default_rng(5)
    kills = 0
    proc = _spawn([f"hydra.run.dir={killed}", *ARGS])
    while _kill_after_progress(proc, killed, rng):
        kills += 1
        proc = _spawn([f"resume={killed}", "campaign.progress=false"])
    assert proc.returncode == 0
    assert kills >= 2, "the campaign finished before it could be killed twice"

    a, b = _entries(straight), _entries(killed)
    assert [e["k"] for e in b] == list(range(1, N_TRIALS + 1))
    for ea, eb in zip(a, b, strict=True):
        assert ea["metrics"] == eb["metrics"]
        assert ea["log_sha256"] == eb["log_sha256"]
        assert ea["status"] == eb["status"]
    for k in range(N_TRIALS + 1):
        za = np.load(straight / "memory" / f"{k:06d}" / "memory.npz")
        zb = np.load(killed / "memory" / f"{k:06d}" / "memory.npz")
        assert za.files == zb.files and "tau_T_prev" in za.files
        for name in za.files:
            assert za[name].tobytes() == zb[name].tobytes(), (k, name)
    assert not list((killed / "logs").glob("*.partial"))
