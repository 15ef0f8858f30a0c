"""The non-learning comparisons of SPEC §2: Table 3, LQ convergence times, overshoot, GA tuning and timing.

Definitions used throughout (docs/hand.md):

- E (eq. 22): sum_i int_t0^tf e_i^2 dt per finger, e = q_d - q, integrated with the plant's ODE.
- Convergence time of joint i: the earliest t_c after which |e_i(t)| <= band |e_i(0)| for all t in [t_c, tf]
  (default band 2 %, a 2 % settling time); sampled on the run's output grid.
- Overshoot of joint i: max(0, max_t -sign(e_i(0)) e_i(t)) / |e_i(0)|: how far the joint goes past its reference,
  as a fraction of the initial error.
- Oscillation: the number of sign changes of e_i(t), ignoring |e_i| below 0.5 % of |e_i(0)|.
- Computation time: wall-clock seconds of everything a method needs to produce its 20 s run: for LQ the DRE/g
  solution plus the simulation; for GA-PID the GA tuning (each fitness evaluation a simulation) plus the final
  simulation. Compared over repeated runs with Welch's t-test and the Mann-Whitney U test (scipy.stats); the LQ
  variants among themselves with one-way ANOVA and Kruskal-Wallis. One untimed warm-up run of each method first.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np
from scipy import stats

from ilcframe.hand.config import ControllerConfig
from ilcframe.hand.ga import GAConfig, GAResult
from ilcframe.hand.model import Finger, Hand
from ilcframe.hand.pid import ComputedTorquePID, PIDGains
from ilcframe.hand.reference import JointReference
from ilcframe.hand.runs import FingerRun, make_controller, make_plant, run_finger
from ilcframe.hand.tuning import pid_error_exact, tune_pid

#: SPEC §2 Table 3: E reported by the paper with its GA gains, rad^2 s
PAPER_E = {"thumb": 0.3107, "index": 0.0465, "middle": 0.1003, "ring": 0.0465, "little": 0.0607}


def convergence_times(t: np.ndarray, e: np.ndarray, band: float = 0.02) -> np.ndarray:
    """Per-joint convergence time (n,) of errors e (N, n) sampled at t (N,); inf if never inside the band."""
    out = np.empty(e.shape[1])
    for j in range(e.shape[1]):
        outside = np.flatnonzero(np.abs(e[:, j]) > band * abs(e[0, j]))
        if outside.size == 0:
            out[j] = t[0]
        elif outside[-1] == t.size - 1:
            out[j] = np.inf
        else:
            out[j] = t[outside[-1] + 1]
    return out


def overshoot(e: np.ndarray) -> np.ndarray:
    """Per-joint overshoot fraction (n,) of errors e (N, n) (module docstring)."""
    s = np.sign(e[0])
    return np.maximum(0.0, np.max(-s * e, axis=0)) / np.abs(e[0])


def oscillations(e: np.ndarray, dead_band: float = 0.005) -> np.ndarray:
    """Per-joint number of sign changes (n,) of e (N, n), ignoring |e| below dead_band |e(0)|."""
    counts = np.zeros(e.shape[1], dtype=int)
    for j in range(e.shape[1]):
        x = e[:, j]
        signs = np.sign(x[np.abs(x) > dead_band * abs(x[0])])
        counts[j] = int(np.count_nonzero(np.diff(signs)))
    return counts


def run_controller(
    hand: Hand, refs: dict[str, JointReference], cfg: ControllerConfig, t_out: np.ndarray, fingers=None
) -> dict[str, FingerRun]:
    """One run per finger with the controller ``cfg`` on ``hand.plant``."""
    out = {}
    for name in fingers or hand.fingers:
        finger = hand.fingers[name]
        ctrl = make_controller(cfg, finger, refs[name])
        out[name] = run_finger(finger, refs[name], ctrl.law(), make_plant(finger, hand.plant), t_out, hand.sim)
    return out


@dataclass
class Table3Row:
    finger: str
    E_sim: float  # simulated plant (hand.plant), rad^2 s
    E_exact: float  # closed form under a perfect model, rad^2 s
    E_paper: float
    ratio: float  # E_sim / E_paper


def table3(hand: Hand, refs: dict[str, JointReference], cfg: ControllerConfig, t_out: np.ndarray) -> list[Table3Row]:
    """E per finger with the configured (Table 3) PID gains, beside the paper's values."""
    runs = run_controller(hand, refs, replace(cfg, name="pid"), t_out)
    rows = []
    for name, run in runs.items():
        g = cfg.gains[name]
        gains = PIDGains(np.asarray(g.kp), np.asarray(g.ki), np.asarray(g.kd))
        e0 = refs[name].q[0]
        exact = pid_error_exact(gains, e0, refs[name].qd[0], horizon=hand.tf - hand.t0)
        paper = PAPER_E.get(name, np.nan)
        rows.append(Table3Row(name, run.E, exact, paper, run.E / paper))
    return rows


