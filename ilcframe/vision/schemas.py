"""The camera's config schemas, registered as ``schema/vision/<section>`` (see
:mod:`ilcframe.config.schema_store`)."""

from __future__ import annotations

from typing import Any

from ilcframe.config.schema_store import store_schemas


def register(store: Any) -> None:
    from ilcframe.vision.config import CameraConfig, MarkerConfig

    store_schemas(store, "vision", {"camera": CameraConfig, "markers": MarkerConfig})
