"""The tendon-finger campaigns' config schemas, registered as ``schema/tendon/<section>`` (see
:mod:`ilcframe.config.schema_store`)."""

from __future__ import annotations

from typing import Any

from ilcframe.config.schema_store import store_schemas


def register(store: Any) -> None:
    from ilcframe.tendon.campaign import TapSim
    from ilcframe.tendon.common import TapTask
    from ilcframe.tendon.controllers import FbsdeTapConfig, IlqgTapConfig, MppiTapConfig
    from ilcframe.tendon.ilc import IlcConfig, PlantMismatch
    from ilcframe.tendon.params import FingerParams

    store_schemas(store, "tendon", {
        "tendon_finger": FingerParams, "task": TapTask, "sim": TapSim, "ilc": IlcConfig, "plant": PlantMismatch,
        "ilqg": IlqgTapConfig, "mppi": MppiTapConfig, "fbsde": FbsdeTapConfig,
    })
