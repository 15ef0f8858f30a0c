"""The grid sweeper of ``-m`` runs (``hydra/sweeper=ilcframe``, the default): Hydra's basic sweeper, made resumable.

Same grid as Hydra's basic sweeper (``key=a,b`` products, ``hydra.sweeper.params``, ``max_batch_size``) with the
same job numbers, but before launching it looks at each job's run dir (:mod:`ilcframe.runner.sweep.launch`):
finished jobs are skipped, killed or extended ones launched again (they continue from their ledger), jobs of
another experiment refuse the whole sweep. It writes ``sweep.json`` (:mod:`ilcframe.runner.sweep.manifest`)
before launching and after every batch, and ``sweep.png`` at the end; the outcome goes to the CLI through
:data:`ilcframe.runner.sweep.report.LAST`. Works with any launcher (basic, joblib, submitit).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import OmegaConf

from ilcframe.errors import IlcError
from ilcframe.runner.sweep import launch, report
from ilcframe.runner.sweep.fingerprint import fingerprint
from ilcframe.runner.sweep.load import read_manifest
from ilcframe.runner.sweep.manifest import write_manifest

log = logging.getLogger(__name__)


def sweep_argv(config) -> list[str]:
    """The command line that makes this sweep again: hydra's overrides, then the task's."""
    return [*config.hydra.overrides.hydra, *config.hydra.overrides.task]


class ResumableSweeper(BasicSweeper):
    def sweep(self, arguments: list[str]) -> Any:
        assert self.config is not None and self.launcher is not None and self.hydra_context is not None
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        return report.driving(sweep_dir, lambda: self._sweep(sweep_dir, arguments), when_refused=[])

    def _sweep(self, sweep_dir: Path, arguments: list[str]) -> Any:
        argv = sweep_argv(self.config)
        parser = OverridesParser.create(config_loader=self.hydra_context.config_loader)
        overrides = parser.parse_overrides([*self._parse_config(), *arguments])
        batches = self.split_arguments(overrides, self.max_batch_size)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(self.config, sweep_dir / "multirun.yaml")
        jobs: list = []
        todo: list = []
        fp = fingerprint(self.hydra_context)
        try:
            previous = read_manifest(sweep_dir)
            unchanged = previous is not None and previous.get("fingerprint") == fp
            first = 0
            for batch in batches:  # plan everything first: a refused resume launches nothing
                b_jobs, b_todo = launch.plan(self.hydra_context, self.config, batch, first, unchanged)
                jobs += b_jobs
                todo.append(b_todo)
                first += len(batch)
        except IlcError as e:
            report.refused(sweep_dir, str(e))
            return []
        skipped = len(jobs) - sum(map(len, todo))
        log.info("sweep %s: %d jobs, %d to launch, %d finished (skipped)", sweep_dir, len(jobs),
                 len(jobs) - skipped, skipped)
        write_manifest(sweep_dir, "grid", argv, jobs, fingerprint=fp)
        returns = []
        for b_todo in todo:
            if b_todo:
                returns.append(launch.launch(self.launcher, b_todo))
                write_manifest(sweep_dir, "grid", argv, jobs, fingerprint=fp)
        # nothing ran: the figure on disk is current
        report.finish(sweep_dir, plot=bool(returns) or not (sweep_dir / "sweep.png").is_file())
        return returns
