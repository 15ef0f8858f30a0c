"""analysis/wholearm.ipynb executes headless on a small whole-arm campaign and a small kLT sweep (from logs alone)."""

from __future__ import annotations

import os

import nbformat
import pytest
from _support import ROOT, run_cli
from nbclient import NotebookClient

SMALL = [
    "experiment=wholearm_asym_hexagon",
    "campaign.progress=false",
    "reference.kind=push",
    "reference.push.move_s=0.5",
    "reference.push.duration_s=1.0",
    "trial.camera_rate_hz=20",
]


@pytest.mark.slow
def test_wholearm_notebook_runs_on_a_run_and_a_sweep(tmp_path):
    run, sweep = tmp_path / "run", tmp_path / "sweep"
    p = run_cli([*SMALL, f"hydra.run.dir={run}", "campaign.n_trials=3"], cwd=ROOT)
    assert p.returncode == 0, p.stderr
    # two jobs, run one after the other in this process (the experiment's default launcher, joblib, would start
    # a worker process per job: slower on a 2-core test machine)
    p = run_cli(
        [
            "-m",
            *SMALL,
            "learner.kLT=0.05,0.3",
            f"hydra.sweep.dir={sweep}",
            "campaign.n_trials=3",
            "hydra/launcher=basic",
        ],
        cwd=ROOT,
    )
    assert p.returncode == 0, p.stderr
    assert sorted(d.name for d in sweep.iterdir() if d.is_dir()) == ["0", "1"]
    nb = nbformat.read(ROOT / "analysis" / "wholearm.ipynb", as_version=4)
    os.environ["ILCFRAME_RUN"], os.environ["ILCFRAME_SWEEP"] = str(run), str(sweep)
    try:  # the timeout (per cell) only guards against a hung kernel; how long the notebook takes is a benchmark's
        NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}}).execute()
    finally:
        del os.environ["ILCFRAME_RUN"], os.environ["ILCFRAME_SWEEP"]
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 6  # RMS per trial, poses, torques, velocity finger, contacts + frame, sweep
    tables = [o for o in outputs if "text/html" in o.get("data", {})]
    assert len(tables) >= 2  # first/last summary and the sweep table