def simulated_pid_error(finger: Finger, ref: JointReference, hand: Hand, t_out: np.ndarray):
    """A GA fitness: gains -> E of a simulated run of ``finger`` on ``hand.plant`` (inf if it diverges)."""
    model = finger.chain()
    rsig = ref.signal()
    plant = make_plant(finger, hand.plant)

    def fitness(gains: PIDGains) -> float:
        try:
            law = ComputedTorquePID(model, gains, rsig)
            return run_finger(finger, ref, law, plant, t_out, hand.sim, record_torque=False).E
        except Exception:  # a diverging candidate is just unfit
            return np.inf

    return fitness


def exact_pid_error(ref: JointReference, horizon: float):
    """A GA fitness from the closed form (plant = model): gains -> E."""
    e0, ed0 = ref.q[0], ref.qd[0]
    return lambda gains: pid_error_exact(gains, e0, ed0, horizon)


@dataclass
class GATuning:
    finger: str
    gains: PIDGains
    E: float
    result: GAResult
    wall_s: float


def tune_finger(fitness, n: int, ga: GAConfig, finger: str) -> GATuning:
    start = time.perf_counter()
    gains, result = tune_pid(fitness, n, ga)
    return GATuning(finger, gains, result.best_fitness, result, time.perf_counter() - start)


@dataclass
class TimingComparison:
    """Wall-clock seconds per run: ``times[method]`` (n_runs,), and the tests of each LQ vs GA-PID."""

    times: dict[str, np.ndarray]
    welch_p: dict[str, float]
    mannwhitney_p: dict[str, float]
    anova_p: float
    kruskal_p: float


def timing_comparison(
    hand: Hand,
    refs: dict[str, JointReference],
    finger: str,
    t_out: np.ndarray,
    ga: GAConfig,
    alphas: Iterable[float] = (0.0, 0.1, 1.0, 10.0),
    n_runs: int = 8,
    lq_cfg: ControllerConfig | None = None,
) -> TimingComparison:
    """Computation time of GA-PID vs LQ at each alpha on one finger, n_runs each (module docstring)."""
    f = hand.fingers[finger]
    ref = refs[finger]
    base = lq_cfg or ControllerConfig()
    times: dict[str, list[float]] = {"GA-PID": []}
    alphas = list(alphas)
    for a in alphas:
        times[f"LQ alpha={a:g}"] = []
    for run in range(-1, n_runs):  # run -1: an untimed warm-up of every method (caches, lazy imports)
        start = time.perf_counter()
        fit = simulated_pid_error(f, ref, hand, t_out)
        gains, _ = tune_pid(fit, f.n, replace(ga, seed=ga.seed + run + 1))
        law = ComputedTorquePID(f.chain(), gains, ref.signal())
        run_finger(f, ref, law, make_plant(f, hand.plant), t_out, hand.sim)
        if run >= 0:
            times["GA-PID"].append(time.perf_counter() - start)
        for a in alphas:
            start = time.perf_counter()
            ctrl = make_controller(replace(base, name="lq", alpha=a), f, ref)
            run_finger(f, ref, ctrl.law(), make_plant(f, hand.plant), t_out, hand.sim)
            if run >= 0:
                times[f"LQ alpha={a:g}"].append(time.perf_counter() - start)
    arr = {k: np.asarray(v) for k, v in times.items()}
    lq_keys = [k for k in arr if k != "GA-PID"]
    welch = {k: float(stats.ttest_ind(arr[k], arr["GA-PID"], equal_var=False).pvalue) for k in lq_keys}
    mwu = {k: float(stats.mannwhitneyu(arr[k], arr["GA-PID"]).pvalue) for k in lq_keys}
    anova = float(stats.f_oneway(*[arr[k] for k in lq_keys]).pvalue)
    kw = float(stats.kruskal(*[arr[k] for k in lq_keys]).pvalue)
    return TimingComparison(arr, welch, mwu, anova, kw)
