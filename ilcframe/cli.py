"""Command-line entry points: run a campaign, resume one, report on one.

    python -m ilcframe [overrides...]                 run the default campaign (conf/config.yaml)
    python -m ilcframe -m key=a,b hydra/launcher=joblib   a sweep, one resumable run dir per job
    python -m ilcframe resume=<run_dir> [campaign.n_trials=40 ...]   continue a stopped or killed run
    python -m ilcframe report=<run_dir>               print a run's per-trial metrics

A run prints its run directory as the last line of stdout. Exit codes: 0 done/converged, 1 diverged,
2 bad input (config, run dir, resume mismatch), 3 stopped by a failed trial under fault_policy=stop.
Errors are printed as one clear message without a traceback (set ILCFRAME_DEBUG=1 for the traceback).
"""

from __future__ import annotations

import logging
import os
import shutil
import sys
from pathlib import Path

from ilcframe.errors import DivergenceError, IlcError

EXIT = {"done": 0, "converged": 0, "diverged": 1, "stopped": 3}
log = logging.getLogger("ilcframe")


def _fail(msg: str, code: int = 2) -> None:
    print(f"error: {msg}", file=sys.stderr)
    if os.environ.get("ILCFRAME_DEBUG"):
        raise
    sys.exit(code)


def _finish(result) -> int:
    log.info("%s: %s", result.status, result.message)
    print(f"{result.status}: {result.message}", file=sys.stderr)
    print(result.run_dir.resolve())
    return EXIT.get(result.status, 1)


def _remove_if_empty_run(run_dir: Path) -> None:
    """Hydra creates the run dir before validation; remove it if nothing of ours was written there."""
    if not run_dir.is_dir():
        return
    ours = [p for p in run_dir.iterdir() if p.name != ".hydra" and not p.name.endswith(".log")]
    if not ours:
        shutil.rmtree(run_dir, ignore_errors=True)


_TASK_STARTED = False  # set once Hydra has composed a config and called hydra_task


def hydra_task(cfg) -> int:
    global _TASK_STARTED
    _TASK_STARTED = True
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from ilcframe.runner.manager import TrialManager

    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    multirun = hc.mode == RunMode.MULTIRUN
    try:
        if cfg.get("resume"):
            raise IlcError("resume=<run_dir> cannot be combined with a sweep (-m); resume each job's run dir")
        manager = TrialManager.start(run_dir, cfg)
    except IlcError as e:
        _remove_if_empty_run(run_dir)
        if multirun:
            log.error("%s", e)
            return 2
        _fail(str(e))
    try:
        code = _finish(manager.run())
    except DivergenceError as e:
        print(run_dir.resolve())
        if multirun:
            log.error("%s", e)
            return 1
        _fail(str(e), 1)
    except IlcError as e:  # an error met during the trials (the run dir keeps every committed trial)
        print(run_dir.resolve())
        if multirun:
            log.error("%s", e)
            return 2
        _fail(str(e))
    if not multirun and code:
        sys.exit(code)
    return code


def resume(run_dir: str, overrides: list[str]) -> int:
    from ilcframe.runner.manager import TrialManager
    from ilcframe.runner.resume import resume_config

    logging.basicConfig(level=logging.INFO, format="[%(asctime)s][%(name)s][%(levelname)s] %(message)s")
    try:
        container = resume_config(run_dir, overrides)
        manager = TrialManager.open(run_dir, container)
        return _finish(manager.run())
    except DivergenceError as e:
        print(Path(run_dir).resolve())
        _fail(str(e), 1)
    except IlcError as e:
        _fail(str(e))
    return 0


def report(run_dir: str) -> int:
    """Print a run's per-trial metrics; a damaged ledger line or trial log is listed, and the rest still shown."""
    from ilcframe.recording import load_run

    try:
        run = load_run(run_dir, strict=False)
        bad_logs = run.check_logs()
    except IlcError as e:
        _fail(str(e))
    print(f"{run_dir}: experiment {run.info.get('experiment')}, status {run.info.get('status')}")
    print(run.metrics.to_string())
    for where, why in run.unreadable.items():
        print(f"unreadable: {where}: {why}")
    for k, why in bad_logs.items():
        print(f"unreadable: trial {k} log: {why}")
    for problem in run.problems:
        if problem not in run.unreadable.values():
            print(f"warning: {problem}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    special = {a.split("=", 1)[0]: a.split("=", 1)[1] for a in argv if a.startswith(("resume=", "report="))}
    rest = [a for a in argv if not a.startswith(("resume=", "report="))]
    if "resume" in special and special["resume"] not in ("", "null"):
        return resume(special["resume"], rest)
    if "report" in special:
        return report(special["report"])

    import hydra

    from ilcframe.config.store import conf_dir, register_schemas

    try:
        config_path = str(conf_dir())
        register_schemas()
    except IlcError as e:
        _fail(str(e))
    sys.argv = [sys.argv[0], *argv]
    wrapped = hydra.main(config_path=config_path, config_name="config", version_base="1.3")(hydra_task)
    try:
        wrapped()
    except SystemExit as e:
        # Hydra reports a config it cannot compose (unknown experiment or group option, bad override syntax) and
        # exits 1, which here means "diverged": that is bad input, exit 2
        if e.code == 1 and not _TASK_STARTED:
            sys.exit(2)
        raise
    return 0
