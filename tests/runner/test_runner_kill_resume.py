"""A campaign killed with SIGKILL at arbitrary moments and resumed ends bit-identical to an uninterrupted one.

Real subprocesses (``python -m ilcframe``), killed at seeded random instants while trials are being run, logged and
committed; each resume must discard the half-done trial and continue. Compared: every ledger entry (metrics and
the sha256 of every MCAP log), every memory step (array bytes), and summary.json's trials.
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

N_TRIALS = 8
ARGS = ["experiment=finger", f"campaign.n_trials={N_TRIALS}", "campaign.progress=false"]


def _ledger_len(run: Path) -> int:
    try:
        return (run / "ledger.jsonl").read_text().count("\n")
    except OSError:
        return 0


def _spawn(args: list[str]) -> subprocess.Popen:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.Popen([sys.executable, "-m", "ilcframe", *args], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _kill_after_progress(proc: subprocess.Popen, run: Path, rng: np.random.Generator) -> bool:
    """Wait until one more trial commits, then a random extra delay, then SIGKILL. False if it finished first."""
    start = _ledger_len(run)
    deadline = time.monotonic() + 60
    while _ledger_len(run) <= start and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.002)
    time.sleep(rng.uniform(0.0, 0.06))  # somewhere inside the next trial, its log write or its commit
    if proc.poll() is not None:
        return False
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return True


def _entries(run: Path) -> list[dict]:
    return [json.loads(x) for x in (run / "ledger.jsonl").read_text().splitlines()]


def test_sigkill_then_resume_is_bit_identical(tmp_path):
    straight = tmp_path / "straight"
    done = run_cli([f"hydra.run.dir={straight}", *ARGS], cwd=ROOT)
    assert done.returncode == 0, done.stderr

    killed = tmp_path / "killed"
    rng = np.random.default_rng(2024)
    kills = 0
    proc = _spawn([f"hydra.run.dir={killed}", *ARGS])
    while _kill_after_progress(proc, killed, rng):
        kills += 1
        proc = _spawn([f"resume={killed}", "campaign.progress=false"])
    assert proc.returncode == 0
    assert kills >= 3, "the campaign finished before it could be killed a few times"

    a, b = _entries(straight), _entries(killed)
    assert [e["k"] for e in b] == list(range(1, N_TRIALS + 1))
    for ea, eb in zip(a, b, strict=True):
        assert ea["metrics"] == eb["metrics"]  # floats compared exactly
        assert ea["log_sha256"] == eb["log_sha256"]  # every MCAP log byte-identical
        assert ea["status"] == eb["status"]
    for k in range(N_TRIALS + 1):
        za = np.load(straight / "memory" / f"{k:06d}" / "memory.npz")
        zb = np.load(killed / "memory" / f"{k:06d}" / "memory.npz")
        assert za.files == zb.files
        for name in za.files:
            assert za[name].tobytes() == zb[name].tobytes(), (k, name)
    sa = json.loads((straight / "summary.json").read_text())
    sb = json.loads((killed / "summary.json").read_text())
    assert sa["trials"] == sb["trials"] and sb["status"] == "done"
    assert not list((killed / "logs").glob("*.partial"))
    assert not [p for p in (killed / "memory").iterdir() if p.name.startswith(".tmp")]
