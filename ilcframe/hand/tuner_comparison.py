"""The GA of SPEC §2 against Optuna's TPE on one PID-tuning fitness: evaluations to reach the GA's result, wall time.

Both minimise the same fitness f(KP, KI, KD) over the same box as :func:`ilcframe.hand.tuning.tune_pid`
(KP, KD in [1, 1000], KI in [0, 1000] per joint; 3n parameters). For each seed s:

- the GA (:func:`ilcframe.hand.ga.minimise`, ``GAConfig(seed=s)`` otherwise as given: the full settings P = 24,
  G = 30 spend P + G (P - elite) = 684 evaluations);
- a TPE study (``optuna.samplers.TPESampler(seed=s, n_startup_trials=...)``, in memory) given the same number of
  evaluations (or ``tpe_evaluations``).

Recorded per run: the best-so-far fitness after every evaluation, the wall time, and ``evaluations_to(target)``:
the first evaluation whose best-so-far is <= target. The target of seed s is the GA's final best of seed s, so
"TPE reached the GA" reads: within the GA's own budget (also reported: to within 10 % of it). An infinite
fitness (unstable gains) is an evaluation spent for both.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from ilcframe.hand.ga import GAConfig, minimise
from ilcframe.hand.pid import PIDGains
from ilcframe.hand.tuning import gain_bounds

LOWER = (1.0, 0.0, 1.0)
UPPER = (1000.0, 1000.0, 1000.0)


@dataclass
class TunerRun:
    method: str
    seed: int
    best_so_far: np.ndarray  # (evaluations,) best fitness after each evaluation (inf before the first finite one)
    best_gains: PIDGains | None  # the gains of the best evaluation (None: none was finite)
    wall_s: float

    @property
    def best(self) -> float:
        return float(self.best_so_far[-1])

    def evaluations_to(self, target: float) -> int | None:
        """1-based count of evaluations after which the best is <= target; None if never."""
        hit = np.flatnonzero(self.best_so_far <= target)
        return int(hit[0]) + 1 if hit.size else None


class _Counted:
    """The fitness, recording every value in call order."""

    def __init__(self, fitness: Callable[[PIDGains], float]):
        self.fitness, self.values, self.best = fitness, [], None

    def __call__(self, x: np.ndarray) -> float:
        gains = PIDGains.from_vector(np.asarray(x, float))
        value = float(self.fitness(gains))
        value = value if math.isfinite(value) else math.inf
        if value < min(self.values, default=math.inf):
            self.best = gains
        self.values.append(value)
        return value

    def best_so_far(self) -> np.ndarray:
        return np.minimum.accumulate(np.asarray(self.values))


def run_ga(fitness: Callable[[PIDGains], float], n: int, cfg: GAConfig) -> TunerRun:
    lo, hi = gain_bounds(n, LOWER, UPPER)
    counted = _Counted(fitness)
    start = time.perf_counter()
    minimise(counted, lo, hi, cfg)
    return TunerRun("GA", cfg.seed, counted.best_so_far(), counted.best, time.perf_counter() - start)


def run_tpe(
    fitness: Callable[[PIDGains], float], n: int, evaluations: int, seed: int, n_startup_trials: int = 10
) -> TunerRun:
    import optuna  # the ``tuning`` extra

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    lo, hi = gain_bounds(n, LOWER, UPPER)
    names = [f"{kind}{j}" for kind in ("kp", "ki", "kd") for j in range(n)]
    counted = _Counted(fitness)

    def objective(trial) -> float:
        x = np.array([trial.suggest_float(name, a, b) for name, a, b in zip(names, lo, hi)])
        return counted(x)

    sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=n_startup_trials)
    study = optuna.create_study(direction="minimize", sampler=sampler)
    start = time.perf_counter()
    study.optimize(objective, n_trials=evaluations, catch=())
    return TunerRun("TPE", seed, counted.best_so_far(), counted.best, time.perf_counter() - start)


@dataclass
class Comparison:
    ga: list[TunerRun]
    tpe: list[TunerRun]

    def rows(self, targets: dict[str, float] | None = None) -> list[dict]:
        """One row per seed: the GA's best (the target), TPE's best, and evaluations each needed to reach it (and
        each of ``targets``, by name: ``ga_evaluations_to_<name>``, ``tpe_evaluations_to_<name>``)."""
        out = []
        for ga, tpe in zip(self.ga, self.tpe):
            extra = {
                f"{r.method.lower()}_evaluations_to_{name}": r.evaluations_to(value)
                for name, value in (targets or {}).items()
                for r in (ga, tpe)
            }
            out.append(
                {
                    **extra,
                    "seed": ga.seed,
                    "ga_best": ga.best,
                    "tpe_best": tpe.best,
                    "ga_evaluations": int(ga.best_so_far.size),
                    "tpe_evaluations": int(tpe.best_so_far.size),
                    "ga_evaluations_to_ga_best": ga.evaluations_to(ga.best),
                    "tpe_evaluations_to_ga_best": tpe.evaluations_to(ga.best),
                    "ga_evaluations_to_within_10pct": ga.evaluations_to(1.1 * ga.best),
                    "tpe_evaluations_to_within_10pct": tpe.evaluations_to(1.1 * ga.best),
                    "ga_wall_s": ga.wall_s,
                    "tpe_wall_s": tpe.wall_s,
                }
            )
        return out


def compare(
    fitness: Callable[[PIDGains], float],
    n: int,
    ga: GAConfig,
    seeds: Sequence[int],
    tpe_evaluations: int | None = None,
    n_startup_trials: int = 10,
) -> Comparison:
    """The GA and TPE on ``fitness`` over n joints' gains, once per seed."""
    ga_runs = [run_ga(fitness, n, replace(ga, seed=int(s))) for s in seeds]
    budget = [tpe_evaluations or r.best_so_far.size for r in ga_runs]
    tpe_runs = [run_tpe(fitness, n, b, int(s), n_startup_trials) for s, b in zip(seeds, budget)]
    return Comparison(ga_runs, tpe_runs)


def figure(comparison: Comparison, path, title: str) -> None:
    """Best-so-far fitness against evaluations: median over seeds, the band from best to worst seed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for runs, color in ((comparison.ga, "tab:blue"), (comparison.tpe, "tab:orange")):
        size = min(r.best_so_far.size for r in runs)
        curves = np.vstack([r.best_so_far[:size] for r in runs])
        x = np.arange(1, size + 1)
        ax.plot(x, np.median(curves, axis=0), color=color, label=f"{runs[0].method} (median of {len(runs)} seeds)")
        ax.fill_between(x, curves.min(axis=0), curves.max(axis=0), color=color, alpha=0.2)
    targets = [r.best for r in comparison.ga]
    ax.axhline(float(np.median(targets)), color="tab:blue", ls=":", lw=1, label="GA's final best (median)")
    ax.set(xscale="log", yscale="log", xlabel="fitness evaluations", ylabel="best E so far, rad$^2$ s", title=title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
