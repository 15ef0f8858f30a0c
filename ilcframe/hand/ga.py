"""A real-coded genetic algorithm for box-bounded minimisation (the GA of SPEC §2's GA-PID tuner).

One generation, for a population of P genomes x in [lower, upper]^d with fitness f (lower is better):

    elitism     the ``elite`` best genomes pass unchanged;
    selection   each parent is the best of ``tournament`` genomes drawn uniformly (with replacement);
    crossover   with probability ``crossover_rate`` a child is a BLX-beta blend of its two parents, gene by gene
                uniform on [min - beta span, max + beta span] (span = |x1 - x2|), else a copy of parent 1;
    mutation    each gene, with probability ``mutation_rate``, gets Gaussian noise of standard deviation
                ``mutation_scale`` (upper - lower); children are clipped to the box.

Non-finite fitness counts as +inf. All randomness comes from one seeded ``np.random.Generator``.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ilcframe.config.sections import check

log = logging.getLogger(__name__)


@dataclass
class GAConfig:
    population: int = 24
    generations: int = 30
    tournament: int = 3
    crossover_rate: float = 0.9
    blend: float = 0.3
    mutation_rate: float = 0.15
    mutation_scale: float = 0.1
    elite: int = 2
    seed: int = 0

    def __post_init__(self) -> None:
        check(self.population >= 2, "population", f"must be >= 2, got {self.population}")
        check(self.generations >= 0, "generations", f"must be >= 0, got {self.generations}")
        check(1 <= self.tournament <= self.population, "tournament", "must be in [1, population]")
        check(0 <= self.crossover_rate <= 1, "crossover_rate", "must be in [0, 1]")
        check(self.blend >= 0, "blend", "must be >= 0")
        check(0 <= self.mutation_rate <= 1, "mutation_rate", "must be in [0, 1]")
        check(self.mutation_scale >= 0, "mutation_scale", "must be >= 0")
        check(0 <= self.elite < self.population, "elite", "must be in [0, population)")


@dataclass
class GAResult:
    """best (d,), its fitness, per-generation best and mean fitness (G+1,), evaluations, final population."""

    best: np.ndarray
    best_fitness: float
    history_best: np.ndarray
    history_mean: np.ndarray
    n_evaluations: int
    population: np.ndarray
    fitness: np.ndarray


def _evaluate(fitness: Callable[[np.ndarray], float], pop: np.ndarray) -> np.ndarray:
    f = np.array([float(fitness(x)) for x in pop])
    return np.where(np.isfinite(f), f, np.inf)


def minimise(
    fitness: Callable[[np.ndarray], float],
    lower: np.ndarray,
    upper: np.ndarray,
    cfg: GAConfig,
    initial: np.ndarray | None = None,
) -> GAResult:
    """Minimise ``fitness`` over the box [lower, upper] (each (d,)); ``initial`` (k, d) seeds part of generation 0."""
    lo = np.asarray(lower, float)
    hi = np.asarray(upper, float)
    if lo.shape != hi.shape or np.any(hi < lo):
        raise ValueError(f"GA bounds must be equal-shaped with upper >= lower, got {lo} .. {hi}")
    rng = np.random.default_rng(cfg.seed)
    d = lo.size
    span = hi - lo
    pop = lo + rng.random((cfg.population, d)) * span
    if initial is not None:
        init = np.clip(np.atleast_2d(np.asarray(initial, float)), lo, hi)[: cfg.population]
        pop[: init.shape[0]] = init
    fit = _evaluate(fitness, pop)
    n_eval = cfg.population
    best_hist, mean_hist = [fit.min()], [np.mean(fit[np.isfinite(fit)]) if np.isfinite(fit).any() else np.inf]
    for gen in range(cfg.generations):
        order = np.argsort(fit, kind="stable")
        children = [pop[i].copy() for i in order[: cfg.elite]]
        n_new = cfg.population - cfg.elite
        # tournament selection of 2 parents per child
        draws = rng.integers(0, cfg.population, size=(n_new, 2, cfg.tournament))
        winners = np.take_along_axis(draws, np.argmin(fit[draws], axis=-1)[..., None], axis=-1)[..., 0]
        p1, p2 = pop[winners[:, 0]], pop[winners[:, 1]]
        cross = rng.random(n_new) < cfg.crossover_rate
        a, b = np.minimum(p1, p2), np.maximum(p1, p2)
        width = b - a
        blend = a - cfg.blend * width + rng.random((n_new, d)) * (1 + 2 * cfg.blend) * width
        kids = np.where(cross[:, None], blend, p1)
        mutate = rng.random((n_new, d)) < cfg.mutation_rate
        kids = kids + mutate * rng.normal(0.0, 1.0, (n_new, d)) * cfg.mutation_scale * span
        kids = np.clip(kids, lo, hi)
        new_fit = _evaluate(fitness, kids)
        n_eval += n_new
        pop = np.vstack([np.array(children).reshape(cfg.elite, d), kids])
        fit = np.concatenate([fit[order[: cfg.elite]], new_fit])
        best_hist.append(fit.min())
        finite = fit[np.isfinite(fit)]
        mean_hist.append(finite.mean() if finite.size else np.inf)
        log.debug("GA generation %d: best %.6g, mean %.6g", gen + 1, best_hist[-1], mean_hist[-1])
    i = int(np.argmin(fit))
    return GAResult(
        best=pop[i].copy(),
        best_fitness=float(fit[i]),
        history_best=np.array(best_hist),
        history_mean=np.array(mean_hist),
        n_evaluations=n_eval,
        population=pop,
        fitness=fit,
    )
