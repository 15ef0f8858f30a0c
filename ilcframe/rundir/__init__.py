"""The run directory: its layout, and the one place that reads and writes it.

A campaign's run dir (Hydra's run dir, ``trials/<experiment>/<YYYY-MM-DD_HH-MM-SS>/``; a sweep adds one per job)::

    <run_dir>/
      .hydra/                   Hydra's config.yaml, overrides.yaml (what the user typed)
      run.json                  experiment, seed, config hash, code identity, status     run_info.py
      run_config.yaml           the resolved config the run was started with               run_info.py
      ledger.jsonl              one JSON line per committed trial (the commit record)     ledger.py
      memory/
        000000/                 the learner's initial memory: memory.npz + meta.json      memory.py
        000017/                 the memory after trial 17
        last                    "000017": the newest committed step
      logs/
        trial_000017.mcap       trial 17's signals and frames (ilcframe.recording)
      summary.json              per-trial metrics, rebuilt from the ledger (ilcframe.runner.outputs)
      convergence.png           the metrics per trial
      uncommitted/<time>/       what a resume set aside: moved, never deleted             uncommitted.py
      .lock                     held by the one process working here                       lock.py

    <sweep_dir>/sweep.json      a sweep's manifest (ilcframe.runner.sweep.manifest); <sweep_dir>/<job>/ as above

Every file is written atomically (:mod:`~ilcframe.rundir.atomic`); the ledger line of trial k is appended, fsynced,
only after trial k's log and memory are on disk, so a crash costs at most the trial in flight. Every other module
reads and writes a run through this package (import-linter keeps it below ``recording`` and ``runner``).

Modules: ``layout`` (the names), ``atomic`` (the one atomic write), ``ledger`` (the one ledger reader and writer,
strict for resume, tolerant for reports), ``memory`` (the memory store), ``run_info`` (run.json, run_config.yaml,
the config hash, the code identity), ``uncommitted`` (setting aside what did not commit), ``lock`` (one process
at a time in a dir), ``crashpoints`` (the named points where the tests kill a campaign).

The framework never deletes a file that holds recorded data (a log, a memory step, a ledger line): what a resume
does not use is moved into ``uncommitted/``, and a file it rewrites (a torn ledger) is kept there first.
"""

from ilcframe.rundir.atomic import append_line_durable, fsync_dir, write_bytes_atomic, write_json_atomic
from ilcframe.rundir.crashpoints import crash_point, set_trial
from ilcframe.rundir.layout import (
    CONVERGENCE_PNG,
    HYDRA_CONFIG,
    HYDRA_DIR,
    HYDRA_OVERRIDES,
    LEDGER,
    LOCK,
    LOGS_DIR,
    MEMORY_DIR,
    PARTIAL_SUFFIX,
    RUN_CONFIG,
    RUN_JSON,
    SUMMARY_JSON,
    SWEEP_MANIFEST,
    UNCOMMITTED_DIR,
    is_run_dir,
    log_name,
    log_trial,
    step_name,
)
from ilcframe.rundir.ledger import Ledger, append_entry, read_ledger, repair_ledger
from ilcframe.rundir.lock import check_free, exclusive
from ilcframe.rundir.memory import MemoryStore
from ilcframe.rundir.run_info import (
    code_differences,
    code_identity,
    config_hash,
    experiment_identity,
    flatten,
    identity_changes,
    load_config,
    new_run_info,
    peek_run_json,
    read_run_json,
    record_code,
    resolved_container,
    save_config,
    write_run_json,
)
from ilcframe.rundir.uncommitted import keep_copy, remove_unstarted, set_aside

__all__ = [
    "CONVERGENCE_PNG",
    "HYDRA_CONFIG",
    "HYDRA_DIR",
    "HYDRA_OVERRIDES",
    "LEDGER",
    "LOCK",
    "LOGS_DIR",
    "MEMORY_DIR",
    "PARTIAL_SUFFIX",
    "RUN_CONFIG",
    "RUN_JSON",
    "SUMMARY_JSON",
    "SWEEP_MANIFEST",
    "UNCOMMITTED_DIR",
    "Ledger",
    "MemoryStore",
    "append_entry",
    "append_line_durable",
    "check_free",
    "code_differences",
    "code_identity",
    "config_hash",
    "crash_point",
    "exclusive",
    "experiment_identity",
    "flatten",
    "fsync_dir",
    "identity_changes",
    "is_run_dir",
    "keep_copy",
    "load_config",
    "log_name",
    "log_trial",
    "new_run_info",
    "peek_run_json",
    "read_ledger",
    "read_run_json",
    "record_code",
    "remove_unstarted",
    "repair_ledger",
    "resolved_container",
    "save_config",
    "set_aside",
    "set_trial",
    "step_name",
    "write_bytes_atomic",
    "write_json_atomic",
    "write_run_json",
]
