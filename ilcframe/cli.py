"""Command-line entry points: run a campaign, resume one, report on one.

    python -m ilcframe [overrides...]                 run the default campaign (conf/config.yaml)
    python -m ilcframe -m key=a,b hydra/launcher=joblib   a sweep, one resumable run dir per job
    python -m ilcframe resume=<run_dir> [campaign.n_trials=40 ...]   continue a stopped or killed run
    python -m ilcframe report=<run_dir>               print a run's per-trial metrics
    python -m ilcframe resume=<sweep_dir> [campaign.n_trials=...]   continue a sweep (re-runs its command)
    python -m ilcframe report=<sweep_dir>             print a sweep's table: job, overrides, status, trials, metric

A run prints its run directory as the last line of stdout; a sweep prints its table, then its sweep directory.
Exit codes: 0 done/converged, 1 diverged, 2 bad input (config, run dir, resume mismatch), 3 stopped by a failed
trial under fault_policy=stop, 4 a sweep in which some job failed, diverged, stopped or did not finish.
Errors are printed as one clear message without a traceback (set ILCFRAME_DEBUG=1 for the traceback).
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

from ilcframe.errors import DivergenceError, IlcError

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
    from ilcframe.runner.manager import EXIT_CODES

    return EXIT_CODES.get(result.status, 1)


_TASK_STARTED = False  # set once Hydra has composed a config and called hydra_task


def hydra_task(cfg) -> int:
    global _TASK_STARTED
    _TASK_STARTED = True
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from ilcframe.config.store import check_flag_overrides

    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    try:  # the check composition made before Hydra ran is skipped for sweeps and runs with Hydra's flags
        check_flag_overrides(cfg, list(hc.overrides.task))
    except IlcError as e:
        from ilcframe.rundir import remove_unstarted

        remove_unstarted(run_dir)
        if hc.mode == RunMode.MULTIRUN:
            from ilcframe.runner.sweep.job import failed_outcome

            return failed_outcome(str(e))
        _fail(str(e))
    if hc.mode == RunMode.MULTIRUN:
        return _sweep_job(run_dir, cfg)  # a sweep's job: its own error handling and exit status
    import contextlib

    from ilcframe import rundir

    with contextlib.ExitStack() as held:
        try:
            held.enter_context(rundir.exclusive(run_dir))
        except IlcError as e:  # another process works in this run dir, and nothing of it was touched
            _fail(str(e))
        return _start_and_run(run_dir, cfg)


def _start_and_run(run_dir: Path, cfg) -> int:
    from ilcframe import rundir
    from ilcframe.runner.manager import TrialManager

    try:
        manager = TrialManager.start(run_dir, cfg)
    except IlcError as e:
        rundir.remove_unstarted(run_dir, parent_named=str(cfg.get("run_folder", cfg.get("experiment_name"))))
        _fail(str(e))
    try:
        code = _finish(manager.run())
    except DivergenceError as e:
        print(run_dir.resolve())
        _fail(str(e), 1)
    except IlcError as e:  # an error met during the trials (the run dir keeps every committed trial)
        print(run_dir.resolve())
        _fail(str(e))
    if code:
        sys.exit(code)
    return code


def _sweep_job(run_dir: Path, cfg):
    """One job of a -m sweep: start or continue its run dir; the outcome dict goes back to the sweeper."""
    from ilcframe.runner.sweep.job import failed_outcome, run_job

    if cfg.get("resume"):
        return failed_outcome("resume=<dir> cannot be combined with -m; use python -m ilcframe resume=<sweep_dir> to "
                              "continue a sweep")
    return run_job(run_dir, cfg)


def _is_sweep_dir(path: str) -> bool:
    from ilcframe.rundir import SWEEP_MANIFEST

    return (Path(path) / SWEEP_MANIFEST).is_file() or (Path(path) / "multirun.yaml").is_file()


def resume_sweep(sweep_dir: str, overrides: list[str]) -> int:
    """Re-run the sweep's saved command with the same sweep dir; only resumable keys may be given."""
    from ilcframe.config.campaign import RESUMABLE_KEYS
    from ilcframe.runner.sweep.manifest import saved_argv

    try:
        argv = saved_argv(Path(sweep_dir))
    except IlcError as e:
        _fail(str(e))
    if argv is None:
        _fail(f"resume: {sweep_dir} has no sweep.json (a sweep run before ilcframe wrote manifests); re-run its "
              f"command with hydra.sweep.dir={sweep_dir}")
    keys = [o.split("=", 1)[0] for o in overrides]
    bad = [o for o, k in zip(overrides, keys, strict=True) if "=" not in o or k not in RESUMABLE_KEYS]
    if bad:
        _fail(f"resume of a sweep accepts only {', '.join(RESUMABLE_KEYS)}, got {' '.join(bad)}; start a new sweep "
              "for other changes")
    kept = [a for a in argv if a.split("=", 1)[0] not in (*keys, "hydra.sweep.dir")]
    return main(["-m", *kept, f"hydra.sweep.dir={Path(sweep_dir).resolve()}", *overrides])


def report_sweep(sweep_dir: str) -> int:
    from ilcframe.runner.sweep.load import format_jobs, load_sweep

    try:
        sweep = load_sweep(sweep_dir, verify_digests=False)
    except IlcError as e:
        _fail(str(e))
    print(format_jobs(sweep.jobs))
    return 0


