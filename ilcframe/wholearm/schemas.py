"""The whole-arm area's config schemas, registered as ``schema/wholearm/<section>`` (see
:mod:`ilcframe.config.schema_store`)."""

from __future__ import annotations

from typing import Any

from ilcframe.config.schema_store import store_schemas


def register(store: Any) -> None:
    from ilcframe.wholearm.campaign.config import (
        ControllerConfig,
        FaultConfig,
        MismatchConfig,
        TrialConfig,
        WholeArmLearnerConfig,
    )
    from ilcframe.wholearm.campaign.experiment import ReferenceSourceConfig
    from ilcframe.wholearm.mechanics.layout import ObjectConfig, RigConfig
    from ilcframe.wholearm.planning.config import PlannerConfig, TaskConfig

    store_schemas(store, "wholearm", {
        "rig": RigConfig, "object": ObjectConfig, "task": TaskConfig, "planner": PlannerConfig,
        "learner": WholeArmLearnerConfig, "controller": ControllerConfig, "mismatch": MismatchConfig,
        "trial": TrialConfig, "faults": FaultConfig, "reference": ReferenceSourceConfig,
    })
