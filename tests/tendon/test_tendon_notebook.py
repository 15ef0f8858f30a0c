"""analysis/tendon_finger.ipynb executes headless on small campaigns written through the trial manager."""

from __future__ import annotations

import os
from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[2]


def test_tendon_notebook_runs_on_small_campaigns(tmp_path):
    nb = nbformat.read(ROOT / "analysis" / "tendon_finger.ipynb", as_version=4)
    os.environ["ILCFRAME_TENDON_DEMO"] = str(tmp_path)
    try:
        NotebookClient(nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}}).execute()
    finally:
        del os.environ["ILCFRAME_TENDON_DEMO"]
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 3  # Fig. 2, terminal-error histograms, ILC curve
    html = "".join(o.get("data", {}).get("text/html", "") for o in outputs)
    assert "speedup_vs_paper" in html and "MPPI converges fastest" in html
    assert (tmp_path / "tendon_tap_ilqg" / "demo" / "logs" / "trial_000004.mcap").exists()


def test_newest_runs_picks_the_newest_complete_run_per_experiment(tmp_path):
    import json

    from ilcframe.tendon.bench import newest_runs

    for exp, stamp, status in [
        ("tendon_tap_ilqg", "2026-01-01", "done"),
        ("tendon_tap_ilqg", "2026-01-02", "done"),
        ("tendon_tap_ilqg", "2026-01-03", "running"),
        ("tendon_tap_mppi_tuned", "x", "done"),
        ("other", "y", "done"),
    ]:
        d = tmp_path / exp / stamp
        d.mkdir(parents=True)
        (d / "run.json").write_text(json.dumps({"status": status}))
    runs = newest_runs(tmp_path)
    assert runs == {
        "ilqg": tmp_path / "tendon_tap_ilqg" / "2026-01-02",
        "mppi_tuned": tmp_path / "tendon_tap_mppi_tuned" / "x",
    }
