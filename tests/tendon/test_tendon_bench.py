"""`python -m ilcframe.bench tendon` runs campaigns through the trial manager and reports them (reduced settings)."""

from __future__ import annotations

import json

import pytest

from ilcframe.tendon.bench import main, newest_runs
from ilcframe.tendon.results import PAPER_WALL_S


@pytest.mark.slow
def test_tendon_bench_prints_a_line_per_campaign_and_the_throughput(capsys, tmp_path):
    main(
        [
            "--experiments",
            "tendon_tap_ilqg,tendon_tap_ilc",
            "--n-trials",
            "2",
            "--run-root",
            str(tmp_path),
        ]
    )
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines() if x.startswith("{")]
    taps = [x for x in lines if x["bench"] == "tendon"]
    assert [x["experiment"] for x in taps] == ["tendon_tap_ilqg", "tendon_tap_ilc"]
    for x in taps:
        assert x["status"] == "done" and x["n_trials"] == 2 and x["summary"]["n_trials"] == 2
        assert x["paper_wall_s"] == PAPER_WALL_S["ilqg"] and x["wall_s"] > 0
    (tp,) = [x for x in lines if x["bench"] == "tendon_mppi_throughput"]
    assert tp["sample_steps"] == 2000 * 20 * 30 and tp["sample_steps_per_s"] > 0
    assert set(newest_runs(tmp_path)) == {"ilqg", "ilc"}  # what the notebook reads
