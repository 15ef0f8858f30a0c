"""``python -m ilcframe.bench core``: speed of the framework core on the ``finger`` campaign.

Prints JSON lines:
- ``finger_campaign``: a 10-trial finger campaign run through the trial manager (logs, memory, ledger, summary):
  wall time, trials per second, simulated-time / wall-time ratio. Target: 10 trials in < 30 s.
- ``resume_latency``: time to resume (config check, open + repair, ledger read, memory load) a run with 10 and
  with 1000 completed trials, median of repeats. Target: 1000-trial latency within 2x of the 10-trial one.

Options: ``--trials-big N`` (default 1000) for the size of the large run.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from ilcframe.bench._util import emit
from ilcframe.config.store import compose_config
from ilcframe.rundir import read_ledger
from ilcframe.runner.manager import TrialManager
from ilcframe.runner.resume import resume_config


def _cfg(n_trials: int):
    return compose_config("config", ["experiment=finger", f"campaign.n_trials={n_trials}", "campaign.progress=false"])


def _resume_latency(run: Path, n: int, repeats: int = 7) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        container = resume_config(run, [f"campaign.n_trials={n}"])
        mgr = TrialManager.open(run, container)
        entries = read_ledger(mgr.ledger_path).entries
        mgr.memory.load(entries[-1]["k"])
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(prog="python -m ilcframe.bench core")
    ap.add_argument("--trials-big", type=int, default=1000)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cfg = _cfg(10)
        t0 = time.perf_counter()
        mgr = TrialManager.start(tmp / "c10", cfg)
        res = mgr.run()
        wall = time.perf_counter() - t0
        sim_t = res.n_completed * float(mgr.experiment.t[-1])
        emit("finger_campaign", n_trials=res.n_completed, wall_s=round(wall, 3),
             trials_per_s=round(res.n_completed / wall, 2), sim_to_wall=round(sim_t / wall, 2),
             target_wall_s=30.0, meets_target=wall < 30.0)

        small = _resume_latency(tmp / "c10", 10)
        t0 = time.perf_counter()
        TrialManager.start(tmp / "big", _cfg(args.trials_big)).run()
        build_s = time.perf_counter() - t0
        big = _resume_latency(tmp / "big", args.trials_big)
        emit("resume_latency", small_trials=10, small_s=round(small, 4), big_trials=args.trials_big,
             big_s=round(big, 4), ratio=round(big / small, 3), target_ratio=2.0, meets_target=big / small <= 2.0,
             big_run_build_s=round(build_s, 1))
