"""``python -m ilcframe.bench tendon``: wall time of the full 128-trial taps per controller, MPPI throughput.

Each experiment (default: the paper-settings configs ``tendon_tap_{ilqg,mppi,fbsde}`` with their 128 trials, and
``tendon_tap_ilc`` with its 20) runs as a real campaign
through the trial manager into ``--run-root`` (MCAP logs, ledger, memory: the run dirs the notebook
``analysis/tendon_finger.ipynb`` reads), and is timed end to end. One JSON line per experiment: wall time (and the
FBSDE's training time), the target and the paper's time, per-joint terminal statistics and the success rate.
A last line gives MPPI's rollout throughput (sample-steps per second) measured on its own.

Options: --experiments a,b,c   --n-trials N (default: each config's own)   --fbsde-iterations N
         --run-root trials/bench_tendon
         --override key=value (repeatable, applied to every experiment)   --mppi-only-throughput
"""

from __future__ import annotations

import argparse
import time
from datetime import datetime
from pathlib import Path

import numpy as np

from ilcframe.bench._util import emit

DEFAULT = ("tendon_tap_ilqg", "tendon_tap_mppi", "tendon_tap_fbsde", "tendon_tap_ilc")


def compose_experiment(name: str, overrides: list[str]):
    """The composed run config of experiment ``name`` (conf/config.yaml + experiment=name + overrides)."""
    from ilcframe.config.store import compose_config

    return compose_config("config", [f"experiment={name}", *overrides])


def run_campaign(name: str, overrides: list[str], run_root: Path) -> dict:
    """Run one campaign through the trial manager; returns wall time, run dir, summary numbers."""
    from ilcframe.recording import load_run
    from ilcframe.runner.manager import TrialManager
    from ilcframe.tendon.results import terminal_summary

    cfg = compose_experiment(name, overrides)
    run_dir = run_root / name / datetime.now().strftime("%Y-%m-%d_%H-%M-%S-%f")
    t0 = time.perf_counter()
    result = TrialManager.start(run_dir, cfg).run()
    wall = time.perf_counter() - t0
    run = load_run(run_dir)
    first = run.trial(run.trials_ok()[0]) if run.trials_ok() else None
    info = first.info if first is not None else {}
    return {
        "experiment": name,
        "controller": str(cfg.controller.name),
        "status": result.status,
        "run_dir": str(run_dir),
        "wall_s": round(wall, 2),
        "prepare_wall_s": round(float(info.get("prepare_wall_s", 0.0)), 2),
        "fbsde_train_wall_s": round(float(info["fbsde_train_wall_s"]), 2) if "fbsde_train_wall_s" in info else None,
        "summary": {
            k: float(f"{v:.6g}") for k, v in terminal_summary(run.metrics, float(cfg.task.success_tol_rad)).items()
        },
    }


def mppi_throughput(n_samples: int = 2000, horizon: int = 20, iterations: int = 30) -> dict:
    """Sample-steps per second of MPPI's vectorised rollouts (one optimisation call = n_samples * horizon)."""
    from ilcframe.experiment import typed_section
    from ilcframe.tendon.common import TapTask
    from ilcframe.tendon.controllers import MppiTap, MppiTapConfig
    from ilcframe.tendon.model import TendonFinger

    cfg = compose_experiment("tendon_tap_mppi", [f"controller.n_samples={n_samples}", f"controller.horizon={horizon}"])
    task = typed_section(cfg.task, TapTask, "task")
    ctrl = MppiTap(typed_section(cfg.controller, MppiTapConfig, "controller"), TendonFinger(), task)
    ctrl.mppi.reset(np.random.default_rng(0))
    ctrl.mppi.optimise(task.x0, 2)  # warm caches
    ctrl.mppi.reset(np.random.default_rng(1))
    t0 = time.perf_counter()
    ctrl.mppi.optimise(task.x0, iterations)
    wall = time.perf_counter() - t0
    steps = ctrl.mppi.sample_steps
    return {
        "n_samples": n_samples,
        "horizon": horizon,
        "iterations": iterations,
        "wall_s": round(wall, 3),
        "sample_steps": steps,
        "sample_steps_per_s": round(steps / wall),
    }


