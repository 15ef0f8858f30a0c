"""Where the configs live and how every command composes them.

- :func:`conf_dir` is the one place that finds the package's own configs: the repository's top-level ``conf/``
  (a checkout or an editable install) or ``ilcframe/conf/`` inside an installed wheel; ``$ILCFRAME_CONF`` names
  another directory.
- A user's config directories join through Hydra's search path, ``hydra.searchpath=[file:///abs/dir]``, on the
  command line of any of the four commands (``python -m ilcframe``, ``.plan``, ``.vision``, ``.bench``); files there
  add to (or shadow) the package's groups: ``object/``, ``rig/``, ``task/``, ``camera/``, ``markers/``,
  ``experiment/``, ...
- :func:`compose_config` composes a primary config (``config``, ``plan``) as Hydra does;
  :func:`compose_group` composes one group option (a task's ``object: my_pentagon``) through the same search
  path, so a name resolves the same way wherever it is written.
- :func:`register_schemas` makes every area's config schemas (dataclasses) available to Hydra, so that
  composition itself checks types; it is called before any composition and imports an area's schemas only
  when a config names one of them.
"""

from __future__ import annotations

import difflib
import os
import re
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from ilcframe.errors import ConfigError

_registered = False
_searchpath: list[str] = []  # the user's search path of the last composition made here (outside @hydra.main)


def conf_dir() -> Path:
    """The directory of the package's own configs (the one holding ``config.yaml``)."""
    env = os.environ.get("ILCFRAME_CONF")
    if env:
        path = Path(env).expanduser().resolve()
        if not (path / "config.yaml").is_file():
            raise ConfigError("ILCFRAME_CONF", f"{path} holds no config.yaml", "a directory like ilcframe's conf/")
        return path
    package = Path(__file__).resolve().parents[1]
    for path in (package / "conf", package.parent / "conf"):
        if (path / "config.yaml").is_file():
            return path
    raise ConfigError("conf", f"ilcframe's configs are missing (looked in {package / 'conf'})", "reinstall ilcframe")


def register_schemas() -> None:
    """Make the areas' config schemas available to every composition in this process: a Hydra config source
    that registers an area's schemas when one of them is first asked for (:mod:`ilcframe.config.schema_source`)."""
    global _registered
    if _registered:
        return
    from hydra.core.plugins import Plugins

    from ilcframe.config.schema_source import SchemaSearchPath, SchemaSource

    Plugins.instance().register(SchemaSource)
    Plugins.instance().register(SchemaSearchPath)
    _registered = True


#: what ``run_folder`` (the folder of ``trials/`` a run is filed in, ``trials/<run_folder>/<date>/``) may be
RUN_FOLDER = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*")


def check_run_folder(folder: object) -> None:
    """ConfigError unless ``folder`` names one folder (no path separator, not empty, a string)."""
    if not isinstance(folder, str) or not RUN_FOLDER.fullmatch(folder):
        raise ConfigError(
            "run_folder", f"must name a folder under trials/, got {folder!r}", "letters, digits, '_', '-' and '.'"
        )


def check_before_hydra(config_name: str, argv: list[str]) -> str:
    """What a ``@hydra.main`` command does first: register the schemas and compose ``config_name`` with ``argv``,
    so a bad override, a wrong type or an unknown name is one IlcError naming the key (Hydra's own report would be
    a paragraph). Sweeps and Hydra's flags (``-m``, ``--cfg``, ...) go to Hydra unchecked here (each job is checked
    when it starts). Returns the config path for ``hydra.main``."""
    config_path = str(conf_dir())
    register_schemas()
    check_searchpath(user_searchpath(argv) or [])
    if not any(a.startswith("-") for a in argv):
        cfg = compose_config(config_name, argv)
        if "run_folder" in cfg:  # Hydra makes trials/<run_folder>/ before anything else could refuse it
            check_run_folder(cfg.run_folder)
    return config_path


def _repository(searchpath: Sequence[str]):
    """Hydra's view of the package's configs with ``searchpath`` appended (what a composition searches)."""
    from hydra._internal.config_repository import ConfigRepository
    from hydra._internal.utils import create_config_search_path

    csp = create_config_search_path(str(conf_dir()))
    for entry in searchpath:
        csp.append("user", entry)
    return ConfigRepository(csp)


