"""The names of a run directory's files, and of a sweep directory's manifest (the tree: :mod:`ilcframe.rundir`)."""

from __future__ import annotations

from pathlib import Path

RUN_JSON = "run.json"
RUN_CONFIG = "run_config.yaml"
LEDGER = "ledger.jsonl"
SUMMARY_JSON = "summary.json"
CONVERGENCE_PNG = "convergence.png"
MEMORY_DIR = "memory"
LOGS_DIR = "logs"
UNCOMMITTED_DIR = "uncommitted"
HYDRA_DIR = ".hydra"
HYDRA_CONFIG = f"{HYDRA_DIR}/config.yaml"
HYDRA_OVERRIDES = f"{HYDRA_DIR}/overrides.yaml"
SWEEP_MANIFEST = "sweep.json"
LOCK = ".lock"  # held by the one process working in the dir (:mod:`ilcframe.rundir.lock`)
PARTIAL_SUFFIX = ".partial"  # a file still being written (see :mod:`ilcframe.rundir.atomic`)


def step_name(k: int) -> str:
    """The six-digit name of trial ``k``'s memory step (``000017``)."""
    return f"{k:06d}"


def log_name(k: int) -> str:
    """Trial ``k``'s log, relative to the run dir (``logs/trial_000017.mcap``)."""
    return f"{LOGS_DIR}/trial_{step_name(k)}.mcap"


def log_trial(path: Path) -> int | None:
    """The trial number of a log file name (``trial_000017.mcap`` -> 17), None for any other name."""
    stem = path.name.removesuffix(".mcap")
    if path.name == stem or not stem.startswith("trial_") or not stem[6:].isdigit():
        return None
    return int(stem[6:])


def is_run_dir(path: Path) -> bool:
    """Whether ``path`` holds a run (its run.json)."""
    return (Path(path) / RUN_JSON).is_file()
