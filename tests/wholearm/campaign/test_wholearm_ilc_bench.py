"""`python -m ilcframe.bench wholearm` runs and reports its three JSON lines (reduced: the push reference, 1 trial)."""

from __future__ import annotations

import json

from ilcframe.wholearm.bench.campaign import main


def test_wholearm_bench_prints_its_figures(capsys):
    main(
        [
            "--trials",
            "1",
            "--campaign-trials",
            "2",
            "--override",
            "reference.kind=push",
            "--override",
            "reference.push.duration_s=1.0",
            "--override",
            "reference.push.move_s=0.5",
        ]
    )
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines() if x.startswith("{")]
    by_name = {x["bench"]: x for x in lines}
    assert set(by_name) == {"wholearm_build", "wholearm_trial", "wholearm_campaign"}
    trial = by_name["wholearm_trial"]
    assert trial["sim_s"] == 1.0 and trial["frames_per_trial"] == 26  # 1.0 s at 25 Hz, frames 0..25
    assert 0 < trial["camera_s_median"] < trial["wall_s_median"]
    # the ratio is computed from the unrounded median; 1 % covers the rounding of the printed wall time
    assert abs(trial["real_time_factor"] * trial["wall_s_median"] - 1.0) < 0.01
    camp = by_name["wholearm_campaign"]
    assert camp["n_trials"] == 2 and camp["status"] == "done" and camp["finite"]
