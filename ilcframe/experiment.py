"""The experiment contract and the experiment registry.

An experiment is one repeated task on one plant. The trial manager (``ilcframe.runner``) drives it:

    memory_1 = experiment.learner.initial()
    for k = 1 .. n_trials:
        record_k     = experiment.run_trial(memory_k, k, rng_k)        # one full episode from the same start
        memory_{k+1} = experiment.learner.update(memory_k, record_k, k)

``Memory`` is a flat mapping from names to numpy arrays: everything the learner needs from past trials (the current
feedforward, and e.g. for the gradient law the torques and costs of trials 1 and k-1). It is what the trial manager
persists after every trial, so it must hold *all* learner state; a learner keeps nothing else between trials.

Experiments are offered by name (the config's ``experiment_name``) through the entry-point group
``ilcframe.experiments`` of any installed package (``finger = "ilcframe.finger.campaign:build"`` in ilcframe's own
``pyproject.toml``), or registered in-process with ``@register_experiment(name)``. A builder turns the composed
config into an experiment::

    def build(cfg: DictConfig) -> Experiment: ...

Only the module of the experiment asked for is imported.

``cfg`` is the whole composed run config (``experiment_name``, ``campaign`` and the experiment's own sections);
:func:`~ilcframe.config.sections.typed_section` (re-exported here) turns one section into a validated frozen
dataclass, with errors naming the key.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib.metadata import EntryPoint, entry_points
from typing import Protocol

import numpy as np
from omegaconf import DictConfig, OmegaConf

from ilcframe.config.sections import check, typed_section
from ilcframe.errors import ConfigError
from ilcframe.signals import TrialRecord

__all__ = ["ENTRY_POINT_GROUP", "Experiment", "Learner", "Memory", "build_experiment", "check", "experiment_builder",
           "experiment_names", "register_experiment", "typed_section", "without_plant_link"]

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

#: the entry-point group through which packages (ilcframe's areas and other labs' packages) offer experiments:
#: ``name = "module:builder"``, the name being the config's ``experiment_name``
ENTRY_POINT_GROUP = "ilcframe.experiments"

_REGISTRY: dict[str, Builder] = {}


def register_experiment(name: str) -> Callable[[Builder], Builder]:
    """Decorator registering a builder under ``name`` in this process (a notebook, a test, a script).

    Packages offer experiments through the ``ilcframe.experiments`` entry-point group instead, so that nothing
    is imported before it is asked for; a name registered here takes precedence over an entry point."""

    def deco(fn: Builder) -> Builder:
        if name in _REGISTRY and _REGISTRY[name] is not fn:
            raise RuntimeError(f"experiment '{name}' registered twice")
        _REGISTRY[name] = fn
        return fn

    return deco


def _entry_points() -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def experiment_names() -> list[str]:
    """Every experiment name on offer (registered here or through entry points), importing none of them."""
    return sorted(set(_REGISTRY) | set(_entry_points()))


def experiment_builder(name: str) -> Builder:
    """The builder for ``name``: imports only the module that provides it."""
    if name in _REGISTRY:
        return _REGISTRY[name]
    eps = _entry_points()
    if name not in eps:
        raise ConfigError("experiment_name", f"unknown experiment {name!r}", ", ".join(experiment_names()) or "none")
    try:
        builder = eps[name].load()
    except (ImportError, AttributeError) as e:
        raise ConfigError(
            "experiment_name",
            f"experiment {name!r} is offered by entry point {eps[name].value!r}, which cannot be loaded: {e}",
            "reinstall the package that provides it",
        ) from None
    if not callable(builder):
        raise ConfigError("experiment_name", f"entry point {eps[name].value!r} of experiment {name!r} is not callable")
    return builder


#: keys of the ``plant`` section that say how to reach the plant (``ilcframe.plant``), not what it is; they are
#: removed before a builder sees the section
PLANT_LINK_KEYS = ("remote", "retries", "timeout_s", "token")


def without_plant_link(cfg: DictConfig) -> DictConfig:
    """``cfg`` without :data:`PLANT_LINK_KEYS` in its ``plant`` section (and without the section if that empties it)."""
    plant = cfg.get("plant")
    if not isinstance(plant, DictConfig) or not any(key in plant for key in PLANT_LINK_KEYS):
        return cfg
    out = OmegaConf.to_container(cfg, resolve=False)
    for key in PLANT_LINK_KEYS:
        out["plant"].pop(key, None)
    if not out["plant"]:
        del out["plant"]
    return OmegaConf.create(out)


def build_experiment(cfg: DictConfig) -> Experiment:
    """Build the experiment named by ``cfg.experiment_name``."""
    name = cfg.get("experiment_name")
    if not isinstance(name, str):
        raise ConfigError("experiment_name", f"must name an experiment, got {name!r}", ", ".join(experiment_names()))
    from ilcframe.config.store import check_run_folder

    check_run_folder(cfg.get("run_folder", name))
    return experiment_builder(name)(without_plant_link(cfg))
