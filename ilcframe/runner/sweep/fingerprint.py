"""A fingerprint of everything a sweep's job configs are composed from, other than the overrides.

sha256 over (a) every config file of Hydra's search path that is a directory on disk (relative path and bytes), and
(b) every node of Hydra's ConfigStore (the schemas' dataclass defaults, the plugins' configs) as YAML. Two sweep
runs with the same fingerprint compose the same config from the same overrides, which lets a re-run skip a finished
job after comparing overrides alone. A search-path entry that is not a plain directory (``pkg://`` of an installed
wheel) is hashed through its files where it can be located, else by name (a changed wheel has a new version).
"""

from __future__ import annotations

import hashlib
import importlib.util
from pathlib import Path

from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf


def _search_dirs(hydra_context) -> list[str]:
    out = []
    for element in hydra_context.config_loader.get_sources():
        path = element.path
        if element.scheme() == "file":
            out.append(path)
        elif element.scheme() == "pkg":
            spec = importlib.util.find_spec(path.replace("/", "."))
            locations = list(spec.submodule_search_locations or []) if spec else []
            out.extend(locations or [f"pkg:{path}"])
        else:
            out.append(f"{element.scheme()}:{path}")
    return out


def _store_nodes(node: dict, prefix: str = ""):
    for name in sorted(node):
        value = node[name]
        if isinstance(value, dict):
            yield from _store_nodes(value, f"{prefix}{name}/")
        else:
            yield f"{prefix}{name}", OmegaConf.to_yaml(value.node) if value.node is not None else ""


def fingerprint(hydra_context) -> str:
    h = hashlib.sha256()
    for d in _search_dirs(hydra_context):
        h.update(d.encode() + b"\0")
        root = Path(d)
        if root.is_dir():
            for f in sorted(root.rglob("*.yaml")):
                h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes() + b"\0")
    for name, text in _store_nodes(ConfigStore.instance().repo):
        h.update(name.encode() + b"\0" + text.encode() + b"\0")
    return h.hexdigest()
