"""The experiment whose plant runs in another process (``plant.remote=HOST:PORT``).

It is the experiment built from the same config, with only the plant part replaced by a request to the remote
plant: inputs and evaluation are the local experiment's own, so metrics, learner updates and logs are computed
exactly as in process, from the arrays the plant returns.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from ilcframe.errors import ConfigError
from ilcframe.experiment import Experiment, Memory, build_experiment
from ilcframe.plant.client import PlantClient, PlantLink
from ilcframe.plant.codec import seed_json
from ilcframe.plant.contract import Observer, SplitExperiment
from ilcframe.signals import TrialRecord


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
        return self.local.evaluate(memory, k, inputs, out)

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
