"""Run-directory files other than memory and ledger: run.json, the saved config, summary.json, convergence.png.

``run_config.yaml`` is the fully resolved config the run was started with; resume reads it (not Hydra's
``.hydra/config.yaml``, which may hold interpolations such as ``${now:...}``). ``config_hash`` is the sha256 of
that config without the keys that may change on resume (``campaign.n_trials`` and the other stop rules), so it
identifies "the experiment" the memory belongs to.
"""

from __future__ import annotations

import copy
import hashlib
import importlib.metadata
import json
import os
import platform
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from ilcframe.config.campaign import RESUMABLE_KEYS
from ilcframe.runner.atomic import write_bytes_atomic, write_json_atomic

RUN_JSON = "run.json"
RUN_CONFIG = "run_config.yaml"
NOT_PART_OF_EXPERIMENT = ("resume", *RESUMABLE_KEYS)


def resolved_container(cfg: DictConfig) -> dict[str, Any]:
    c = OmegaConf.to_container(cfg, resolve=True)
    c.pop("hydra", None)
    return c


def flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def experiment_identity(container: dict[str, Any]) -> dict[str, Any]:
    """The flattened config without the keys a resume may change."""
    flat = flatten(copy.deepcopy(container))
    return {k: v for k, v in flat.items() if k not in NOT_PART_OF_EXPERIMENT}


def config_hash(container: dict[str, Any]) -> str:
    ident = experiment_identity(container)
    return hashlib.sha256(json.dumps(ident, sort_keys=True, default=str).encode()).hexdigest()


def package_versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in ("ilcframe", "numpy", "scipy", "pymunk", "cvxpy", "opencv-python-headless", "mcap", "hydra-core"):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            pass
    return out


def save_config(run_dir: Path, container: dict[str, Any]) -> None:
    write_bytes_atomic(run_dir / RUN_CONFIG, OmegaConf.to_yaml(OmegaConf.create(container)).encode())


def load_config(run_dir: Path) -> dict[str, Any]:
    return OmegaConf.to_container(OmegaConf.load(run_dir / RUN_CONFIG), resolve=True)


def read_run_json(run_dir: Path) -> dict[str, Any]:
    return json.loads((run_dir / RUN_JSON).read_text())


def write_run_json(run_dir: Path, info: dict[str, Any]) -> None:
    write_json_atomic(run_dir / RUN_JSON, info)


def new_run_info(experiment: str, seed: int, chash: str) -> dict[str, Any]:
    return {
        "experiment": experiment,
        "seed": seed,
        "config_hash": chash,
        "status": "running",
        "versions": package_versions(),
        "host": platform.node(),
        "pid": os.getpid(),
    }
