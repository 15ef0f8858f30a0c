"""The analysis notebooks executed on small runs and sweeps: ``python -m ilcframe.notebook`` as a user runs it (a
subprocess; once from the installed wheel, outside the checkout) on a whole-arm, a finger, a plugin's and a
synthetic run with 1-D/2-D/3-D signals and a failed trial, on a sweep, and the general notebook in Jupyter's way
(environment variables, in process). Each check reads the figures' metadata (which section, which metrics,
signals and channels each figure shows), so a notebook that silently skipped its plots fails. Then the CLI's
refusals (exit 2, one ``error:`` line) and a notebook that raises (exit 1, the partial notebook written)."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import numpy as np
import pytest
from _support import PLUGIN_SEARCHPATH, ROOT, campaign_overrides

pytestmark = pytest.mark.slow  # end-to-end: the fast tier (-m 'not slow') skips it

METRICS_PER_FIGURE, MAX_CHANNELS = 6, 16  # the general notebook's defaults (its parameters cell)


def _campaign(args: list[str], cwd: Path, env: dict[str, str] | None = None) -> None:
    full_env = {**os.environ, "MPLBACKEND": "Agg", **(env or {})}
    p = subprocess.run([sys.executable, "-m", "ilcframe", *args, "campaign.progress=false"], cwd=cwd,
                       capture_output=True, text=True, timeout=300, env=full_env)
    assert p.returncode == 0, p.stderr[-3000:]


@pytest.fixture(scope="session")
def finger_run(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("finger") / "run"
    _campaign(["experiment=finger", f"hydra.run.dir={d}", "campaign.n_trials=3"], d.parent)
    return d


@pytest.fixture(scope="session")
def finger_sweep(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("finger_sweep") / "sweep"
    _campaign(["-m", "experiment=finger", "learner.kLP=0.5,1.0", f"hydra.sweep.dir={d}", "campaign.n_trials=3",
               "hydra/launcher=basic"], d.parent)
    return d


@pytest.fixture(scope="session")
def wholearm_run(tmp_path_factory) -> Path:
    """The shipped whole-arm campaign, 2 trials (its plan made once, cached in the session's own plan dir)."""
    base = tmp_path_factory.mktemp("wholearm")
    d = base / "run"
    _campaign([*campaign_overrides("wholearm_asym_hexagon", base / "plans"), f"hydra.run.dir={d}",
               "campaign.n_trials=2"], base)
    return d


@pytest.fixture(scope="session")
def plugin_run(tmp_path_factory, plugin_env) -> Path:
    d = tmp_path_factory.mktemp("plugin_run") / "run"
    _campaign(["experiment=demo_oscillator", PLUGIN_SEARCHPATH, "campaign.n_trials=3", f"hydra.run.dir={d}"],
              d.parent, plugin_env)
    return d


def notebook_cli(args: list[str], cwd: Path, env: dict[str, str] | None = None,
                 python: list[str] | None = None) -> subprocess.CompletedProcess:
    """``python -m ilcframe.notebook ARGS`` in a subprocess, as a user runs it."""
    full_env = {**os.environ, **(env or {})}
    cmd = python or [sys.executable, "-m", "ilcframe.notebook"]
    return subprocess.run([*cmd, *args], cwd=cwd, capture_output=True, text=True, timeout=600, env=full_env)


def error_lines(p: subprocess.CompletedProcess) -> list[str]:
    return [line for line in p.stderr.splitlines() if line.startswith("error:")]


# ------------------------------------------------------------------------------------- the executed notebook
def executed(args: list[str], out: Path, cwd: Path, env: dict[str, str] | None = None):
    """``python -m ilcframe.notebook ARGS --out OUT`` must succeed with every cell run cleanly; the notebook."""
    p = notebook_cli([*args, "--out", str(out)], cwd=cwd, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    nb = read_nb(out)
    assert_executed_cleanly(nb)
    return nb


def read_nb(path: Path):
    return nbformat.read(str(path), as_version=4)


def outputs(nb) -> list:
    return [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]


def assert_executed_cleanly(nb) -> None:
    """No error output, and every code cell ran."""
    errors = [f"{o.ename}: {o.evalue}" for o in outputs(nb) if o.output_type == "error"]
    assert not errors, errors
    assert all(c.get("execution_count") for c in nb.cells if c.cell_type == "code")


def figures(nb) -> list[dict]:
    """One entry per image output: the cell id and the notebook's ``ilcframe`` metadata (what the figure shows)."""
    return [{"cell": c.get("id"), **o.get("metadata", {}).get("ilcframe", {})}
            for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
            if "image/png" in o.get("data", {})]


def text(nb) -> str:
    return "".join(o.get("text", "") + o.get("data", {}).get("text/plain", "") for o in outputs(nb))


def _declared(run_dir: Path) -> tuple[list[str], str]:
    summary = json.loads((run_dir / "summary.json").read_text())
    declared = list(summary["metrics"])
    info = json.loads((run_dir / "run.json").read_text())
    return declared, info.get("primary_metric") or declared[0]


def assert_run_figures(nb, run_dir: Path) -> None:
    """The run sections drew every declared metric (primary first, one figure per group of 6), every signal of the
    last ok trial with each of its (flattened) channels, and every signal's RMS per trial."""
    from ilcframe.recording import load_run

    declared, primary = _declared(run_dir)
    figs = figures(nb)
    metric_figs = [f for f in figs if f.get("section") == "metrics"]
    assert len(metric_figs) == math.ceil(len(declared) / METRICS_PER_FIGURE) >= 1
    drawn = [m for f in metric_figs for m in f["metrics"]]
    assert drawn[0] == primary and sorted(drawn) == sorted(declared)
    run = load_run(run_dir)
    last_ok = run.trials_ok()[-1]
    signals = run.trial(last_ok).signals
    assert signals
    by_signal = {f["signal"]: f for f in figs if f.get("section") == "signals"}
    assert set(by_signal) == set(signals)
    for name, arr in signals.items():
        width = int(np.prod(arr.shape[1:], dtype=int))
        assert len(by_signal[name]["channels"]) == min(width, MAX_CHANNELS), name
        assert last_ok in by_signal[name]["trials"]
    rms = [s for f in figs if f.get("section") == "signal_rms" for s in f["signals"]]
    assert sorted(rms) == sorted(signals)


def assert_sweep_figures(nb, sweep_dir: Path, swept: list[str]) -> None:
    """The sweep sections drew every declared metric per trial with a curve per job (primary first) and the last
    primary metric against each swept key, and showed the jobs table."""
    job = sorted(p.parent for p in sweep_dir.glob("*/run.json"))[0]
    declared, primary = _declared(job)
    figs = figures(nb)
    metric_figs = [f for f in figs if f.get("section") == "sweep_metrics"]
    assert len(metric_figs) == math.ceil(len(declared) / METRICS_PER_FIGURE)
    drawn = [m for f in metric_figs for m in f["metrics"]]
    assert drawn[0] == primary and sorted(drawn) == sorted(declared)
    keys = [f for f in figs if f.get("section") == "sweep_keys"]
    assert len(keys) == 1 and keys[0]["keys"] == swept and keys[0]["metric"] == primary
    sweep_cell = next(c for c in nb.cells if c.get("id") == "sweep")
    assert any("text/html" in o.get("data", {}) for o in sweep_cell.outputs)  # the jobs table


@pytest.fixture(scope="session")
def synthetic_run(tmp_path_factory) -> Path:
    """A run of no shipped layout, written through the public trial writer: 1-D, 2-D (named channels, one unit
    per channel), 3-D and 20-channel signals, an int signal; 7 declared metrics whose primary (run.json) is not
    the first; trial 2 failed."""
    from ilcframe.recording import write_trial
    from ilcframe.signals import TrialRecord

    d = tmp_path_factory.mktemp("synthetic") / "run"
    (d / "logs").mkdir(parents=True)
    t = np.linspace(0.0, 1.0, 21)
    declared = {"rms_m": "RMS error, m", "peak_m": "peak error, m",
                **{f"extra_{i}": f"another metric {i}, 1" for i in range(5)}}
    entries = []
    for k in (1, 2, 3):
        e = np.exp(-k) * np.sin(2 * np.pi * t)
        ok = k != 2
        signals = {"e": e, "pair": np.c_[e, 2 * e], "grid": e[:, None, None] * np.arange(6).reshape(1, 2, 3),
                   "wide": e[:, None] * np.arange(20), "count": np.arange(21)}
        metrics = {"rms_m": float(np.sqrt(np.mean(e**2))), "peak_m": float(np.abs(e).max()),
                   **{f"extra_{i}": float(i + k) for i in range(5)}}
        rec = TrialRecord(t=t, signals=signals, metrics=metrics, status="ok" if ok else "failed",
                          info={"units": {"e": "m", "pair": "m, N"}, "channel_names": {"pair": ["pos", "force"]}})
        rel = f"logs/trial_{k:06d}.mcap"
        sha = write_trial(d / rel, rec, k, {"experiment": "shapes"})
        entries.append({"k": k, "status": rec.status, "metrics": metrics,
                        "log": rel, "log_sha256": sha, "wall_s": 0.01, "fault": None if ok else "dropped"})
    (d / "ledger.jsonl").write_text("".join(json.dumps(e) + "\n" for e in entries))
    (d / "run.json").write_text(json.dumps({"experiment": "shapes_demo", "status": "done", "seed": 0,
                                            "n_trials": 3, "primary_metric": "peak_m"}))
    (d / "summary.json").write_text(json.dumps({
        "experiment": "shapes_demo", "status": "done", "n_trials": 3, "metrics": declared,
        "trials": [{"k": e["k"], "status": e["status"], **e["metrics"]} for e in entries]}))
    return d


# ------------------------------------------------------------------------------------ the notebooks executed
def test_general_notebook_in_jupyter_on_a_run_and_a_sweep(finger_run, finger_sweep, monkeypatch):
    from nbclient import NotebookClient

    nb = read_nb(ROOT / "analysis" / "convergence.ipynb")
    monkeypatch.setenv("ILCFRAME_RUN", str(finger_run))
    monkeypatch.setenv("ILCFRAME_SWEEP", str(finger_sweep))
    NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}}).execute()
    assert_executed_cleanly(nb)
    assert f"run {finger_run} | finger" in text(nb)  # the run given, not one of the sweep's jobs
    assert_run_figures(nb, finger_run)
    assert_sweep_figures(nb, finger_sweep, ["learner.kLP"])


