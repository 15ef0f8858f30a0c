"""Registering config schemas (frozen dataclasses) as structured configs for composition.

A schema ``Schema`` registered as ``schema/<area>/<name>`` can be named in a YAML file's defaults list, e.g.
``- /schema/finger@plant: plant`` in an experiment file or ``- /schema/wholearm@_here_: rig`` in a group file; the
file's values then merge over the schema during composition, so Hydra itself refuses an unknown key or a value
of the wrong type (naming the key) before any code runs. The dataclasses keep their defaults: they are the one
home of a default, and a YAML file sets only what differs (tests/config/test_config_schemas.py checks it).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from omegaconf import OmegaConf

from ilcframe.config.sections import writable


def store_schemas(store: Any, area: str, schemas: Mapping[str, type]) -> None:
    """Store each ``name -> dataclass`` of ``schemas`` under group ``schema/<area>`` of ``store`` (anything with
    ConfigStore's ``store(group, name, node)``: :data:`ilcframe.config.schema_source.SCHEMAS` in practice)."""
    for name, schema in schemas.items():
        node = OmegaConf.structured(schema)
        writable(node)  # a frozen dataclass gives read-only nodes; composition must merge values into them
        store.store(group=f"schema/{area}", name=name, node=node)
