"""ilcframe's Hydra sweepers, where Hydra looks for plugins (the ``hydra_plugins`` namespace package).

Thin shells: Hydra imports every module here at start-up, so the work (and optuna) is imported only when a sweeper
is built. The sweepers themselves are ``ilcframe.runner.sweep_grid`` and ``ilcframe.runner.sweep_study``.
"""

from __future__ import annotations

from typing import Any

from hydra.plugins.sweeper import Sweeper


class _Shell(Sweeper):
    _impl_path: str

    def __init__(self, **kwargs: Any) -> None:
        import importlib

        module, name = self._impl_path.rsplit(":", 1)
        self.impl = getattr(importlib.import_module(module), name)(**kwargs)

    def setup(self, *, hydra_context, task_function, config) -> None:
        self.impl.setup(hydra_context=hydra_context, task_function=task_function, config=config)

    def sweep(self, arguments: list[str]) -> Any:
        return self.impl.sweep(arguments)


class ResumableGridSweeper(_Shell):
    """hydra/sweeper=ilcframe: the grid of ``key=a,b`` overrides, resumable (ilcframe.runner.sweep_grid)."""

    _impl_path = "ilcframe.runner.sweep_grid:ResumableSweeper"


class ResumableStudySweeper(_Shell):
    """hydra/sweeper=study: an Optuna study stored in SQLite, resumable (ilcframe.runner.sweep_study)."""

    _impl_path = "ilcframe.runner.sweep_study:StudySweeper"
