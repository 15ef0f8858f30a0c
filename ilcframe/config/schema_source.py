"""The areas' config schemas as a Hydra config source that imports an area when one of its schemas is asked for.

A YAML file names a schema in its defaults list (``- /schema/wholearm@_here_: rig``); composing it asks the
sources on Hydra's search path for the config ``schema/wholearm/rig``. :class:`SchemaSource`, put on every search
path by :class:`SchemaSearchPath`, answers for the group ``schema/``: on the first question about an area it calls
the ``register(store)`` that the area offers through the ``ilcframe.schemas`` entry-point group, which stores the
area's dataclasses as structured configs (``OmegaConf.structured``) in :data:`SCHEMAS`, a store with the
interface of Hydra's ConfigStore. So ``python -m ilcframe experiment=finger`` imports the finger's schemas and no
other area's. (They are not put into Hydra's global ConfigStore too: a config served by two sources under the
same path makes Hydra apply its deprecated automatic schema matching.)
"""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import Any

from hydra.core.config_search_path import ConfigSearchPath
from hydra.core.object_type import ObjectType
from hydra.plugins.config_source import ConfigLoadError, ConfigResult, ConfigSource
from hydra.plugins.search_path_plugin import SearchPathPlugin

SCHEMA_ENTRY_POINT_GROUP = "ilcframe.schemas"
GROUP = "schema"
_registered_areas: set[str] = set()


class SchemaStore:
    """``store(group, name, node)`` as Hydra's ConfigStore has it; nodes by path ``schema/<area>/<name>``."""

    def __init__(self) -> None:
        self.nodes: dict[str, Any] = {}

    def store(self, group: str, name: str, node: Any) -> None:
        self.nodes[f"{group}/{name}"] = node

    def names(self, group: str) -> list[str]:
        prefix = group.strip("/") + "/"
        return sorted(p[len(prefix):] for p in self.nodes if p.startswith(prefix) and "/" not in p[len(prefix):])


#: every registered schema node, by path
SCHEMAS = SchemaStore()


def schema_areas() -> list[str]:
    """The areas offering schemas (``core`` is the package's own: the campaign section)."""
    return sorted({"core"} | {ep.name for ep in entry_points(group=SCHEMA_ENTRY_POINT_GROUP)})


def register_area(area: str) -> None:
    """Put area ``area``'s schemas into :data:`SCHEMAS` as ``schema/<area>/<name>`` (once per process)."""
    if area in _registered_areas:
        return
    _registered_areas.add(area)
    store = SCHEMAS
    if area == "core":
        from ilcframe.config.campaign import CampaignConfig
        from ilcframe.config.schema_store import store_schemas

        store_schemas(store, "core", {"campaign": CampaignConfig})
        return
    for ep in entry_points(group=SCHEMA_ENTRY_POINT_GROUP, name=area):
        ep.load()(store)


def register_all() -> None:
    """Every area's schemas (for tools that inspect them all, e.g. the schema tests)."""
    for area in schema_areas():
        register_area(area)


class SchemaSource(ConfigSource):
    """Serves ``schema/<area>/<name>`` from :data:`SCHEMAS`, registering the area on the first question."""

    @staticmethod
    def scheme() -> str:
        return "ilcframe-schema"

    def _prepare(self, config_path: str) -> str:
        path = config_path.strip("/").removesuffix(".yaml")
        parts = path.split("/")
        if len(parts) >= 2 and parts[0] == GROUP and parts[1] in schema_areas():
            register_area(parts[1])
        return path

    def load_config(self, config_path: str) -> ConfigResult:
        path = self._prepare(config_path)
        if path not in SCHEMAS.nodes:
            raise ConfigLoadError(f"no schema {path!r}")
        return ConfigResult(config=SCHEMAS.nodes[path], path=f"{self.scheme()}://{self.path}",
                            provider=self.provider, header={"package": None})

    def available(self) -> bool:
        return True

    def is_group(self, config_path: str) -> bool:
        path = self._prepare(config_path)
        if path == GROUP:
            return True
        parts = path.split("/")
        return len(parts) == 2 and parts[0] == GROUP and parts[1] in schema_areas()

    def is_config(self, config_path: str) -> bool:
        return self._prepare(config_path) in SCHEMAS.nodes

    def list(self, config_path: str, results_filter: ObjectType | None) -> list[str]:
        path = self._prepare(config_path)
        if path == GROUP:
            return schema_areas() if results_filter in (None, ObjectType.GROUP) else []
        found: list[str] = []
        for name in SCHEMAS.names(path):
            self._list_add_result(files=found, file_path=f"{path}/{name}", file_name=f"{name}.yaml",
                                  results_filter=results_filter)
        return sorted(set(found))


class SchemaSearchPath(SearchPathPlugin):
    """Puts :class:`SchemaSource` on every composition's search path (after the package's and the user's dirs)."""

    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        search_path.append(provider="ilcframe-schemas", path=f"{SchemaSource.scheme()}://ilcframe")
