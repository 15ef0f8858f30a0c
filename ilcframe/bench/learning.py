"""``python -m ilcframe.bench learning``: every registered learning law on the same plants, side by side.

Plants (``--plants``):
- ``first_order``: y(t+1) = a y(t) + b u(t) + d(t), a = 0.95, b = 0.05, dt = 0.01 s, 3 s; a smooth reference, a
  repeating disturbance d and measurement noise (sigma 1e-4); its learner's model is the lifted (a, b_model).
- ``finger``: the ``finger`` experiment (the Pymunk rig; its learner's model is the linear PD loop without
  gravity, friction or payload, so every case carries that unmodelled part too).
- ``hand_index``: the ``hand_ilc`` experiment on the index finger alone (``hand.active=[index]``, 3 inputs), over a
  5 s grasp (``hand.tf=5``); its norm-optimal laws weigh the input change with s = 1000 (their default 1e-4 asks
  for the ~10 N m that would cancel the start-up error at t = 0, and diverges).

Cases, for each plant: the model as configured (``model_error`` 0), the model's gain 20 % high (b_model = 1.2 b;
the finger's and the hand's believed inertia 1/1.2 of theirs, ``model_error`` 0.2), and an input bound that binds
(``input_bound``: 0.7 times the peak feedforward the default law learns unbounded): the plant saturates the
feedforward it applies at +-bound, and a law with bounds of its own (``constrained``) is told them.

Each law runs ``--trials`` trials (every rollout counts, the model-free law's probes included) from zero
feedforward, with its registered defaults; the plant's error metric (``first_order``: RMS error; the
experiments: their primary metric) gives, relative to trial 1: the first trial at or below 10 % and 1 % (null:
never), and the last learned trial's ratio (a probe trial's error is not the learned input's: the model-free law's
probes count as trials but not as errors); ``update_ms`` is the median time of ``learner.update``. A law that
refuses the plant (the SISO-only model-free law on 3 inputs, the hand's inertia law elsewhere) is reported as
skipped, with its reason. One JSON line per law
and case on stdout, the same as a table on stderr at the end (per case: trials to 10 % / 1 % / the final ratio);
``--figure PATH`` draws error ratio against trial, a panel per plant and case.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ilcframe.bench._util import emit
from ilcframe.config.store import compose_config
from ilcframe.errors import DivergenceError, IlcError
from ilcframe.experiment import build_experiment
from ilcframe.learning.lifted import lifted_matrix
from ilcframe.learning.model_free import is_probe
from ilcframe.learning.registry import PlantModel, build_learner, law_names, law_spec
from ilcframe.signals import TrialRecord

MODEL_ERROR = 0.2  # relative error of the model's input gain
BOUND_FRACTION = 0.7  # the binding input bound, times the unbounded default law's peak feedforward
PLANTS = ("first_order", "finger", "hand_index")


class FirstOrder:
    """The first-order plant as an experiment: ``learner``, ``plant_model()``, ``run_trial``; metric rms_error."""

    primary_metric = "rms_error"
    a, b, dt, duration, noise = 0.95, 0.05, 0.01, 3.0, 1e-4

    def __init__(self, learner_section: dict, model_gain: float = 1.0):
        self.t = np.arange(round(self.duration / self.dt) + 1) * self.dt
        s = np.clip(self.t / self.duration, 0, 1)
        self.r = (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]  # rest to rest, 0 -> 1
        self.d = 0.05 * np.sin(2 * np.pi * 0.7 * self.t)[:, None]
        self.model_gain = model_gain
        self.learner = build_learner(learner_section, self.plant_model(), default="pd_type")

    def plant_model(self) -> PlantModel:
        n, b_model = self.t.size, self.b * self.model_gain
        A, B, C, D = np.array([[self.a]]), np.array([[b_model]]), np.eye(1), np.zeros((1, 1))
        return PlantModel(n_samples=n, n_inputs=1, dt=self.dt, shift=1, state_space=(A, B, C, D),
                          lifted=lambda: lifted_matrix(A, B, C, D, n - 1, relative_degree_shift=1),
                          linearised=lambda x: lifted_matrix(A, B, C, D, n - 1, relative_degree_shift=1),
                          trajectory_signal="measured")

    def run_trial(self, memory, k: int, rng: np.random.Generator) -> TrialRecord:
        u = memory["feedforward"][:, 0]
        y = np.zeros(self.t.size)
        for i in range(self.t.size - 1):
            y[i + 1] = self.a * y[i] + self.b * u[i] + self.d[i, 0]
        meas = y + rng.normal(0, self.noise, y.size)
        e_true = self.r[:, 0] - y
        return TrialRecord(t=self.t, signals={"error": (self.r[:, 0] - meas)[:, None], "measured": meas[:, None]},
                           metrics={"rms_error": float(np.sqrt(np.mean(e_true[1:] ** 2)))})


@dataclass(frozen=True)
class Plant:
    """How the bench builds a plant for a law: ``make(learner_section, model_error)`` -> an experiment."""

    name: str
    make: Callable[[dict, float], object]
    trials: int
    law_settings: Mapping[str, dict] = field(default_factory=dict)  # keys a law needs on this plant


def _experiment(base: list[str], model_error_overrides: Callable[[float], list[str]]):
    def make(learner: dict, model_error: float):
        over = [*base, *_overrides(learner)]
        if model_error:
            over += model_error_overrides(model_error)
        return build_experiment(compose_config("config", over))
    return make


def plants(trials: int) -> dict[str, Plant]:
    """The plants on offer; a model error ``me`` makes the model's input gain (1 + me) times the plant's."""
    return {
        "first_order": Plant("first_order", lambda learner, me: FirstOrder(learner, model_gain=1 + me), trials),
        "finger": Plant("finger", _experiment(["experiment=finger"],  # believed inertia 5e-3 kg m^2 / (1 + me)
                                              lambda me: [f"model.joint_inertia={5e-3 / (1 + me)!r}"]), trials),
        # a 5 s grasp (the paper's is 20 s): N = 501 samples of 3 inputs keep the dense lifted laws affordable
        "hand_index": Plant("hand_index", _experiment(  # the plant's links (1 + me) times heavier still
            ["experiment=hand_ilc", "hand.active=[index]", "hand.tf=5.0"],
            lambda me: [f"hand.plant.mass_scale={1.3 * (1 + me)!r}"]), max(8, trials // 2),
            law_settings={law: {"s": 1000.0} for law in ("norm_optimal", "constrained", "norm_optimal_ltv")}),
    }


def run_law(exp, trials: int, bound: float | None, seed: int = 0) -> tuple[list[float], list[float], float]:
    """(error metric per trial, update seconds per trial, peak |feedforward| learned) of ``exp``'s learner; a trial
    whose simulation diverges ends the run, its error inf; a probe trial's error is nan (it counts as a trial, but
    its error is not the learned input's)."""
    rng = np.random.default_rng(seed)
    memory = exp.learner.initial()
    key = getattr(exp.plant_model(), "memory_key", "feedforward") if hasattr(exp, "plant_model") else "feedforward"
    errors, updates, peak = [], [], 0.0
    for k in range(1, trials + 1):
        applied = memory if bound is None else {**memory, key: np.clip(memory[key], -bound, bound)}
        probe = is_probe(memory)
        try:
            record = exp.run_trial(applied, k, rng)
        except DivergenceError:
            errors.append(math.inf)
            break
        errors.append(math.nan if probe else float(record.metrics[exp.primary_metric]))
        t0 = time.perf_counter()
        memory = exp.learner.update(memory, record, k)
        updates.append(time.perf_counter() - t0)
        peak = max(peak, float(np.max(np.abs(memory[key]))))
    return errors, updates, peak


