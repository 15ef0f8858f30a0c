"""analysis/convergence.ipynb executes headless on a small campaign and a small sweep."""

from __future__ import annotations

import os

import nbformat
from _support import ROOT, run_cli
from nbclient import NotebookClient


def test_convergence_notebook_runs_on_a_run_and_a_sweep(tmp_path):
    run, sweep = tmp_path / "run", tmp_path / "sweep"
    args = ["experiment=finger", f"hydra.run.dir={run}", "campaign.n_trials=4", "campaign.progress=false"]
    assert run_cli(args, cwd=ROOT).returncode == 0
    p = run_cli(["-m", "experiment=finger", "learner.kLP=0.5,1.0", f"hydra.sweep.dir={sweep}", "campaign.n_trials=3",
                 "campaign.progress=false"], cwd=ROOT)
    assert p.returncode == 0, p.stderr
    nb = nbformat.read(ROOT / "analysis" / "convergence.ipynb", as_version=4)
    os.environ["ILCFRAME_RUN"], os.environ["ILCFRAME_SWEEP"] = str(run), str(sweep)
    try:
        NotebookClient(nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}}).execute()
    finally:
        del os.environ["ILCFRAME_RUN"], os.environ["ILCFRAME_SWEEP"]
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 4  # RMS per trial, error over time, feedforward, sweep curves