def check_searchpath(searchpath: Sequence[str]) -> None:
    """Every entry of a user's search path must be a config directory Hydra can read: ConfigError otherwise (Hydra
    itself only warns that it is "not available" and then fails on the first name it cannot find)."""
    if not searchpath:
        return
    sources = {src.path: src for src in _repository(searchpath).get_sources()}
    for entry in searchpath:
        scheme, _, where = entry.partition("://")
        if scheme not in ("file", "pkg") or not where:
            raise ConfigError("hydra.searchpath", f"{entry!r} is not a search path entry",
                              "file:///absolute/dir or pkg://package.module")
        src = sources.get(where)
        if src is not None and src.available():
            continue
        if scheme == "file":
            raise ConfigError("hydra.searchpath", f"{entry}: no such directory", "an absolute path, file:///abs/dir")
        raise ConfigError(
            "hydra.searchpath", f"{entry}: package {where!r} cannot be imported. A plugin's config package must be "
            "installed and ship an __init__.py beside its YAML files, declared as package data (pyproject.toml: "
            f"[tool.setuptools.package-data] \"{where}\" = [\"**/*.yaml\"]); README: 'Use ilcframe in your own "
            "project'")


def group_options(searchpath: Sequence[str] = ()) -> dict[str, list[str]]:
    """Config group -> the names of its options, over the package's configs and ``searchpath`` (a user's configs
    and a plugin's included). Hydra's own groups and the schemas are left out."""
    from hydra.core.object_type import ObjectType

    repo = _repository(searchpath)
    return {group: sorted(repo.get_group_options(group, ObjectType.CONFIG))
            for group in sorted(repo.get_group_options("", ObjectType.GROUP)) if group not in ("hydra", "schema")}


def searchpath_override(searchpath: Sequence[str]) -> str:
    return "hydra.searchpath=[" + ",".join(searchpath) + "]"


def set_user_searchpath(searchpath: Sequence[str]) -> None:
    """Use ``searchpath`` (e.g. ``["file:///abs/my_lab_conf"]``) for the compositions made here from now on."""
    global _searchpath
    _searchpath = list(searchpath)


def take_searchpath_args(argv: Sequence[str]) -> list[str]:
    """``argv`` without its ``hydra.searchpath=[...]`` arguments, which become the user search path: the spelling
    of Hydra's command line for the commands that parse their own arguments (``.vision``, ``.bench``)."""
    rest = []
    for arg in argv:
        path = user_searchpath([arg])
        if path is None:
            rest.append(arg)
        else:
            set_user_searchpath(path)
    return rest


def user_searchpath(overrides: Sequence[str]) -> list[str] | None:
    for o in overrides:
        if o.startswith("hydra.searchpath="):
            return [s.strip() for s in o.split("=", 1)[1].strip("[]").split(",") if s.strip()]
    return None


def current_searchpath() -> list[str]:
    """The user's search path of the running composition: Hydra's inside ``@hydra.main``, else the last one
    :func:`compose_config` was given."""
    from hydra.core.hydra_config import HydraConfig

    if HydraConfig.initialized():
        return list(HydraConfig.get().searchpath)
    return list(_searchpath)


@contextmanager
def _hydra() -> Iterator[None]:
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    register_schemas()
    if GlobalHydra.instance().is_initialized():
        yield
        return
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        yield


def compose_config(config_name: str | None = "config", overrides: Sequence[str] = (),
                   return_hydra_config: bool = False) -> DictConfig:
    """Compose ``config_name`` from the package's configs and the user's search path (in ``overrides``)."""
    from hydra import compose
    from hydra.errors import HydraException

    global _searchpath
    overrides = list(overrides)
    user = user_searchpath(overrides)
    if user is not None:
        check_searchpath(user)
        _searchpath = user
    elif _searchpath:
        overrides.append(searchpath_override(_searchpath))
    try:
        with _hydra():
            cfg = compose(config_name=config_name, overrides=overrides, return_hydra_config=return_hydra_config)
    except (HydraException, ValueError, TypeError) as e:  # Hydra raises the last two on a group set to a non-name
        raise composition_error(e) from None
    check_flag_overrides(cfg, overrides)
    return cfg