def _trials_to(errors: Sequence[float], fraction: float) -> int | None:
    return next((k for k, e in enumerate(errors, 1) if e <= fraction * errors[0]), None)  # nan compares False


def _final_ratio(errors: Sequence[float]) -> float | None:
    """The last learned trial's error over trial 1's (probes skipped); None when the run diverged."""
    last = next(e for e in reversed(errors) if not math.isnan(e))
    return None if math.isinf(last) else round(last / errors[0], 6)


def _learner_section(law: str, bound: float | None, settings: Mapping[str, dict]) -> dict:
    """The law's registered defaults, every key spelt out (an experiment's own section may hold other values for a
    key it shares, e.g. the hand's kLP), then the plant's settings for the law, and for a law with bounds of its
    own the bound."""
    section = dataclasses.asdict(law_spec(law).config())
    section.update(settings.get(law, {}))
    if bound is not None and {"u_min", "u_max"} <= set(section):
        section.update(u_min=-bound, u_max=bound)
    return section


def _overrides(section: Mapping, prefix: str = "learner") -> list[str]:
    """A (nested) learner section as Hydra overrides, ``++learner.q_filter.cutoff_hz=5.0``, null for None."""
    out = []
    for key, value in section.items():
        if isinstance(value, Mapping):
            out += _overrides(value, f"{prefix}.{key}")
        else:
            text = "null" if value is None else value if isinstance(value, str) else repr(value)
            out.append(f"++{prefix}.{key}={text}")
    return out


