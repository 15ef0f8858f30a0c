"""Experiments ``wholearm_asym_hexagon``, ``wholearm_regular_hexagon``, ``wholearm_asym_hexagon_roll`` and
``wholearm_regular_hexagon_roll``: whole-arm manipulation learned over trials by the combined torque/velocity ILC
(SPEC §1 "Iterative learning control" and "Reported results"; seed 001 §IV-V).

Parts, each in its own module of :mod:`ilcframe.wholearm.campaign`:

- the reference (``reference`` section, :class:`ReferenceSourceConfig`): a contact-state plan of the task
  (``reference.kind: plan``, :mod:`~ilcframe.wholearm.campaign.plan`: a plan file, or the ``task`` planned with the
  ``planner`` section) or the single-mode push of :mod:`~ilcframe.wholearm.campaign.push` (``reference.kind: push``),
  as a :class:`~ilcframe.wholearm.campaign.reference.Reference`;
- the plant: the Pymunk rig built from the planner's ``rig`` / ``object`` configs changed by ``mismatch``
  (:mod:`~ilcframe.wholearm.campaign.mismatch`), so that executing the plan open loop misses the goal, with the
  velocity finger's feedback gains of eq. 6 from ``controller``; :mod:`~ilcframe.wholearm.campaign.plant` is its
  side of the ``ilcframe.plant`` contract;
- the camera: ``camera`` / ``markers`` configs (``ilcframe.vision``) at the trial's frame rate, drawing the markers
  where they really are; the learner's object error comes only from it;
- the learner: :class:`~ilcframe.wholearm.campaign.learner.WholeArmLearner` (eqs. 6-9; ``learner`` section,
  :mod:`~ilcframe.wholearm.campaign.config`);
- the trial loop and faults: :mod:`~ilcframe.wholearm.campaign.trial` (``trial`` section),
  :mod:`~ilcframe.wholearm.campaign.faults` (``faults`` section); record and metrics:
  :mod:`~ilcframe.wholearm.campaign.record`.

All four experiment names build the same experiment with :func:`build`; they differ in their config files
(``conf/experiment/wholearm_*.yaml``: task, rig, object, gains).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from ilcframe.errors import ConfigError, IlcError, PlanMismatchError
from ilcframe.experiment import Memory, check, typed_section
from ilcframe.plant.contract import PlantOutput, run_split_trial
from ilcframe.signals import TrialRecord
from ilcframe.vision.config import camera_config, marker_config
from ilcframe.vision.scene import MarkerLayout
from ilcframe.wholearm.campaign.config import (
    ControllerConfig,
    FaultConfig,
    MismatchConfig,
    TrialConfig,
    WholeArmLearnerConfig,
)
from ilcframe.wholearm.campaign.learner import WholeArmLearner
from ilcframe.wholearm.campaign.mismatch import true_layouts, true_markers
from ilcframe.wholearm.campaign.plan import PlanSourceConfig, plan_reference
from ilcframe.wholearm.campaign.plant import WholeArmPlant, trial_data
from ilcframe.wholearm.campaign.push import PushConfig, push_reference
from ilcframe.wholearm.campaign.record import METRICS, PRIMARY, build_record, declared_metrics
from ilcframe.wholearm.campaign.reference import Reference
from ilcframe.wholearm.campaign.trial import TrialRunner, in_loop_camera_config, misplaced_marker_camera
from ilcframe.wholearm.mechanics.layout import ObjectConfig, RigConfig, object_layout, rig_layout


@dataclass(frozen=True)
class ReferenceSourceConfig:
    """Where the reference comes from: ``kind`` names an entry of :data:`REFERENCE_SOURCES`."""

    kind: str = "plan"
    plan: PlanSourceConfig = field(default_factory=PlanSourceConfig)
    push: PushConfig = field(default_factory=PushConfig)

    def __post_init__(self) -> None:
        check(self.kind in REFERENCE_SOURCES, "kind", repr(self.kind), ", ".join(sorted(REFERENCE_SOURCES)))


def _push_source(cfg: DictConfig, src: ReferenceSourceConfig, rig: RigConfig, obj: ObjectConfig) -> Reference:
    return push_reference(rig_layout(rig), object_layout(obj), src.push)


def _plan_source(cfg: DictConfig, src: ReferenceSourceConfig, rig: RigConfig, obj: ObjectConfig) -> Reference:
    return plan_reference(cfg, src.plan, rig, obj)


#: reference.kind -> builder (whole config, reference section, nominal rig and object configs) -> Reference
REFERENCE_SOURCES: dict[str, Callable[..., Reference]] = {"plan": _plan_source, "push": _push_source}


class WholeArmExperiment:
    """The whole-arm ILC experiment (module docstring)."""

    metrics = METRICS
    primary_metric = PRIMARY

    def __init__(self, name: str, ref: Reference, learner: WholeArmLearner, runner: TrialRunner, trial: TrialConfig,
                 tau_limit: float):
        self.name, self.ref, self.learner, self.runner, self.trial = name, ref, learner, runner, trial
        self.metrics = declared_metrics(ref)  # the push metrics only where the plan has a push
        self.plant = WholeArmPlant(runner, tau_limit)

    def plant_inputs(self, memory: Memory, k: int) -> dict[str, np.ndarray]:
        """The reference and the feedforwards (``tau_V``, ``tau_T``) trial k sends to the rig, each (N,)."""
        if not np.array_equal(memory.get("reference_digest"), self.learner.digest):
            raise PlanMismatchError(
                f"trial {k}: the memory was learned on another reference than {self.ref.source!r}; "
                "the plan changed since the run started (re-plan gave other data, or another plan file)"
            )
        return {**self.plant.reference, "tau_V": memory["tau_V"], "tau_T": memory["tau_T"]}

    def run_trial(self, memory: Memory, k: int, rng: np.random.Generator) -> TrialRecord:
        return run_split_trial(self, memory, k, rng)

    def evaluate(self, memory: Memory, k: int, inputs, out: PlantOutput) -> TrialRecord:
        return build_record(self.ref, trial_data(out), (memory["tau_V"], memory["tau_T"]), self.trial)


def _section(cfg: DictConfig, key: str) -> Any:
    node = cfg.get(key)
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node


def _check_task_names(cfg: DictConfig, rig: RigConfig, obj: ObjectConfig) -> None:
    """The ``planner`` and ``task`` sections are valid, and the task's ``rig`` and ``object`` name the rig and
    object this config composes (else the plan would be for other bodies than the ones simulated)."""
    from ilcframe.wholearm.planning.config import PlannerConfig, TaskConfig

    if _section(cfg, "planner") is not None:  # checked even where the reference does not plan
        typed_section(_section(cfg, "planner"), PlannerConfig, "planner")
    task = _section(cfg, "task")
    if task is None:
        return
    typed_section(task, TaskConfig, "task")
    for key, used in (("rig", rig.name), ("object", obj.name)):
        named = task.get(key, used)
        check(named == used, f"task.{key}", f"names {key} {named!r}, but the config composes {key} {used!r}",
              f"{used!r}, or compose {key}={named}")


def build(cfg: DictConfig) -> WholeArmExperiment:
    """Build the experiment from the whole composed config (sections in the module docstring)."""
    rig_cfg = typed_section(_section(cfg, "rig"), RigConfig, "rig")
    obj_cfg = typed_section(_section(cfg, "object"), ObjectConfig, "object")
    learner_cfg = typed_section(_section(cfg, "learner"), WholeArmLearnerConfig, "learner")
    mismatch = typed_section(_section(cfg, "mismatch"), MismatchConfig, "mismatch")
    controller = typed_section(_section(cfg, "controller"), ControllerConfig, "controller")
    trial = typed_section(_section(cfg, "trial"), TrialConfig, "trial")
    faults = typed_section(_section(cfg, "faults"), FaultConfig, "faults")
    src = typed_section(_section(cfg, "reference"), ReferenceSourceConfig, "reference")
    marker_cfg = marker_config(_section(cfg, "markers"))
    camera_cfg = camera_config(_section(cfg, "camera"))
    _check_task_names(cfg, rig_cfg, obj_cfg)
    rig_true, obj_true = true_layouts(rig_cfg, obj_cfg, mismatch, controller)  # checks the layouts before planning
    markers = MarkerLayout.from_config(marker_cfg)
    markers.check_inside(obj_true.vertices)
    real_markers = true_markers(markers, mismatch)
    real_markers.check_inside(obj_true.vertices, "mismatch.marker_offset_m")
    try:
        camera = misplaced_marker_camera(in_loop_camera_config(camera_cfg, trial), markers, real_markers)
    except IlcError:
        raise
    except (ValueError, ArithmeticError) as e:  # a camera the vision code cannot calibrate or place; it says why
        raise ConfigError("camera", str(e).splitlines()[0] if str(e) else type(e).__name__) from None
    ref = REFERENCE_SOURCES[src.kind](cfg, src, rig_cfg, obj_cfg)  # plans (slow) last, once all else is checked
    runner = TrialRunner(ref, rig_true, obj_true, camera, real_markers, trial, faults)
    learner = WholeArmLearner(learner_cfg, ref, rig_true.tau_limit)
    return WholeArmExperiment(str(cfg.get("experiment_name")), ref, learner, runner, trial, rig_true.tau_limit)

