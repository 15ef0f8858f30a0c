"""analysis/tendon_finger.ipynb executes headless on small campaigns written through the trial manager, and the
paper's claims it shows are true or false as the numbers in the runs' logs say (recomputed here from the per-trial
metrics and the recorded joint angles, independently of ilcframe.tendon.results)."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import nbformat
import numpy as np
import pytest
from nbclient import NotebookClient
from omegaconf import OmegaConf

from ilcframe import rundir
from ilcframe.recording import load_run

ROOT = Path(__file__).resolve().parents[2]
JOINTS = ("mcp", "pip", "dip")
#: what the notebook's claims cell computed, printed by a cell the test appends (the notebook's own names)
CLAIMS_PROBE = "import json as _json\nprint(_json.dumps(paper_claims(table, settling).to_dict(orient='records')))"


def log_numbers(run_dir: Path) -> dict[str, float]:
    """Each claim's number for one run, from its logs: summed terminal variance (rad^2, ddof = 1), mean |DIP
    terminal error| (rad), mean RMS distance to the target (rad), and the settling time of the mean trajectory (s:
    the first time after which every joint's mean stays within the success tolerance of its target; inf if never)."""
    run = load_run(run_dir)
    m = run.metrics[run.metrics["status"] == "ok"]
    task = OmegaConf.load(run_dir / rundir.RUN_CONFIG)["task"]  # the config the trial manager saved
    target, tol = np.radians(task["target_deg"]), float(task["success_tol_rad"])
    records = [run.trial(k) for k in run.trials_ok()]
    mean = np.mean([r.signals["theta"] for r in records], axis=0)  # (N+1, 3)
    inside = np.all(np.abs(mean - target) < tol, axis=1)
    outside = np.flatnonzero(~inside)
    t = records[0].t
    settle = np.inf if not inside[-1] else (t[outside[-1] + 1] if outside.size else t[0])
    return {
        "variance": sum(float(np.var(m[f"terminal_error_{j}_rad"].to_numpy(float), ddof=1)) for j in JOINTS),
        "dip": float(np.mean(np.abs(m["terminal_error_dip_rad"].to_numpy(float)))),
        "rms": float(m["rms_joint_error_rad"].mean()),
        "settling": float(settle),
    }


@pytest.mark.slow
def test_tendon_notebook_runs_on_small_campaigns(tmp_path):
    nb = nbformat.read(ROOT / "analysis" / "tendon_finger.ipynb", as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell(CLAIMS_PROBE))
    os.environ["ILCFRAME_TENDON_DEMO"] = str(tmp_path)
    try:  # the timeout only guards against a hung kernel
        NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}}).execute()
    finally:
        del os.environ["ILCFRAME_TENDON_DEMO"]
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 3  # Fig. 2, terminal-error histograms, ILC curve
    html = "".join(o.get("data", {}).get("text/html", "") for o in outputs)
    assert "speedup_vs_paper" in html
    assert (tmp_path / "tendon_tap_ilqg" / "demo" / "logs" / "trial_000004.mcap").exists()

    # the claims: each one's number against its threshold, from the logs (the demo's numbers mean nothing, so a
    # claim may hold or not: what is checked is that the notebook says which, correctly)
    claims = json.loads(nb.cells[-1].outputs[0]["text"])
    numbers = {n: log_numbers(tmp_path / f"tendon_tap_{n}" / "demo") for n in ("ilqg", "mppi", "fbsde")}
    which = {
        "FBSDE has the lowest terminal variance": ("variance", "fbsde", "<"),
        "iLQG is worst on the DIP joint": ("dip", "ilqg", ">"),
        "MPPI converges fastest": ("settling", "mppi", "<"),
        "MPPI converges fastest (lowest RMS distance to the target)": ("rms", "mppi", "<"),
    }
    assert [c["claim"] for c in claims] == list(which)
    for c in claims:
        number, subject, relation = which[c["claim"]]
        own = numbers[subject][number]
        others = [numbers[n][number] for n in numbers if n != subject]
        threshold = min(others) if relation == "<" else max(others)
        assert (c["subject"], c["relation"]) == (subject, relation), c
        assert c["value"] == pytest.approx(own, rel=1e-9) and c["threshold"] == pytest.approx(threshold, rel=1e-9), c
        assert c["holds"] == (own < threshold if relation == "<" else own > threshold), c
        # and the table the notebook displays says the same (pandas shortens a long claim's text there)
        assert re.search(rf"<td>{re.escape(c['claim'][:40])}[^<]*</td>\s*<td>{c['holds']}</td>", html), c["claim"]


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