def test_cli_on_a_wholearm_run_general_and_area_notebook(wholearm_run, tmp_path):
    out = tmp_path / "wholearm.ipynb"
    nb = executed([str(wholearm_run)], out, tmp_path)
    assert_run_figures(nb, wholearm_run)
    assert any(f.get("section") == "frames" for f in figures(nb))  # the camera frames the trials hold
    assert "no sweep given" in text(nb)
    assert nb.metadata["ilcframe"]["run"] == str(wholearm_run.resolve())

    area = tmp_path / "area.ipynb"
    nb = executed([str(wholearm_run), "--notebook", "wholearm"], area, tmp_path)
    assert len(figures(nb)) >= 5  # RMS per trial, poses, torques, velocity finger, contacts + frame


def _wheel_site(tmp_path: Path) -> Path:
    """ilcframe built as a wheel from a copy of the checkout and installed (no dependencies) into a directory."""
    src = tmp_path / "src"
    skip = shutil.ignore_patterns("__pycache__", "*.egg-info", ".ipynb_checkpoints", "build")
    for part in ("ilcframe", "conf", "analysis"):
        shutil.copytree(ROOT / part, src / part, ignore=skip)
    for f in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / f, src / f)
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "wheel", "--no-deps", "--no-build-isolation", "-w", str(tmp_path / "dist"), str(src)],
                   check=True, timeout=300, capture_output=True)
    wheel = next((tmp_path / "dist").glob("ilcframe-*.whl"))
    site = tmp_path / "site"
    subprocess.run([*pip, "install", "--no-deps", "--target", str(site), str(wheel)], check=True, timeout=300,
                   capture_output=True)
    return site