def check_flag_overrides(cfg: DictConfig, overrides: Sequence[str]) -> None:
    """An override of a bool key must say ``true`` or ``false`` (or ``null`` where the key is optional): OmegaConf
    itself turns ``-1``, ``2`` or ``'yes'`` into True, so a flag given a number would pass unnoticed. ConfigError
    naming the key otherwise."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException
    from omegaconf.nodes import BooleanNode

    try:
        parsed = OverridesParser.create().parse_overrides(list(overrides))
    except HydraException:  # composition accepted them; nothing here to add
        return
    for o in parsed:
        if o.is_delete() or o.is_sweep_override():
            continue
        parent, _, leaf = o.key_or_group.rpartition(".")
        try:
            node = OmegaConf.select(cfg, parent, default=None) if parent else cfg
        except OmegaConfBaseException:  # a parent that does not resolve: composition reported what it could
            continue
        child = node._get_node(leaf) if isinstance(node, DictConfig) and leaf in node else None
        value = o.value()
        if isinstance(child, BooleanNode) and not (value is None or isinstance(value, bool)
                                                   or (isinstance(value, str) and value.startswith("${"))):
            raise ConfigError(o.key_or_group, f"must be true or false, got {o.get_value_element_as_str()}")


def composition_error(e: Exception) -> ConfigError:
    """One ConfigError naming the key from Hydra's composition error (a bad override, a wrong type, an unknown
    key or config name): OmegaConf's cause carries the full key."""
    from hydra.errors import MissingConfigException
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException

    if isinstance(e, MissingConfigException):
        first = str(e).splitlines()[0]
        where = first.split("Could not find ", 1)[-1].strip("'") if "Could not find" in first else "overrides"
        group, _, name = where.rpartition("/")
        options = ", ".join(map(str, e.options)) if e.options else None
        problem = f"no config named {name!r}{_did_you_mean(name, e.options or [])}" if group else first
        return ConfigError(group or "overrides", problem, options)
    cause: BaseException | None = e
    while cause is not None and not (isinstance(cause, OmegaConfBaseException) and getattr(cause, "full_key", None)):
        cause = cause.__cause__ or cause.__context__
    if cause is not None:
        msg = (getattr(cause, "msg", None) or str(cause)).splitlines()[0]
        parent = getattr(cause, "parent_node", None)
        if isinstance(cause, (ConfigAttributeError, ConfigKeyError)) and isinstance(parent, DictConfig):  # a typo?
            msg += _did_you_mean(str(cause.key), [str(k) for k in parent.keys()])
        return ConfigError(str(cause.full_key), msg)
    lines = [ln for ln in str(e).splitlines() if ln.strip()]
    return ConfigError("overrides", " ".join(lines[:2]) if lines else type(e).__name__)


def _did_you_mean(word: str, choices: Sequence[Any]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``choices`` to a mistyped ``word`` (case-blind), else ''."""
    by_lower = {str(c).lower(): str(c) for c in choices}
    close = [by_lower[c] for c in difflib.get_close_matches(word.lower(), list(by_lower), n=2)]
    return f" (did you mean {' or '.join(map(repr, close))}?)" if close else ""


def compose_group(group: str, name: str, searchpath: Sequence[str] | None = None) -> dict[str, Any]:
    """The config of option ``name`` of ``group`` (e.g. ``object``, ``my_pentagon``), composed through the
    package's configs and the search path (default: :func:`current_searchpath`)."""
    from hydra import compose
    from hydra.errors import HydraException, MissingConfigException

    if not isinstance(name, str) or not name:
        raise ConfigError(group, f"must name a config of group {group!r}, got {name!r}")
    sp = list(current_searchpath() if searchpath is None else searchpath)
    overrides = [f"+{group}={name}"] + ([searchpath_override(sp)] if sp else [])
    try:
        with _hydra():
            cfg = compose(config_name=None, overrides=overrides)
    except MissingConfigException as e:
        options = ", ".join(e.options or []) if getattr(e, "options", None) else "none found"
        raise ConfigError(group, f"no config named {name!r} in group {group!r}{_did_you_mean(name, e.options or [])}",
                          options) from None
    except HydraException as e:
        raise ConfigError(f"{group}/{name}", str(e).splitlines()[0]) from None
    node = cfg.get(group)
    if not isinstance(node, DictConfig):
        raise ConfigError(f"{group}/{name}", "is not a mapping of keys")
    return OmegaConf.to_container(node, resolve=True)  # type: ignore[return-value]
