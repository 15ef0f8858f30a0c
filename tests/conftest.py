"""pytest configuration: headless matplotlib for every test; fixtures shared across the test folders."""

import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(scope="session")
def plugin_env(tmp_path_factory):
    """The environment of a subprocess that has tests/plugin_pkg installed (in a directory of this session's own;
    the test venv is left as it is)."""
    from _support import install_plugin

    return install_plugin(tmp_path_factory.mktemp("plugin_site"))
