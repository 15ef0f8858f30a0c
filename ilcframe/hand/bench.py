"""``python -m ilcframe.bench hand [--quick]``: the five-finger hand's timings and SPEC §2 comparisons, as JSON lines.

Cases (one JSON line each):
- ``lq_all_fingers``: LQ set-up (DRE + g-equation) plus the 20 s simulation for all five fingers, per alpha
  (target < 1 s); references are built once beforehand and timed separately (``references``).
- ``table3``: E per finger with Table 3's gains beside the paper's.
- ``convergence``: thumb and index convergence times (2 % band) and overshoot for alpha = 0, 1, 10 and GA-PID.
- ``ga_tuning``: the GA with the closed-form objective for every finger (full settings) and with simulated
  fitness on the thumb (reduced), with the cost per evaluation.
- ``timing_comparison``: GA-PID vs LQ at alpha = 0, 0.1, 1, 10 over 8 runs, Welch and Mann-Whitney p-values.
- ``hand_ilc_trial``: seconds per trial of experiment ``hand_ilc`` and its E ratio after 10 trials.
- ``tpe_vs_ga``: the GA (full settings) against Optuna's TPE with the same number of evaluations on the GA's
  fitness for the index finger (closed form, plant = model), 5 seeds (:mod:`ilcframe.hand.tuner_comparison`):
  one line per seed and a summary; ``--figure PATH`` draws the best-so-far curves. Not in the default set (it
  takes minutes): ``--cases tpe_vs_ga``.

Options: ``--quick`` (reduced settings), ``--cases a,b`` (default: all but ``tpe_vs_ga``).

Times are wall-clock on a shared machine: treat them as indicative.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from omegaconf import OmegaConf

from ilcframe.bench._util import emit
from ilcframe.config.store import compose_config, compose_group
from ilcframe.hand.compare import (
    convergence_times,
    exact_pid_error,
    overshoot,
    run_controller,
    simulated_pid_error,
    table3,
    timing_comparison,
    tune_finger,
)
from ilcframe.hand.config import load_controller, load_hand
from ilcframe.hand.ga import GAConfig
from ilcframe.hand.pid import PIDGains
from ilcframe.hand.reference import hand_references
from ilcframe.hand.runs import output_grid

BENCH = "hand"


def _hand():
    """The paper's hand (config ``hand/chen_naidu2014``)."""
    return load_hand(OmegaConf.create(compose_group("hand", "chen_naidu2014")))


def _lq_all(hand, refs, t, repeats: int) -> None:
    for alpha in (0.0, 10.0):
        cfg = load_controller({"alpha": alpha})
        walls = []
        for _ in range(repeats):
            start = time.perf_counter()
            runs = run_controller(hand, refs, cfg, t)
            walls.append(time.perf_counter() - start)
        emit(
            BENCH,
            case="lq_all_fingers",
            alpha=alpha,
            fingers=len(runs),
            sim_horizon_s=hand.tf - hand.t0,
            seconds_min=min(walls),
            seconds_median=statistics.median(walls),
            repeats=repeats,
            target_s=1.0,
            E={k: r.E for k, r in runs.items()},
        )


def _comparisons(hand, refs) -> None:
    t = output_grid(hand)
    rows = table3(hand, refs, load_controller({}), t)
    emit(
        BENCH,
        case="table3",
        rows=[
            {"finger": r.finger, "E": r.E_sim, "E_exact": r.E_exact, "E_paper": r.E_paper, "ratio": r.ratio}
            for r in rows
        ],
        claim="E within 20 % of Table 3 with the printed gains",
    )
    fine = np.arange(round((hand.tf - hand.t0) / 0.001) + 1) * 0.001 + hand.t0
    out = {}
    for label, cfg in [(f"LQ alpha={a:g}", load_controller({"alpha": a})) for a in (0.0, 1.0, 10.0)] + [
        ("GA-PID", load_controller({"name": "pid"}))
    ]:
        runs = run_controller(hand, refs, cfg, fine, fingers=["thumb", "index"])
        out[label] = {
            k: {"convergence_s": convergence_times(fine, r.error).tolist(), "overshoot": overshoot(r.error).tolist()}
            for k, r in runs.items()
        }
    emit(
        BENCH,
        case="convergence",
        band=0.02,
        results=out,
        claim="alpha=0: >= 10 s (target >= 5 s); alpha=10: ~0.2 s (target <= 0.4 s); GA-PID overshoots",
    )


