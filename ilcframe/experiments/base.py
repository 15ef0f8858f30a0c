"""The experiment contract and the experiment registry.

An experiment is one repeated task on one plant. The trial manager (``ilcframe.runner``) drives it:

    memory_1 = experiment.learner.initial()
    for k = 1 .. n_trials:
        record_k     = experiment.run_trial(memory_k, k, rng_k)        # one full episode from the same start
        memory_{k+1} = experiment.learner.update(memory_k, record_k, k)

``Memory`` is a flat mapping from names to numpy arrays: everything the learner needs from past trials (the current
feedforward, and e.g. for the gradient law the torques and costs of trials 1 and k-1). It is what the trial manager
persists after every trial, so it must hold *all* learner state; a learner keeps nothing else between trials.

Experiments register a builder under their config name::

    @register_experiment("finger")
    def build(cfg: DictConfig) -> Experiment: ...

``cfg`` is the whole composed run config (``experiment_name``, ``campaign`` and the experiment's own sections);
:func:`~ilcframe.config.sections.typed_section` (re-exported here) turns one section into a validated frozen
dataclass, with errors naming the key.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from omegaconf import DictConfig

from ilcframe.config.sections import check, typed_section
from ilcframe.errors import ConfigError
from ilcframe.signals import TrialRecord

__all__ = ["Experiment", "Learner", "Memory", "build_experiment", "check", "experiment_names",
           "register_experiment", "typed_section"]

Memory = dict[str, np.ndarray]


class Learner(Protocol):
    def initial(self) -> Memory:
        """The memory before trial 1 (e.g. zero feedforward)."""
        ...

    def update(self, memory: Memory, record: TrialRecord, k: int) -> Memory:
        """The memory for trial k+1 from the memory used in trial k and that trial's record.

        Must be a pure function of its arguments (no hidden state): resume relies on it.
        A failed trial (``record.status == "failed"``) is never passed here; the manager keeps the last memory.
        """
        ...


class Experiment(Protocol):
    name: str
    #: metric name -> description with unit, e.g. {"rms_joint_error_rad": "RMS joint tracking error, rad"}
    metrics: dict[str, str]
    #: the metric the trial manager uses for convergence, divergence and convergence.png
    primary_metric: str
    learner: Learner

    def run_trial(self, memory: Memory, k: int, rng: np.random.Generator) -> TrialRecord:
        """Run trial k with the feedforward in ``memory``; ``rng`` is the trial's own seeded Generator."""
        ...


Builder = Callable[[DictConfig], Experiment]
_REGISTRY: dict[str, Builder] = {}


def register_experiment(name: str) -> Callable[[Builder], Builder]:
    """Decorator registering an experiment builder under ``name`` (the config's ``experiment_name``)."""

    def deco(fn: Builder) -> Builder:
        if name in _REGISTRY and _REGISTRY[name] is not fn:
            raise RuntimeError(f"experiment '{name}' registered twice")
        _REGISTRY[name] = fn
        return fn

    return deco


def experiment_names() -> list[str]:
    _import_all()
    return sorted(_REGISTRY)


def build_experiment(cfg: DictConfig) -> Experiment:
    """Build the experiment named by ``cfg.experiment_name``."""
    _import_all()
    name = cfg.get("experiment_name")
    if name not in _REGISTRY:
        raise ConfigError("experiment_name", f"unknown experiment {name!r}", ", ".join(sorted(_REGISTRY)))
    return _REGISTRY[name](cfg)


def _import_all() -> None:
    # Experiment modules register themselves on import; import every module of this package once.
    import importlib
    import pkgutil

    import ilcframe.experiments as pkg

    for mod in pkgutil.iter_modules(pkg.__path__):
        if not mod.name.startswith("_") and mod.name != "base":
            importlib.import_module(f"ilcframe.experiments.{mod.name}")


def asdict(obj: Any) -> dict[str, Any]:
    return dataclasses.asdict(obj)
