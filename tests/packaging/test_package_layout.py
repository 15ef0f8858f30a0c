"""The package's layout as pyproject.toml declares it: every package directory is listed (the list is explicit
because conf/ ships as ilcframe.conf), the configs are found, and every entry point loads."""

from __future__ import annotations

import tomllib
from importlib import import_module
from importlib.metadata import entry_points

from _support import ROOT

from ilcframe.config.store import conf_dir

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_every_package_directory_is_listed():
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"])
    mapped = {path: name for name, path in PYPROJECT["tool"]["setuptools"]["package-dir"].items()}
    found = set()
    for init in (ROOT / "ilcframe").rglob("__init__.py"):
        rel = init.parent.relative_to(ROOT).as_posix()
        found.add(mapped.get(rel, rel.replace("/", ".")))
    outside = {name for name, path in PYPROJECT["tool"]["setuptools"]["package-dir"].items()
               if not path.startswith("ilcframe/")}  # conf/ and analysis/ ship as ilcframe.conf, ilcframe.analysis
    assert found | outside == listed


def test_configs_ship_as_ilcframe_conf_and_are_found():
    assert PYPROJECT["tool"]["setuptools"]["package-dir"]["ilcframe.conf"] == "conf"
    assert conf_dir() == ROOT / "conf"
    assert (conf_dir() / "config.yaml").is_file() and (conf_dir() / "plan.yaml").is_file()


def test_every_declared_entry_point_is_installed_and_loads():
    for group in ("ilcframe.experiments", "ilcframe.benchmarks", "ilcframe.schemas"):
        declared = PYPROJECT["project"]["entry-points"][group]
        installed = {ep.name: ep for ep in entry_points(group=group)}
        for name, target in declared.items():
            assert installed[name].value == target, f"{group}:{name}: reinstall (pip install -e .)"
            module, _, attr = target.partition(":")
            assert callable(getattr(import_module(module), attr)), target