def _register_sweeper() -> None:
    """Hydra finds plugins by scanning the hydra_plugins package's directories, which an editable install of
    ilcframe does not add to; register ilcframe's sweeper by hand so -m works from any install."""
    from hydra.core.plugins import Plugins
    from hydra_plugins.ilcframe_sweepers import IlcframeSweeper

    Plugins.instance().register(IlcframeSweeper)


def _sweep_exit() -> int:
    """After Hydra returns from a -m run: print the sweep's table and sweep dir, exit non-zero if a job did not
    succeed (4) or the sweep was refused (2)."""
    from ilcframe.rundir import SWEEP_MANIFEST
    from ilcframe.runner.sweep import report as sweep_report

    outcome = sweep_report.LAST
    if outcome is None:
        return 0
    if outcome.error:
        _fail(outcome.error, outcome.code)
    print(outcome.table)
    print(outcome.sweep_dir.resolve())
    if outcome.code:
        print(f"error: {len(outcome.bad)} sweep job(s) did not succeed: " + "; ".join(outcome.bad)
              + f" (table above; {outcome.sweep_dir / SWEEP_MANIFEST})", file=sys.stderr)
        sys.exit(outcome.code)
    return 0


def resume(run_dir: str, overrides: list[str]) -> int:
    from ilcframe import rundir
    from ilcframe.errors import RunDirError
    from ilcframe.runner.manager import TrialManager
    from ilcframe.runner.resume import resume_config

    logging.basicConfig(level=logging.INFO, format="[%(asctime)s][%(name)s][%(levelname)s] %(message)s")
    try:
        if not Path(run_dir).is_dir():
            raise RunDirError(f"resume: {run_dir} is not a directory")
        with rundir.exclusive(run_dir):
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


USAGE = """\
usage:
  python -m ilcframe [experiment=NAME] [KEY=VALUE ...]          run a campaign (default experiment: {default})
  python -m ilcframe resume=DIR [campaign.n_trials=N ...]       continue a run dir or a sweep dir
  python -m ilcframe report=DIR                                 a run's per-trial metrics; a sweep's job table
  python -m ilcframe -m KEY=A,B [hydra/launcher=joblib]         a sweep: one resumable run dir per job
  python -m ilcframe experiment=NAME --cfg job                  print the composed config, every default included
  python -m ilcframe --hydra-help                               Hydra's own flags

  Add hydra.searchpath=[file:///abs/my_conf] (or pkg://my_lab.conf) to use configs of your own.
{resumable}
  Exit status: 0 done or converged, 1 diverged, 2 bad input, 3 stopped, 4 a sweep job did not succeed.
  Other commands: python -m ilcframe.plan, .bench, .vision, .notebook, .plant serve (each has --help).

config groups (GROUP=OPTION) on the search path{where}:
{groups}"""


def print_help(argv: list[str]) -> int:
    """``--help``: the commands, and every config group's options on the search path (the user's included)."""
    import textwrap

    from ilcframe.config.campaign import RESUMABLE_KEYS
    from ilcframe.config.store import check_searchpath, group_options, user_searchpath

    searchpath = user_searchpath(argv) or []
    try:
        check_searchpath(searchpath)
        groups = group_options(searchpath)
    except IlcError as e:
        _fail(str(e))
    lines = [textwrap.fill(", ".join(options) or "(none)", 116, initial_indent=f"  {group}: ",
                           subsequent_indent="      ") for group, options in groups.items()]
    resumable = textwrap.fill(", ".join(RESUMABLE_KEYS) + ".", 116, initial_indent="  On resume only these keys "
                              "may change: ", subsequent_indent="    ")
    print(USAGE.format(default="wholearm_asym_hexagon", resumable=resumable,
                       where=f" ({', '.join(searchpath)} and ilcframe's)" if searchpath else "",
                       groups="\n".join(lines)))
    return 0


def _check_dir_free(argv: list[str]) -> None:
    """A run dir (or sweep dir) named on the command line that another process works in is refused before Hydra
    writes its .hydra/ there."""
    from ilcframe.rundir import check_free

    key = "hydra.sweep.dir=" if {"-m", "--multirun"} & set(argv) else "hydra.run.dir="
    for arg in argv:
        if arg.startswith(key):
            check_free(arg.split("=", 1)[1])


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--help" in argv or "-h" in argv:
        return print_help(argv)
    special = {a.split("=", 1)[0]: a.split("=", 1)[1] for a in argv if a.startswith(("resume=", "report="))}
    rest = [a for a in argv if not a.startswith(("resume=", "report="))]
    if "resume" in special and special["resume"] not in ("", "null"):
        if _is_sweep_dir(special["resume"]):
            return resume_sweep(special["resume"], rest)
        return resume(special["resume"], rest)
    if "report" in special:
        if _is_sweep_dir(special["report"]):
            return report_sweep(special["report"])
        return report(special["report"])

    import hydra

    from ilcframe.config.store import check_before_hydra

    try:
        config_path = check_before_hydra("config", argv)
        _check_dir_free(argv)
    except IlcError as e:
        _fail(str(e))
    _register_sweeper()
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
    return _sweep_exit()
