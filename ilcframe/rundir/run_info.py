"""What identifies a run: run.json, the saved config ``run_config.yaml``, the config hash and the code it ran.

``run_config.yaml`` is the fully resolved config the run was started with; resume reads it (not Hydra's
``.hydra/config.yaml``, which may hold interpolations such as ``${now:...}``). ``config_hash`` is the sha256 of
that config without the keys that may change on resume (``campaign.n_trials`` and the other stop rules), so it
identifies "the experiment" the memory belongs to.

``run.json`` also records the code the run was made with (:func:`code_identity`): ilcframe's version and a
SHA-256 over its Python source, overall and per module or subpackage, so a resume under changed code can say
which parts changed (:func:`code_differences`; the resume warns, or refuses with ``campaign.strict_code``).

Reading these files never gives a traceback: a missing, truncated or mistyped ``run.json`` or
``run_config.yaml`` is a :class:`~ilcframe.errors.RunDirError` naming the file and what is wrong with it.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import importlib.metadata
import json
import os
import platform
from pathlib import Path
from typing import Any

import yaml
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ilcframe.config.campaign import RESUMABLE_KEYS
from ilcframe.errors import RunDirError
from ilcframe.rundir.atomic import write_bytes_atomic, write_json_atomic
from ilcframe.rundir.layout import RUN_CONFIG, RUN_JSON

NOT_PART_OF_EXPERIMENT = ("resume", "run_folder", *RESUMABLE_KEYS)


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


def identity_changes(saved: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """``key: old -> new`` for every key outside the resumable ones that differs between two resolved configs."""
    old_id, new_id = experiment_identity(saved), experiment_identity(new)
    keys = sorted(k for k in set(old_id) | set(new_id) if old_id.get(k, "<absent>") != new_id.get(k, "<absent>"))
    return [f"{k}: {old_id.get(k, '<absent>')!r} -> {new_id.get(k, '<absent>')!r}" for k in keys]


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
    path = Path(run_dir) / RUN_CONFIG
    try:
        cfg = OmegaConf.load(path)
        container = OmegaConf.to_container(cfg, resolve=True)
    except FileNotFoundError:
        raise RunDirError(f"{path} is missing; the run dir is damaged") from None
    except (OSError, UnicodeDecodeError, ValueError, yaml.YAMLError, OmegaConfBaseException) as e:
        raise RunDirError(f"{path} is damaged: not a readable YAML config ({str(e).splitlines()[0]})") from None
    if not isinstance(container, dict) or not isinstance(container.get("campaign"), dict):
        raise RunDirError(f"{path} is damaged: expected a mapping with a 'campaign' section, got "
                          f"{type(container).__name__}")
    return container


def read_run_json(run_dir: Path) -> dict[str, Any]:
    path = Path(run_dir) / RUN_JSON
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RunDirError(f"{path} is missing; {run_dir} is not a complete run dir") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise RunDirError(f"{path} is damaged: not readable JSON ({e})") from None
    if not isinstance(info, dict):
        raise RunDirError(f"{path} is damaged: holds a JSON {type(info).__name__}, expected an object")
    for key, kind in (("experiment", str), ("config_hash", str), ("status", str)):
        if not isinstance(info.get(key), kind):
            raise RunDirError(f"{path} is damaged: '{key}' should be a {kind.__name__}, got {info.get(key)!r}")
    return info


def peek_run_json(run_dir: Path) -> dict[str, Any]:
    """run.json as read by a report: {} where it does not read as a JSON object (a run being written, damaged);
    :func:`read_run_json` is the strict reader."""
    try:
        info = json.loads((Path(run_dir) / RUN_JSON).read_text())
    except (OSError, ValueError):
        return {}
    return info if isinstance(info, dict) else {}


def write_run_json(run_dir: Path, info: dict[str, Any]) -> None:
    write_json_atomic(run_dir / RUN_JSON, info)


@functools.lru_cache(maxsize=1)
def code_identity() -> dict[str, Any]:
    """ilcframe's version and SHA-256 digests of its Python source: ``source_sha256`` over every ``*.py`` file of
    the package, and ``parts``: one digest per top-level module or subpackage (``runner``, ``wholearm``, ...)."""
    root = Path(__file__).resolve().parents[1]
    parts: dict[str, Any] = {}
    whole = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        data = path.read_bytes()
        for h in (whole, parts.setdefault(rel.split("/", 1)[0].removesuffix(".py"), hashlib.sha256())):
            h.update(rel.encode() + b"\0" + hashlib.sha256(data).digest())
    try:
        version = importlib.metadata.version("ilcframe")
    except importlib.metadata.PackageNotFoundError:
        version = "unknown"
    return {"version": version, "source_sha256": whole.hexdigest(),
            "parts": {name: h.hexdigest() for name, h in sorted(parts.items())}}


def code_differences(recorded: Any, current: dict[str, Any]) -> list[str]:
    """What differs between the code identity in a run.json (``recorded``) and ``current``; empty if the same."""
    if not isinstance(recorded, dict):
        return ["run.json records no code identity (a run made before ilcframe recorded one)"]
    out = []
    if recorded.get("version") != current["version"]:
        out.append(f"ilcframe version {recorded.get('version')!r} -> {current['version']!r}")
    if recorded.get("source_sha256") != current["source_sha256"]:
        old = recorded.get("parts") if isinstance(recorded.get("parts"), dict) else {}
        new = current["parts"]
        changed = sorted(n for n in set(old) | set(new) if old.get(n) != new.get(n))
        out.append("ilcframe source changed" + (f" in: {', '.join(changed)}" if changed else ""))
    return out


def new_run_info(experiment: str, seed: int, chash: str) -> dict[str, Any]:
    return {
        "experiment": experiment,
        "seed": seed,
        "config_hash": chash,
        "status": "running",
        "code": code_identity(),
        "versions": package_versions(),
        "host": platform.node(),
        "pid": os.getpid(),
    }


def record_code(info: dict[str, Any]) -> None:
    """Make ``info`` (run.json) name the current code, keeping the code of earlier stretches in ``code_history``."""
    current = code_identity()
    recorded = info.get("code")
    if isinstance(recorded, dict) and recorded.get("source_sha256") == current["source_sha256"] \
            and recorded.get("version") == current["version"]:
        return
    if recorded is not None:
        history = info.get("code_history") if isinstance(info.get("code_history"), list) else []
        info["code_history"] = [*history, {"version": recorded.get("version") if isinstance(recorded, dict) else None,
                                           "source_sha256": recorded.get("source_sha256")
                                           if isinstance(recorded, dict) else None,
                                           "until_trial": info.get("n_completed")}]
    info["code"] = current