def _ga(hand, refs, quick: bool) -> None:
    full = GAConfig(population=24, generations=30)
    for name, f in hand.fingers.items():
        res = tune_finger(exact_pid_error(refs[name], hand.tf - hand.t0), f.n, full, name)
        emit(
            BENCH,
            case="ga_tuning",
            objective="closed form (plant = model)",
            finger=name,
            population=full.population,
            generations=full.generations,
            evaluations=res.result.n_evaluations,
            seconds=res.wall_s,
            E=res.E,
            kp=res.gains.kp.tolist(),
            ki=res.gains.ki.tolist(),
            kd=res.gains.kd.tolist(),
        )
    small = GAConfig(population=6, generations=2 if quick else 4)
    f = hand.fingers["thumb"]
    res = tune_finger(simulated_pid_error(f, refs["thumb"], hand, output_grid(hand)), f.n, small, "thumb")
    emit(
        BENCH,
        case="ga_tuning",
        objective="simulated 20 s runs",
        finger="thumb",
        population=small.population,
        generations=small.generations,
        evaluations=res.result.n_evaluations,
        seconds=res.wall_s,
        seconds_per_evaluation=res.wall_s / res.result.n_evaluations,
        E=res.E,
        full_settings_estimate_s=res.wall_s / res.result.n_evaluations * (24 + 30 * 22),
    )


def _timing(hand, refs, quick: bool) -> None:
    ga = GAConfig(population=4 if quick else 6, generations=1 if quick else 3)
    n_runs = 3 if quick else 8
    cmp = timing_comparison(hand, refs, "thumb", output_grid(hand), ga, n_runs=n_runs)
    emit(
        BENCH,
        case="timing_comparison",
        finger="thumb",
        n_runs=n_runs,
        ga={"population": ga.population, "generations": ga.generations},
        mean_s={k: float(v.mean()) for k, v in cmp.times.items()},
        std_s={k: float(v.std(ddof=1)) for k, v in cmp.times.items()},
        welch_p=cmp.welch_p,
        mannwhitney_p=cmp.mannwhitney_p,
        lq_anova_p=cmp.anova_p,
        lq_kruskal_p=cmp.kruskal_p,
        claim="LQ (any alpha) significantly cheaper than GA-PID (p < 0.05); alpha does not change the cost",
    )


def _ilc(quick: bool) -> None:
    from ilcframe.experiment import build_experiment

    cfg = compose_config("config", ["experiment=hand_ilc"])
    start = time.perf_counter()
    exp = build_experiment(cfg)
    build_s = time.perf_counter() - start
    mem = exp.learner.initial()
    rng = np.random.default_rng(0)
    walls, energies = [], []
    n_trials = 3 if quick else int(cfg.campaign.n_trials)
    for k in range(1, n_trials + 1):
        start = time.perf_counter()
        rec = exp.run_trial(mem, k, rng)
        walls.append(time.perf_counter() - start)
        energies.append(rec.metrics["total_error_E"])
        mem = exp.learner.update(mem, rec, k)
    emit(
        BENCH,
        case="hand_ilc_trial",
        trials=n_trials,
        build_s=build_s,
        seconds_per_trial_median=statistics.median(walls),
        seconds_per_trial=walls,
        total_error_E=energies,
        E_ratio_last_first=energies[-1] / energies[0],
        target="E(10) <= 0.2 E(1)",
    )


