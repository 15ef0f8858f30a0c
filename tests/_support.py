"""Test support importable from every test module (tests/ is on pytest's pythonpath)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"

os.environ.setdefault("MPLBACKEND", "Agg")


def compose_config(overrides: list[str] | None = None, return_hydra_config: bool = False) -> DictConfig:
    from ilcframe.config.store import compose_config as compose

    return compose("config", list(overrides or []), return_hydra_config=return_hydra_config)


def simulate_state_space(A, B, C, u):
    """Outputs y(0..len(u)-1) of x' = A x + B u, y = C x from x(0) = 0, time-first: a plain loop, independent of
    ilcframe's lifted matrices (the reference the learning-law tests check them against)."""
    x = np.zeros(A.shape[0])
    ys = []
    for t in range(u.shape[0]):
        ys.append(C @ x)
        x = A @ x + B @ u[t]
    return np.array(ys)


def campaign_overrides(experiment: str, cache) -> list[str]:
    """A shipped campaign's overrides for an in-process run: no progress bar, plans cached under ``cache``."""
    return [f"experiment={experiment}", "campaign.progress=false", f"reference.plan.cache_dir={cache}"]


def run_trials(overrides: list[str], n_trials: int, seed: int = 0) -> dict[str, np.ndarray]:
    """Trials 1..n_trials of the composed experiment, in process (build, run_trial, learner.update, as the trial
    manager does, without the run dir): per-trial metrics as arrays (n_trials,). Every trial must succeed."""
    from ilcframe.experiment import build_experiment
    from ilcframe.runner.seeding import trial_rng

    exp = build_experiment(compose_config(overrides))
    memory = exp.learner.initial()
    metrics = []
    for k in range(1, n_trials + 1):
        rec = exp.run_trial(memory, k, trial_rng(seed, k))
        assert rec.status == "ok", f"trial {k}: {rec.info}"
        metrics.append(rec.metrics)
        memory = exp.learner.update(memory, rec, k)
    return {key: np.array([m[key] for m in metrics]) for key in metrics[0]}


def run_cli(args: list[str], cwd: Path, timeout: float = 120, env: dict[str, str] | None = None,
            **kw) -> subprocess.CompletedProcess:
    """Run ``python -m ilcframe ARGS`` in a subprocess, as a user would (``env``: variables to add)."""
    env = {**os.environ, "MPLBACKEND": "Agg", **(env or {})}
    return subprocess.run([sys.executable, "-m", "ilcframe", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env, **kw)


PLUGIN = ROOT / "tests" / "plugin_pkg"
PLUGIN_SEARCHPATH = "hydra.searchpath=[pkg://ilcframe_demo_plugin.conf]"


def install_plugin(target: Path) -> dict[str, str]:
    """Install tests/plugin_pkg (a lab's own experiment package) into ``target``, not into the test venv, so
    tests running in parallel never see it come and go; returns the environment that puts it on the path."""
    import shutil

    src = target / "src"  # built from a copy: a build in tests/plugin_pkg itself would race with another worker's
    shutil.copytree(PLUGIN, src, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "install", "--no-deps", "--no-build-isolation", "--target", str(target / "site"), str(src)],
                   check=True, timeout=300, capture_output=True)
    target = target / "site"
    return {"PYTHONPATH": os.pathsep.join(filter(None, [str(target), os.environ.get("PYTHONPATH")]))}


def _ledger_len(run: Path) -> int:
    try:
        return (run / "ledger.jsonl").read_text().count("\n")
    except OSError:
        return 0


def _spawn(args: list[str]) -> subprocess.Popen:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.Popen([sys.executable, "-m", "ilcframe", *args], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _kill_after_progress(proc: subprocess.Popen, run: Path, rng, max_delay_s: float) -> bool:
    """Wait until one more trial commits, then a random delay inside the next one, then SIGKILL.

    Returns False if the campaign finished first."""
    import signal
    import time

    start = _ledger_len(run)
    deadline = time.monotonic() + 60
    while _ledger_len(run) <= start and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.002)
    time.sleep(rng.uniform(0.0, max_delay_s))
    if proc.poll() is not None:
        return False
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return True


def kill_and_resume(run: Path, args: list[str], rng, max_delay_s: float) -> int:
    """Start ``python -m ilcframe ARGS`` in ``run``, SIGKILL it at seeded random moments and resume it each time
    (``resume=<run>``) until it finishes. Returns the number of kills; asserts the final process succeeded."""
    kills = 0
    proc = _spawn([f"hydra.run.dir={run}", *args])
    while _kill_after_progress(proc, run, rng, max_delay_s):
        kills += 1
        proc = _spawn([f"resume={run}", "campaign.progress=false"])
    assert proc.returncode == 0
    return kills


def ledger_entries(run: Path) -> list[dict]:
    import json

    return [json.loads(x) for x in (run / "ledger.jsonl").read_text().splitlines()]


def assert_runs_identical(a: Path, b: Path, n_trials: int) -> None:
    """Ledger metrics and statuses, every MCAP log's sha256 and every memory step's arrays equal, bit for bit."""
    import numpy as np

    ea_all, eb_all = ledger_entries(a), ledger_entries(b)
    assert [e["k"] for e in eb_all] == list(range(1, n_trials + 1))
    for ea, eb in zip(ea_all, eb_all, strict=True):
        assert ea["metrics"] == eb["metrics"]  # floats compared exactly
        assert ea["log_sha256"] == eb["log_sha256"]
        assert ea["status"] == eb["status"]
    for k in range(n_trials + 1):
        za = np.load(a / "memory" / f"{k:06d}" / "memory.npz")
        zb = np.load(b / "memory" / f"{k:06d}" / "memory.npz")
        assert za.files == zb.files
        for name in za.files:
            assert za[name].tobytes() == zb[name].tobytes(), (k, name)
    assert not list((b / "logs").glob("*.partial"))


def dynamic_window(n: int, dynamic: slice, constant: slice) -> tuple[np.ndarray, np.ndarray]:
    """(mode, constant_torque) of n samples: dynamic over ``dynamic``, a constant-torque window over ``constant``."""
    from ilcframe.wholearm.mechanics.modes import ManipulationMode

    mode = np.zeros(n, dtype=int)
    mode[dynamic] = ManipulationMode.DYNAMIC
    const = np.zeros(n, dtype=bool)
    const[constant] = True
    return mode, const


def impulse_lifted(A, B, C, D, n, shift):
    """G (n p, n m) column by column: the simulated response y(shift .. shift+n-1) to a unit impulse in u(j)_c, by
    a plain loop (x' = A x + B u, y = C x + D u), independent of lifted.py and structured.py."""
    m, p = B.shape[1], C.shape[0]
    G = np.zeros((n * p, n * m))
    for j in range(n):
        for c in range(m):
            x, ys = np.zeros(A.shape[0]), []
            for t in range(n + shift):
                ut = np.zeros(m)
                if t == j:
                    ut[c] = 1.0
                ys.append(C @ x + (0 if D is None else D @ ut))
                x = A @ x + B @ ut
            G[:, j * m + c] = np.array(ys)[shift:].reshape(-1)
    return G
