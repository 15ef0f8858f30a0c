"""The hand campaign's config schemas, registered as ``schema/hand/<section>`` (see
:mod:`ilcframe.config.schema_store`)."""

from __future__ import annotations

from typing import Any

from ilcframe.config.schema_store import store_schemas


def register(store: Any) -> None:
    from ilcframe.hand.campaign import HandLearnerSection
    from ilcframe.hand.config import ControllerConfig, HandConfig

    store_schemas(store, "hand", {"hand": HandConfig, "controller": ControllerConfig, "learner": HandLearnerSection})
