"""``python -m ilcframe.bench rig`` runs and reports its figures (reduced durations; the figures are in the bench)."""

from __future__ import annotations

import json

from ilcframe.wholearm.bench.rig import main


def test_rig_bench_smoke(capsys):
    main(["--seconds", "0.05", "--duration", "0.1"])
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    by = {}
    for x in lines:
        by.setdefault(x["bench"], []).append(x)
    assert len(by["rig_step"]) == 2 and all(x["real_time_factor"] > 0 for x in by["rig_step"])
    assert {x["backend"] for x in by["torque_range"]} == {"cvxpy", "clarabel"}
    # a 0.1 s push is not quasi-static: at its end one floor contact lifts and that range is empty
    assert all(x["samples"] == 10 and x["feasible"] >= 8 for x in by["torque_range"])
    assert len({x["feasible"] for x in by["torque_range"]}) == 1
    assert by["torque_range_chain"][0]["max_backend_difference_Nm"] < 1e-6