def main(argv: list[str]) -> None:
    from ilcframe.tendon.results import PAPER_WALL_S, TARGET_WALL_S

    ap = argparse.ArgumentParser(prog="python -m ilcframe.bench tendon")
    ap.add_argument("--experiments", default=",".join(DEFAULT))
    ap.add_argument("--n-trials", type=int, default=None)
    ap.add_argument("--fbsde-iterations", type=int, default=None)
    ap.add_argument("--run-root", default="trials/bench_tendon")
    ap.add_argument("--override", action="append", default=[])
    ap.add_argument("--mppi-only-throughput", action="store_true")
    args = ap.parse_args(argv)
    if not args.mppi_only_throughput:
        for name in [e for e in args.experiments.split(",") if e]:
            ov = ["campaign.progress=false", *args.override]
            if args.n_trials is not None:
                ov.insert(0, f"campaign.n_trials={args.n_trials}")
            if args.fbsde_iterations is not None and "fbsde" in name:
                ov.append(f"controller.iterations={args.fbsde_iterations}")
            r = run_campaign(name, ov, Path(args.run_root))
            base = r["controller"]
            timed = r["fbsde_train_wall_s"] if base == "fbsde" else r["wall_s"]
            emit(
                "tendon",
                **r,
                n_trials=int(r["summary"]["n_trials"]),
                target_s=TARGET_WALL_S[base],
                target_met=bool(timed is not None and timed <= TARGET_WALL_S[base]),
                paper_wall_s=PAPER_WALL_S[base],
                speedup_vs_paper=round(PAPER_WALL_S[base] / r["wall_s"], 1),
            )
    emit("tendon_mppi_throughput", **mppi_throughput())


# ---- helpers for analysis/tendon_finger.ipynb: find, make and load the runs the table and figures come from ----
DEMO = {  # small campaigns (seconds) for a headless check of the notebook
    "tendon_tap_ilqg": ["campaign.n_trials=4"],
    "tendon_tap_mppi": ["campaign.n_trials=3", "controller.n_samples=64", "controller.warmup_iterations=5"],
    "tendon_tap_fbsde": ["campaign.n_trials=3", "controller.iterations=5", "controller.batch_size=8"],
    "tendon_tap_ilc": ["campaign.n_trials=4"],
}


def run_label(run_dir: Path) -> str:
    """``mppi_tuned`` for run_root/tendon_tap_mppi_tuned/<time>; the controller's name otherwise."""
    parent = Path(run_dir).resolve().parent.name
    if parent.startswith("tendon_tap_"):
        return parent.removeprefix("tendon_tap_")
    from ilcframe.recording import load_run

    return str((load_run(run_dir).config or {}).get("controller", {}).get("name", parent))


def _status(run_json: Path) -> str | None:
    """run.json's status, None for a file that does not read as a JSON object (a run being written, damaged)."""
    from ilcframe.rundir import peek_run_json

    return peek_run_json(run_json.parent).get("status")


def newest_runs(run_root: str | Path) -> dict[str, Path]:
    """The newest complete run of every experiment under ``run_root`` (the bench's layout)."""
    from ilcframe import rundir

    out: dict[str, Path] = {}
    for exp_dir in sorted(p for p in Path(run_root).glob("tendon_tap*") if p.is_dir()):
        done = [
            p.parent
            for p in sorted(exp_dir.glob(f"*/{rundir.RUN_JSON}"))
            if _status(p) in ("done", "converged")
        ]
        if done:
            out[exp_dir.name.removeprefix("tendon_tap_")] = done[-1]
    return out


def demo_runs(out_dir: str | Path) -> dict[str, Path]:
    """Run the small campaigns of :data:`DEMO` (FBSDE only where torch is installed) into ``out_dir``."""
    import importlib.util

    from ilcframe.runner.manager import TrialManager

    runs = {}
    for name, ov in DEMO.items():
        if "fbsde" in name and importlib.util.find_spec("torch") is None:
            continue
        run_dir = Path(out_dir) / name / "demo"
        TrialManager.start(run_dir, compose_experiment(name, [*ov, "campaign.progress=false"])).run()
        runs[name.removeprefix("tendon_tap_")] = run_dir
    return runs


def load_groups(runs: dict[str, Path]) -> dict:
    """{"metrics": label -> Run.metrics, "records": label -> [TrialRecord], "wall_s": label -> campaign wall time,
    "target": (3,) rad, "tol": success tolerance} for the notebook's table and figures."""
    from ilcframe.recording import load_run

    out: dict = {"metrics": {}, "records": {}, "wall_s": {}}
    for label, run_dir in runs.items():
        run = load_run(run_dir)
        out["metrics"][label] = run.metrics
        out["records"][label] = [run.trial(k) for k in run.trials_ok()]
        out["wall_s"][label] = float(run.metrics["wall_s"].sum())
        task = (run.config or {}).get("task", {})
        out["target"] = np.radians(task.get("target_deg", [210.0, 45.0, 15.0]))
        out["tol"] = float(task.get("success_tol_rad", 0.1))
    return out