def test_cli_on_a_finger_run_from_the_installed_wheel(finger_run, tmp_path):
    site = _wheel_site(tmp_path)
    shipped = site / "ilcframe" / "analysis"
    assert sorted(p.name for p in shipped.glob("*.ipynb")) == sorted(
        ["convergence.ipynb", "wholearm.ipynb", "hand.ipynb", "tendon_finger.ipynb"])
    assert (shipped / "hand_support.py").is_file()
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    out = outside / "finger.ipynb"
    env = {"PYTHONPATH": os.pathsep.join(filter(None, [str(site), os.environ.get("PYTHONPATH")]))}
    p = notebook_cli([str(finger_run), "--out", str(out)], cwd=outside, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    nb = read_nb(out)
    assert Path(nb.metadata["ilcframe"]["source"]) == shipped / "convergence.ipynb"
    assert_executed_cleanly(nb)
    assert_run_figures(nb, finger_run)
    progress = [line for line in p.stderr.splitlines() if line.startswith("[")]
    n_code = sum(c.cell_type == "code" for c in nb.cells)
    assert len(progress) == n_code and progress[-1].startswith(f"[{n_code}/{n_code}]")  # a line per cell


def test_cli_on_a_sweep_dir_shows_the_sweep_and_its_best_job(finger_sweep, tmp_path):
    from ilcframe.recording import load_run

    last = {d.name: load_run(d).metrics["rms_joint_error_rad"].iloc[-1]
            for d in (p.parent for p in finger_sweep.glob("*/run.json"))}
    best = min(last, key=last.get)
    out = tmp_path / "sweep.ipynb"
    nb = executed([str(finger_sweep)], out, tmp_path)
    assert f"the run sections show job {best} " in text(nb)
    assert_run_figures(nb, finger_sweep / best)
    assert_sweep_figures(nb, finger_sweep, ["learner.kLP"])
    assert nb.metadata["ilcframe"]["sweep"] == str(finger_sweep.resolve())


def test_cli_on_a_plugin_experiment_run(plugin_run, plugin_env, tmp_path):
    out = tmp_path / "plugin.ipynb"
    nb = executed([str(plugin_run)], out, tmp_path, env=plugin_env)
    assert "demo_oscillator" in text(nb)
    assert_run_figures(nb, plugin_run)


def test_cli_on_a_run_with_3d_signals_a_failed_trial_and_a_primary_declared_second(synthetic_run, tmp_path):
    out = tmp_path / "synthetic.ipynb"
    nb = executed([str(synthetic_run)], out, tmp_path)
    assert_run_figures(nb, synthetic_run)  # peak_m first, 7 metrics in 2 figures, 3-D and wide signals
    by_signal = {f["signal"]: f for f in figures(nb) if f.get("section") == "signals"}
    assert by_signal["grid"]["channels"] == ["grid[0,0]", "grid[0,1]", "grid[0,2]", "grid[1,0]", "grid[1,1]",
                                             "grid[1,2]"]
    assert by_signal["pair"]["channels"] == ["pos", "force"]
    assert by_signal["e"]["trials"] == [1, 3]  # the ok trials
    assert "wide: 20 channels, the first 16 drawn" in text(nb)


def test_cli_tendon_notebook_on_a_tendon_ilc_run(tmp_path):
    run = tmp_path / "run"
    _campaign(["experiment=tendon_tap_ilc", f"hydra.run.dir={run}", "campaign.n_trials=2"], tmp_path)
    out = tmp_path / "tendon.ipynb"
    nb = executed([str(run), "--notebook", "tendon_finger"], out, tmp_path)
    assert "no tap runs" in text(nb)  # a tendon_tap_ilc run feeds the learning section only
    ilc_cell = next(c for c in nb.cells if c.cell_type == "code" and c.source.startswith("if ILC:"))
    assert sum("image/png" in o.get("data", {}) for o in ilc_cell.outputs) == 1


# --------------------------------------------------------------------------------------------- the refusals
def test_cli_refuses_a_dir_that_is_neither_a_run_nor_a_sweep(tmp_path):
    odd = tmp_path / "odd"
    (odd / "sub").mkdir(parents=True)
    (odd / "notes.txt").write_text("not a run")
    out = tmp_path / "x.ipynb"
    p = notebook_cli([str(odd), "--out", str(out)], cwd=tmp_path)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == error_lines(p)
    assert len(error_lines(p)) == 1 and "neither a run dir" in p.stderr and str(odd) in p.stderr
    assert not out.exists()
    p = notebook_cli([str(tmp_path / "missing"), "--out", str(out)], cwd=tmp_path)
    assert p.returncode == 2 and len(error_lines(p)) == 1 and "does not exist" in p.stderr


def test_cli_refuses_an_output_dir_that_does_not_exist_and_another_areas_notebook(finger_run, tmp_path):
    p = notebook_cli([str(finger_run), "--out", str(tmp_path / "no" / "such" / "x.ipynb")], cwd=tmp_path)
    assert p.returncode == 2 and p.stderr.strip().splitlines() == error_lines(p)
    assert "does not exist" in p.stderr and str(tmp_path / "no" / "such") in p.stderr
    p = notebook_cli([str(finger_run), "--notebook", "wholearm", "--out", str(tmp_path / "x.ipynb")], cwd=tmp_path)
    assert p.returncode == 2 and len(error_lines(p)) == 1
    assert "'finger'" in p.stderr and "leave out --notebook" in p.stderr


def test_cli_names_the_extra_to_install_when_nbclient_is_missing(finger_run, tmp_path):
    blocked = ("import sys; sys.modules['nbclient'] = None; from ilcframe.notebook import main; "
               "sys.exit(main(sys.argv[1:]))")
    p = notebook_cli([str(finger_run), "--out", str(tmp_path / "x.ipynb")], cwd=tmp_path,
                     python=[sys.executable, "-c", blocked])
    assert p.returncode == 2 and p.stderr.strip().splitlines() == error_lines(p)
    assert "missing: nbclient" in p.stderr and "pip install 'ilcframe[analysis]'" in p.stderr


def test_cli_a_cell_that_raises_is_named_and_the_partial_notebook_written(finger_run, tmp_path):
    damaged = tmp_path / "damaged"
    shutil.copytree(finger_run, damaged)
    log = damaged / "logs" / "trial_000003.mcap"
    data = bytearray(log.read_bytes())
    data[len(data) // 2] ^= 0xFF  # the ledger's digest no longer matches
    log.write_bytes(bytes(data))
    out = tmp_path / "partial.ipynb"
    p = notebook_cli([str(damaged), "--out", str(out)], cwd=tmp_path)
    assert p.returncode == 1
    assert len(error_lines(p)) == 1 and p.stderr.strip().splitlines()[-1] == error_lines(p)[0]
    line = error_lines(p)[0]
    assert "[signals]" in line and "raised CorruptTrialError" in line and str(out) in line
    nb = read_nb(out)
    cells = [c for c in nb.cells if c.cell_type == "code"]
    failed = next(i for i, c in enumerate(cells) if c.get("id") == "signals")
    assert [o.ename for o in cells[failed].outputs if o.output_type == "error"] == ["CorruptTrialError"]
    assert all(c.get("execution_count") for c in cells[:failed])  # what ran before is kept, figures included
    assert any(f.get("section") == "metrics" for f in figures(nb))
    assert not any(c.get("execution_count") or c.outputs for c in cells[failed + 1:])  # nothing ran after


def test_cli_help_says_what_it_does(tmp_path):
    p = notebook_cli(["--help"], cwd=tmp_path)
    assert p.returncode == 0
    for words in ("RUN_OR_SWEEP_DIR", "--out", "--notebook", "--timeout", "convergence", "wholearm", "hand",
                  "tendon_finger", "sweep.json", "run.json", "ilcframe[analysis]", "Exit codes", "partly executed"):
        assert words in p.stdout, words
