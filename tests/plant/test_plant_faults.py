"""A rig server killed (SIGKILL) mid-trial: the trial in flight is not committed, the campaign stops cleanly or
retries, and the run continued after the rig is back ends bit-identical to an uninterrupted in-process run.

The server is `python -m ilcframe.rig serve ... --port 0 --port-file F` in a subprocess (127.0.0.1 only); it is
killed as soon as it logs that it started executing the trial (so mid-trial, unless the 60 ms trial beats the
kill, in which case the next trial is the one in flight: the assertions allow both).
"""

from __future__ import annotations

import json
import threading

from _support import assert_runs_identical, compose_config

from ilcframe.runner.manager import TrialManager
from ilcframe.runner.resume import resume_config

N = 5


def _committed(run) -> list[dict]:
    return [json.loads(line) for line in (run / "ledger.jsonl").read_text().splitlines()]


def test_killed_server_stops_the_campaign_and_a_retry_or_resume_ends_bit_identical(tmp_path, rig_process,
                                                                                     rig_thread, finger_args):
    args = [*finger_args, f"campaign.n_trials={N}"]
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    assert TrialManager.start(straight, compose_config(args)).run().status == "done"

    # 1. killed during trial 3, no retries: the campaign stops, nothing of the trial in flight is on disk
    rig = rig_process(args)
    killer = threading.Thread(target=lambda: rig.wait_for("trial 3: executing", 120) and rig.kill())
    killer.start()
    link = [f"plant.remote=127.0.0.1:{rig.port}", "plant.timeout_s=2"]
    result = TrialManager.start(killed, compose_config([*args, *link])).run()
    killer.join(timeout=130)
    assert result.status == "stopped" and "not committed" in result.message
    done = len(_committed(killed))
    assert done in (2, 3)
    info = json.loads((killed / "run.json").read_text())
    assert info["status"] == "stopped" and info["plant_error"]["k"] == done + 1
    assert info["plant_error"]["error"] == "PlantLostError"
    assert sorted(p.name for p in (killed / "logs").iterdir()) == [f"trial_{k:06d}.mcap" for k in range(1, done + 1)]
    assert sorted(p.name for p in (killed / "memory").iterdir() if p.is_dir()) == [f"{k:06d}" for k in range(done + 1)]

    # 2. resumed against a new server, which is killed during trial 4 and replaced on the same port (by a server in
    #    this process, quicker to start): the campaign retries trial 4 there and completes
    rig2 = rig_process(args)
    restarted = []

    def kill_and_restart() -> None:
        if rig2.wait_for("trial 4: executing", 120):
            rig2.kill()
            restarted.append(rig_thread(args, port=rig2.port))

    killer = threading.Thread(target=kill_and_restart)
    killer.start()
    container = resume_config(killed, [f"plant.remote=127.0.0.1:{rig2.port}", "plant.timeout_s=2",
                                       "plant.retries=30"])
    result = TrialManager.open(killed, container).run()
    killer.join(timeout=130)
    assert result.status == "done", result.message
    assert restarted and restarted[0].n_trials == N - 3  # trial 4 (retried) and 5 ran on the replacement
    assert_runs_identical(straight, killed, N)
    assert "plant_error" not in json.loads((killed / "run.json").read_text())