def _tpe_vs_ga(hand, refs, quick: bool, figure_path: str | None) -> None:
    from ilcframe.hand.tuner_comparison import compare, figure

    name = "index"
    f = hand.fingers[name]
    fitness = exact_pid_error(refs[name], hand.tf - hand.t0)
    ga = GAConfig(population=8, generations=3) if quick else GAConfig(population=24, generations=30)
    cmp = compare(fitness, f.n, ga, range(2 if quick else 5))
    table3_gains = load_controller({}).gains[name]  # the paper's GA result (Table 3), as a practical target
    e_table3 = fitness(PIDGains(*(np.asarray(getattr(table3_gains, k), float) for k in ("kp", "ki", "kd"))))
    rows = cmp.rows({"table3": e_table3})
    for row in rows:
        emit(BENCH, case="tpe_vs_ga", finger=name, objective="closed form (plant = model)", **row)
    # what one evaluation costs when the fitness is a simulated run (a study trial), and that the simulation of
    # the best gains found gives the closed form's E (the two share no code)
    sim = simulated_pid_error(f, refs[name], hand, output_grid(hand))
    sim_s, rel = [], []
    for run in (min(cmp.ga, key=lambda r: r.best), min(cmp.tpe, key=lambda r: r.best)):
        start = time.perf_counter()
        e_sim = sim(run.best_gains)
        sim_s.append(time.perf_counter() - start)
        rel.append(abs(e_sim - run.best) / run.best)
    med = statistics.median
    per_eval = med(sim_s)
    reached = [r["tpe_evaluations_to_ga_best"] for r in rows]
    emit(
        BENCH,
        case="tpe_vs_ga_summary",
        finger=name,
        seeds=len(rows),
        ga_evaluations=rows[0]["ga_evaluations"],
        ga_best_median=med(r["ga_best"] for r in rows),
        tpe_best_median=med(r["tpe_best"] for r in rows),
        tpe_reached_ga_best=sum(x is not None for x in reached),
        tpe_evaluations_to_ga_best=reached,
        ga_evaluations_to_within_10pct=[r["ga_evaluations_to_within_10pct"] for r in rows],
        tpe_evaluations_to_within_10pct=[r["tpe_evaluations_to_within_10pct"] for r in rows],
        table3_E=e_table3,
        ga_evaluations_to_table3=[r["ga_evaluations_to_table3"] for r in rows],
        tpe_evaluations_to_table3=[r["tpe_evaluations_to_table3"] for r in rows],
        ga_wall_s_median=med(r["ga_wall_s"] for r in rows),
        tpe_wall_s_median=med(r["tpe_wall_s"] for r in rows),
        simulated_evaluation_s=per_eval,
        simulated_vs_closed_form_rel=max(rel),
        best_E=min(r.best for r in cmp.ga + cmp.tpe),
        best_gains={
            r.method: {k: getattr(r.best_gains, k).tolist() for k in ("kp", "ki", "kd")}
            for r in (min(cmp.ga, key=lambda r: r.best), min(cmp.tpe, key=lambda r: r.best))
        },
    )
    if figure_path:
        figure(cmp, figure_path, f"PID tuning of the {name} finger: GA vs TPE on E (eq. 22)")


CASES = ("lq_all_fingers", "table3", "ga_tuning", "timing_comparison", "hand_ilc_trial", "tpe_vs_ga")


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(prog="python -m ilcframe.bench hand")
    ap.add_argument("--quick", action="store_true", help="reduced settings")
    ap.add_argument("--cases", default=",".join(CASES[:-1]), help=f"comma-separated subset of {list(CASES)}")
    ap.add_argument("--figure", help="with tpe_vs_ga: write the best-so-far curves to this PNG")
    args = ap.parse_args(argv)
    cases = args.cases.split(",")
    unknown = sorted(set(cases) - set(CASES))
    if unknown:
        ap.error(f"--cases: unknown {unknown} (choose from {', '.join(CASES)})")
    quick = args.quick
    hand = _hand()
    start = time.perf_counter()
    refs = hand_references(hand)
    emit(BENCH, case="references", seconds=time.perf_counter() - start, grid_dt=hand.reference_dt)
    if "lq_all_fingers" in cases:
        _lq_all(hand, refs, output_grid(hand), repeats=1 if quick else 3)
    if "table3" in cases:
        _comparisons(hand, refs)
    if "ga_tuning" in cases:
        _ga(hand, refs, quick)
    if "timing_comparison" in cases:
        _timing(hand, refs, quick)
    if "hand_ilc_trial" in cases:
        _ilc(quick)
    if "tpe_vs_ga" in cases:
        _tpe_vs_ga(hand, refs, quick, args.figure)
