"""The plant contract: what an experiment implements so that its plant can run in another process.

An experiment that offers its plant splits its trial in two (``run_trial`` stays their composition):

    inputs = experiment.plant_inputs(memory, k)              reference + feedforward arrays, time-first
    output = experiment.plant.execute(inputs, k, rng)        the plant part: moves the rig, records raw signals
    record = experiment.evaluate(memory, k, inputs, output)  the campaign part: errors, metrics, TrialRecord

``rng`` is the trial's Generator, rebuilt on the plant's side from the seed that travels with the request, so a
remote trial draws the same noise as an in-process one. A served plant checks every request before moving anything
(:func:`check_request`, called by the server): the named inputs with their exact shapes, float64, finite, within the
limits of :class:`InputSpec`, then the plant's own ``check`` (e.g. that the reference is the one it is configured
for). A refusal raises :class:`~ilcframe.errors.PlantRefusedError` with the protocol's reason name. In process the
simulator runs the request as it always did (saturating the command at the motor limit), so in-process results and
the runner's divergence handling are unchanged; a rig must never be asked for what it cannot do.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ilcframe.errors import PlantRefusedError
from ilcframe.experiment import Learner, Memory
from ilcframe.signals import CameraFrame, TrialRecord

#: called by a plant during a trial with the sample time (s) and that sample's values (name -> 1-D array)
Observer = Callable[[float, Mapping[str, np.ndarray]], None]


@dataclass(frozen=True)
class InputSpec:
    """One input array of a trial request: exact shape, and elementwise bounds lo <= x <= hi (None: none)."""

    shape: tuple[int, ...]
    lo: float | None = None
    hi: float | None = None
    unit: str = ""

    def as_json(self) -> dict[str, Any]:
        return {"shape": list(self.shape), "dtype": "<f8", "lo": self.lo, "hi": self.hi, "unit": self.unit}


@dataclass
class PlantOutput:
    """What a plant returns for one trial: time-first raw signals, the camera frames, JSON-able info."""

    signals: dict[str, np.ndarray]
    frames: list[CameraFrame] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)


class Plant(Protocol):
    def input_specs(self) -> dict[str, InputSpec]:
        """The inputs every trial request must carry."""
        ...

    def check(self, inputs: Mapping[str, np.ndarray]) -> None:
        """Plant-specific checks after the specs' (raise PlantRefusedError)."""
        ...

    def execute(self, inputs: Mapping[str, np.ndarray], k: int, rng: np.random.Generator,
                observe: Observer | None = None) -> PlantOutput:
        """Trial k: run it, return the raw signals (a server has checked the request with :func:`check_request`)."""
        ...


@runtime_checkable
class SplitExperiment(Protocol):
    """An experiment whose plant can run elsewhere (see the module docstring)."""

    name: str
    metrics: dict[str, str]
    primary_metric: str
    learner: Learner
    plant: Plant

    def plant_inputs(self, memory: Memory, k: int) -> dict[str, np.ndarray]: ...

    def evaluate(self, memory: Memory, k: int, inputs: Mapping[str, np.ndarray],
                 output: PlantOutput) -> TrialRecord: ...

    def run_trial(self, memory: Memory, k: int, rng: np.random.Generator) -> TrialRecord: ...


def run_split_trial(exp: SplitExperiment, memory: Memory, k: int, rng: np.random.Generator,
                    observe: Observer | None = None) -> TrialRecord:
    """One in-process trial of a split experiment: plant part, then campaign part."""
    inputs = exp.plant_inputs(memory, k)
    return exp.evaluate(memory, k, inputs, exp.plant.execute(inputs, k, rng, observe))


def check_request(plant: Plant, inputs: Mapping[str, np.ndarray]) -> None:
    """Refuse a request that does not fit the plant (PlantRefusedError naming the reason and the input)."""
    specs = plant.input_specs()
    missing, extra = sorted(set(specs) - set(inputs)), sorted(set(inputs) - set(specs))
    if missing or extra:
        raise PlantRefusedError("inputs", f"missing {missing or 'none'}, unexpected {extra or 'none'}; "
                                          f"the plant takes {sorted(specs)}")
    for name, spec in specs.items():
        x = inputs[name]
        if not isinstance(x, np.ndarray) or x.dtype != np.float64:
            raise PlantRefusedError("dtype", f"input {name!r} must be a float64 array, got "
                                             f"{getattr(x, 'dtype', type(x).__name__)}")
        if x.shape != spec.shape:
            raise PlantRefusedError("shape", f"input {name!r} has shape {x.shape}, the plant needs {spec.shape}")
        bad = np.flatnonzero(~np.isfinite(x.reshape(-1)))
        if bad.size:
            raise PlantRefusedError("non_finite", f"input {name!r} holds {bad.size} NaN/inf value(s), the first at "
                                                  f"flat index {int(bad[0])}")
        for bound, over, word in ((spec.hi, x > (spec.hi if spec.hi is not None else math.inf), "above"),
                                  (spec.lo, x < (spec.lo if spec.lo is not None else -math.inf), "below")):
            idx = np.flatnonzero(over.reshape(-1))
            if idx.size:
                i = int(idx[0])
                raise PlantRefusedError("limit", f"input {name!r} is {word} its limit {bound} {spec.unit} at "
                                                 f"{idx.size} sample(s), the first at flat index {i} "
                                                 f"(value {x.reshape(-1)[i]:.6g})")
    plant.check(inputs)

