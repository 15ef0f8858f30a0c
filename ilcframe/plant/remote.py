"""The experiment whose plant runs in another process (``plant.remote=HOST:PORT``).

It is the experiment built from the same config, with only the plant part replaced by a request to the remote
plant: inputs and evaluation are the local experiment's own, so metrics, learner updates and logs are computed
exactly as in process, from the arrays the plant returns. A result that does not fit them (an array missing, not
time-first on the trial's grid, ``info`` without what ``evaluate`` reads) raises
:class:`~ilcframe.errors.PlantReplyError` naming the problem, before anything of the trial is written.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from ilcframe.errors import ConfigError, PlantReplyError
from ilcframe.experiment import Experiment, Memory, build_experiment
from ilcframe.plant.client import PlantClient, PlantLink
from ilcframe.plant.codec import seed_json
from ilcframe.plant.contract import Observer, SplitExperiment
from ilcframe.signals import TrialRecord

log = logging.getLogger(__name__)


class RemoteExperiment:
    def __init__(self, local: SplitExperiment, client: PlantClient):
        self.local, self.client = local, client
        self.name, self.metrics = local.name, local.metrics
        self.primary_metric, self.learner = local.primary_metric, local.learner

    def run_trial(self, memory: Memory, k: int, rng: np.random.Generator) -> TrialRecord:
        return self.run_trial_observed(memory, k, rng, None, 0)

    def run_trial_observed(self, memory: Memory, k: int, rng: np.random.Generator, observe: Observer | None,
                           progress_every: int) -> TrialRecord:
        """Trial k, ``observe`` called on every ``progress_every``-th sample the plant streams (0: none)."""
        inputs = self.local.plant_inputs(memory, k)
        out = self.client.run_trial(k, seed_json(rng), inputs, observe, progress_every)
        what = f"trial {k}"
        lengths = {a.shape[0] for a in inputs.values() if a.ndim}
        if len(lengths) == 1:
            n = lengths.pop()
            bad = [f"{name} {list(a.shape)}" for name, a in out.signals.items() if a.ndim == 0 or a.shape[0] != n]
            if bad:
                raise PlantReplyError(self.client.endpoint, what, f"result arrays not time-first on the trial's "
                                                                  f"{n} samples: {', '.join(bad)}")
        try:
            return self.local.evaluate(memory, k, inputs, out)
        except (KeyError, IndexError, TypeError, ValueError) as e:  # what the plant sent does not fit evaluate
            log.debug("trial %d: evaluate failed on the plant's result", k, exc_info=True)
            got = ", ".join(f"{name} {a.dtype.str}{list(a.shape)}" for name, a in out.signals.items()) or "none"
            raise PlantReplyError(self.client.endpoint, what, f"its result does not fit experiment "
                                  f"{self.name!r} ({type(e).__name__}: {e}); it sent arrays {got}, info keys "
                                  f"{sorted(out.info)}") from e

    def close(self) -> None:
        self.client.close()


def plant_link(cfg: DictConfig | dict[str, Any]) -> PlantLink:
    node = cfg.get("plant")
    section = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node
    return PlantLink.from_section(section if isinstance(section, dict) else None)


def campaign_experiment(cfg: DictConfig) -> Experiment:
    """The experiment of a campaign: built in process, its plant replaced by the remote one if ``plant.remote``."""
    link = plant_link(cfg)
    exp = build_experiment(cfg)
    if link.remote is None:
        return exp
    if not isinstance(exp, SplitExperiment):
        raise ConfigError("plant.remote", f"experiment {exp.name!r} does not offer its plant for remote execution",
                          "experiments with plant / plant_inputs / evaluate, e.g. finger, wholearm_*")
    client = PlantClient(link, exp.name)
    try:
        hello = client.hello()
    except Exception:
        client.close()
        raise
    specs = {name: s.as_json() for name, s in exp.plant.input_specs().items()}
    if {n: s["shape"] for n, s in hello.get("inputs", {}).items()} != {n: s["shape"] for n, s in specs.items()}:
        client.close()
        raise ConfigError("plant.remote", f"the plant at {link.remote} takes inputs {hello.get('inputs')}, this "
                                          f"campaign sends {specs}; serve it with the same experiment config")
    return RemoteExperiment(exp, client)
