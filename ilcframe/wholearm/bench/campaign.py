"""``python -m ilcframe.bench wholearm``: speed of the whole-arm ILC trials with the camera in the loop.

Prints JSON lines:

- ``wholearm_build``: time to build the experiment (config, plan/reference, camera calibration, rig).
- ``wholearm_trial``: wall time per trial (rig physics + camera rendering and pose estimation + learner update),
  the median over ``--trials`` trials run directly on the experiment, its ratio to the simulated time (e.g.
  6.01 s) and the split between the camera and the rest. Target: <= 0.6 s per trial (10x faster than real time).
- ``wholearm_campaign``: a full campaign through the trial manager (MCAP logs with camera frames, memory, ledger,
  summary, convergence figure), wall time in all and per trial, with its first and last primary metric, and where
  the time went, per trial (``breakdown_s_per_trial``): the rig's physics (``simulation``), the camera's rendering
  (``camera_render``) and its marker detection and pose (``camera_estimate``), the learner's update (``learner``),
  the trial log (``log_encoding``), the memory step (``memory``), summary.json and the figure (``outputs``), and
  the rest of the trial loop (``other``: the controller, the plant interface, the ledger); ``overhead_fraction`` is
  what the campaign spends beyond the trials (log, memory, outputs, ledger) over the trials' own time.

Options: ``--experiment NAME`` (default wholearm_asym_hexagon), ``--trials N`` (timed single trials, default 5),
``--campaign-trials N`` (default: the experiment's n_trials, 17), ``--override KEY=VALUE`` (repeatable).
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from ilcframe.bench._util import emit
from ilcframe.config.store import compose_config
from ilcframe.experiment import build_experiment
from ilcframe.rundir import read_ledger
from ilcframe.runner.manager import TrialManager
from ilcframe.runner.seeding import trial_rng


def _cfg(experiment: str, overrides: list[str]):
    return compose_config("config", [f"experiment={experiment}", "campaign.progress=false", *overrides])


class _TimedCamera:
    """Wraps the experiment's camera to add up the time spent in it."""

    def __init__(self, camera):
        self.camera, self.seconds = camera, 0.0

    def __getattr__(self, name):
        return getattr(self.camera, name)

    def __call__(self, t, scene):
        t0 = time.perf_counter()
        try:
            return self.camera(t, scene)
        finally:
            self.seconds += time.perf_counter() - t0


#: the timed parts of ``breakdown_s_per_trial``: (name, module, attribute path to wrap)
TIMED = (
    ("simulation", "ilcframe.wholearm.sim.rig", "WholeArmRig.step"),
    ("camera_render", "ilcframe.vision.render", "Renderer.render"),
    ("camera_estimate", "ilcframe.vision.pose", "PoseEstimator.estimate"),
    ("learner", "ilcframe.wholearm.campaign.learner", "WholeArmLearner.update"),
    ("log_encoding", "ilcframe.recording", "write_trial"),
    ("memory", "ilcframe.rundir.memory", "MemoryStore.save"),
    ("outputs", "ilcframe.runner.outputs", "write_summary"),
    ("outputs", "ilcframe.runner.outputs", "write_convergence_png"),
)


@contextlib.contextmanager
def timed_parts():
    """Wrap the functions of :data:`TIMED` to add up their wall time by part (a dict, filled while inside)."""
    import functools
    import importlib

    seconds: dict[str, float] = {}
    undo = []
    for part, module, path in TIMED:
        owner = importlib.import_module(module)
        *outer, attr = path.split(".")
        for name in outer:
            owner = getattr(owner, name)
        original = getattr(owner, attr)

        @functools.wraps(original)
        def wrapper(*a, _f=original, _part=part, **kw):
            t0 = time.perf_counter()
            try:
                return _f(*a, **kw)
            finally:
                seconds[_part] = seconds.get(_part, 0.0) + time.perf_counter() - t0

        setattr(owner, attr, wrapper)
        undo.append((owner, attr, original))
    try:
        yield seconds
    finally:
        for owner, attr, original in reversed(undo):
            setattr(owner, attr, original)


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(prog="python -m ilcframe.bench wholearm")
    ap.add_argument("--experiment", default="wholearm_asym_hexagon")
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--campaign-trials", type=int, default=None)
    ap.add_argument("--override", action="append", default=[])
    args = ap.parse_args(argv)
    cfg = _cfg(args.experiment, args.override)

    t0 = time.perf_counter()
    exp = build_experiment(cfg)
    emit(
        "wholearm_build",
        experiment=args.experiment,
        wall_s=round(time.perf_counter() - t0, 3),
        reference=exp.ref.source,
    )

    timed = _TimedCamera(exp.runner.camera)
    exp.runner.camera = timed
    memory = exp.learner.initial()
    walls, cams = [], []
    for k in range(1, args.trials + 1):
        timed.seconds = 0.0
        t0 = time.perf_counter()
        rec = exp.run_trial(memory, k, trial_rng(0, k))
        if rec.status == "ok":
            memory = exp.learner.update(memory, rec, k)
        walls.append(time.perf_counter() - t0)
        cams.append(timed.seconds)
    exp.runner.camera = timed.camera
    sim_s = float(exp.ref.t[-1] - exp.ref.t[0])
    wall = statistics.median(walls)
    emit(
        "wholearm_trial",
        experiment=args.experiment,
        trials=args.trials,
        sim_s=round(sim_s, 3),
        camera_rate_hz=exp.runner.camera.cfg.frame_rate_hz,
        frames_per_trial=int(rec.info["n_camera_frames"]),
        wall_s_median=round(wall, 4),
        wall_s_min=round(min(walls), 4),
        camera_s_median=round(statistics.median(cams), 4),
        real_time_factor=round(sim_s / wall, 2),
        target_wall_s=0.6,
        meets_target=wall <= 0.6,
    )

    n = args.campaign_trials or int(cfg.campaign.n_trials)
    with tempfile.TemporaryDirectory() as tmp:
        cfg.campaign.n_trials = n
        t0 = time.perf_counter()
        mgr = TrialManager.start(Path(tmp) / "run", cfg)
        start = time.perf_counter() - t0
        with timed_parts() as parts:
            t1 = time.perf_counter()
            res = mgr.run()
            loop = time.perf_counter() - t1
        wall = time.perf_counter() - t0
        primary = mgr.experiment.primary_metric
        entries = read_ledger(mgr.ledger_path).entries
        values = [float(e["metrics"][primary]) for e in entries]
    n_done = max(res.n_completed, 1)
    trial_s = sum(e["wall_s"] for e in entries) - sum(parts.get(p, 0.0) for p in ("log_encoding", "memory"))
    beyond = loop - trial_s  # log, memory, ledger, outputs: what surrounds the trials
    breakdown = {p: round(parts.get(p, 0.0) / n_done, 4) for p in dict.fromkeys(name for name, *_ in TIMED)}
    breakdown["other"] = round(loop / n_done - sum(breakdown.values()), 4)
    emit(
        "wholearm_campaign",
        experiment=args.experiment,
        n_trials=res.n_completed,
        status=res.status,
        wall_s=round(wall, 2),
        wall_s_per_trial=round(wall / n_done, 3),
        start_s=round(start, 3),
        breakdown_s_per_trial=breakdown,
        overhead_fraction=round(beyond / trial_s, 3) if trial_s > 0 else None,
        target_overhead_fraction=0.1,
        primary_metric=primary,
        first=values[0] if values else None,
        last=values[-1] if values else None,
        last_over_first=round(values[-1] / values[0], 4) if values and values[0] > 0 else None,
        finite=bool(np.all(np.isfinite(values))),
    )
