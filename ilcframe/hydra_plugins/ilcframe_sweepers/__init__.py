"""ilcframe's Hydra sweeper, where Hydra looks for plugins (the ``hydra_plugins`` namespace package).

A thin shell: Hydra imports every module here at start-up, so the work (and optuna) is imported only when the
sweeper is built. ``hydra.sweeper.study: null`` gives the resumable grid (``ilcframe.runner.sweep.grid``); a
``study`` section gives a resumable Optuna tuning study (``ilcframe.runner.sweep.study``). One sweeper for both,
so an experiment file can turn a sweep into a study by setting values alone (no defaults-list override, which the
top-level config's sweeper choice would win over).
"""

from __future__ import annotations

from typing import Any

from hydra.plugins.sweeper import Sweeper


class IlcframeSweeper(Sweeper):
    def __init__(self, max_batch_size: int | None = None, params: Any = None, study: Any = None) -> None:
        if study is None:
            from ilcframe.runner.sweep.grid import ResumableSweeper

            self.impl: Any = ResumableSweeper(max_batch_size=max_batch_size, params=params)
        else:
            import logging

            logging.getLogger("alembic").setLevel(logging.WARNING)  # optuna's import of it logs a line per plugin
            from ilcframe.runner.sweep.study import StudySweeper

            self.impl = StudySweeper(params=params, **study)

    def setup(self, *, hydra_context, task_function, config) -> None:
        self.impl.setup(hydra_context=hydra_context, task_function=task_function, config=config)

    def sweep(self, arguments: list[str]) -> Any:
        return self.impl.sweep(arguments)
