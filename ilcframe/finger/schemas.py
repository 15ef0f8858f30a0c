"""The finger campaign's config schemas, registered as ``schema/finger/<section>`` (see
:mod:`ilcframe.config.schema_store`)."""

from __future__ import annotations

from typing import Any

from ilcframe.config.schema_store import store_schemas


def register(store: Any) -> None:
    from ilcframe.finger.campaign import FingerLearnerSection, FingerModelConfig, FingerTaskConfig, PDGains
    from ilcframe.finger.rig import FingerRigConfig

    store_schemas(store, "finger", {"plant": FingerRigConfig, "task": FingerTaskConfig, "controller": PDGains,
                                    "learner": FingerLearnerSection, "model": FingerModelConfig})