def draw(results: dict[tuple[str, str], dict[str, list[float]]], path: str) -> None:
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    keys = sorted(results)
    plants_ = sorted({p for p, _ in keys}, key=PLANTS.index)
    laws = sorted({law for by_law in results.values() for law in by_law})
    colour = {law: f"C{i % 10}" for i, law in enumerate(laws)}  # one colour per law in every panel
    cases = CASES
    fig = Figure(figsize=(4.2 * len(cases), 3.2 * len(plants_) + 0.6), layout="constrained")
    axes = fig.subplots(len(plants_), len(cases), squeeze=False)
    for i, plant in enumerate(plants_):
        for j, case in enumerate(cases):
            ax = axes[i][j]
            for law, errs in results.get((plant, case), {}).items():
                ratio = np.asarray(errs) / errs[0]
                learned = np.isfinite(ratio)  # probe trials (nan) are left out, the line joins the learned ones
                trial = np.arange(1, len(errs) + 1)
                ax.semilogy(trial[learned], ratio[learned], color=colour[law], lw=1.4)
                if np.isinf(ratio[-1]):  # a diverged simulation: an x at the top, at the trial it diverged in
                    ax.plot(len(errs), 0.97, "x", color=colour[law], ms=9, mew=2, transform=ax.get_xaxis_transform())
            ax.axhline(0.1, color="0.6", ls=":", lw=1)
            ax.axhline(0.01, color="0.6", ls=":", lw=1)
            ax.set_title(f"{plant}: {case}", fontsize=10)
            ax.set_xlabel("trial")
            if j == 0:
                ax.set_ylabel("error / trial 1's")
            ax.grid(True, which="major", alpha=0.3)
    handles = [Line2D([], [], color=colour[law], lw=1.6, label=law) for law in laws]
    handles.append(Line2D([], [], color="0.3", ls="", marker="x", mew=2, label="diverged (at that trial)"))
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 5), fontsize=8)
    fig.savefig(path, dpi=110)


CASES = ("model as given", "model gain +20 %", "input bound")


def _cell(errors: Sequence[float] | None, skipped: str = "") -> str:
    """'10 % / 1 % / final' of one law and case (trials, or - for never), 'diverged at k', or why it was skipped."""
    if errors is None:
        return skipped
    if math.isinf(errors[-1]):
        return f"diverged at {len(errors)}"
    hit = [_trials_to(errors, f) for f in (0.1, 0.01)]
    return " / ".join("-" if h is None else str(h) for h in hit) + f" / {_final_ratio(errors):.2g}"


def print_table(cells: dict[tuple[str, str], dict[str, str]], out=sys.stderr) -> None:
    """The comparison as a table (stderr: stdout is JSON lines): per plant and law, per case 10 % / 1 % / final."""
    rows = [("plant", "law", *CASES)] + [(plant, law, *(by_case.get(c, "") for c in CASES))
                                         for (plant, law), by_case in cells.items()]
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        print("  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip(), file=out)


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(prog="python -m ilcframe.bench learning")
    ap.add_argument("--plants", default=",".join(PLANTS), help=f"comma-separated subset of {list(PLANTS)}")
    ap.add_argument("--laws", default="", help="comma-separated learner names (default: every registered law)")
    ap.add_argument("--trials", type=int, default=30, help="trials per law and case (hand_index: half)")
    ap.add_argument("--figure", default="", help="write the error-against-trial figure here (PNG)")
    args = ap.parse_args(argv)
    laws = [n for n in (args.laws.split(",") if args.laws else law_names()) if n]
    offered = plants(args.trials)
    results: dict[tuple[str, str], dict[str, list[float]]] = {}
    cells: dict[tuple[str, str], dict[str, str]] = {}
    unknown = [p for p in args.plants.split(",") if p not in offered]
    if unknown or args.trials < 2:
        ap.error(f"--plants: unknown {unknown}, choose from {list(PLANTS)}" if unknown else "--trials must be >= 2")
    for plant_name in args.plants.split(","):
        plant = offered[plant_name]
        _, _, peak = run_law(plant.make({}, 0.0), plant.trials, None)  # the default law's unbounded feedforward
        bound = BOUND_FRACTION * peak
        for case, model_error, case_bound in zip(CASES, (0.0, MODEL_ERROR, 0.0), (None, None, bound), strict=True):
            for law in laws:
                try:
                    exp = plant.make(_learner_section(law, case_bound, plant.law_settings), model_error)
                    errors, updates, _ = run_law(exp, plant.trials, case_bound)
                except IlcError as e:  # a law this plant cannot take (a SISO-only law on 3 inputs), or that fails
                    emit("learning", algorithm=law, plant=plant_name, model_error=model_error, input_bound=case_bound,
                         skipped=f"{type(e).__name__}: {e}")
                    cells.setdefault((plant_name, law), {})[case] = f"skipped ({type(e).__name__})"
                    continue
                results.setdefault((plant_name, case), {})[law] = errors
                cells.setdefault((plant_name, law), {})[case] = _cell(errors)
                emit("learning", algorithm=law, plant=plant_name, model_error=model_error,
                     input_bound=None if case_bound is None else round(case_bound, 6),
                     trials_to_10pct=_trials_to(errors, 0.1), trials_to_1pct=_trials_to(errors, 0.01),
                     final_ratio=_final_ratio(errors),
                     update_ms=round(statistics.median(updates) * 1e3, 3),
                     trials=plant.trials, diverged_at=len(errors) if math.isinf(errors[-1]) else None,
                     needs_model=law_spec(law).needs_model)
    print_table(cells)
    if args.figure:
        draw(results, args.figure)
        emit("learning_figure", path=args.figure)
