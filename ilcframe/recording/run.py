"""Loading a campaign's run directory (DESIGN.md "A run on disk") for notebooks, reports and checks.

    <run_dir>/run.json        experiment, seed, config hash, status            -> Run.info
              ledger.jsonl    one JSON line per finished trial                 -> Run.metrics, Run.ledger
              summary.json    per-trial table written at the end (optional)    -> Run.summary
              .hydra/         Hydra's config.yaml and overrides.yaml           -> Run.config, Run.overrides
              logs/trial_00000k.mcap                                            -> Run.trial(k), Run.signal()

``Run.metrics`` comes from the ledger alone (no MCAP decoding). A crash while appending can leave the
ledger's last line truncated: it is ignored with a warning (logged and kept in ``Run.problems``); any other
bad line is a RunDirError. Trial logs are read lazily; a bad one raises CorruptTrialError naming the file and
leaves the other trials loadable.

``load_run(path, strict=False)`` (what ``python -m ilcframe report=`` uses) loads a damaged run as far as it can:
a damaged ledger line (not JSON, wrong JSON types, a metric that is no number), an unreadable
``.hydra/config.yaml`` or ``summary.json`` of the wrong JSON type become entries of ``Run.problems`` and
``Run.unreadable`` (ledger line or trial -> what is wrong) instead of errors, and the rest is shown.
:meth:`Run.check_logs` says which trials' logs are missing, changed or corrupt.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ilcframe.errors import CorruptTrialError, IlcError, RunDirError
from ilcframe.recording.reader import read_signal, read_trial
from ilcframe.rundir import HYDRA_CONFIG, HYDRA_OVERRIDES, LEDGER, LOGS_DIR, RUN_JSON, SUMMARY_JSON, read_ledger
from ilcframe.signals import TrialRecord

log = logging.getLogger(__name__)

#: the columns of :attr:`Run.metrics` that are not metrics
FIXED_COLUMNS = ("status", "wall_s", "fault")


class TrialNotFoundError(IlcError, KeyError):
    """The run has no (logged) trial with this number."""

    def __str__(self) -> str:  # KeyError would show the message quoted
        return str(self.args[0])


@dataclass(eq=False)  # holds DataFrames, which do not compare to a bool
class Run:
    """One loaded run directory. Construct with :func:`load_run`.

    metrics:   DataFrame indexed by k: status, one column per metric, wall_s, fault (ledger only).
    ledger:    k -> the ledger entry (dict) of that trial.
    info:      run.json.   summary: summary.json, or None while the run has none.
    config:    .hydra/config.yaml as a dict, or None.   overrides: .hydra/overrides.yaml lines.
    problems:  warnings met while loading (e.g. a truncated last ledger line).
    unreadable: with ``strict=False``, "line N" or "trial k" -> why that ledger line or trial could not be read.
    """

    path: Path
    info: dict[str, Any]
    ledger: dict[int, dict[str, Any]]
    metrics: pd.DataFrame
    summary: dict[str, Any] | None = None
    config: dict[str, Any] | None = None
    overrides: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    verify_digests: bool = True
    unreadable: dict[str, str] = field(default_factory=dict)

    @property
    def ks(self) -> list[int]:
        """Trial numbers in the ledger, ascending."""
        return sorted(self.ledger)

    def trials_ok(self) -> list[int]:
        """Trial numbers whose status is "ok", ascending."""
        return [k for k in self.ks if self.ledger[k].get("status") == "ok"]

    def log_path(self, k: int) -> Path:
        """Where trial k's MCAP log is (from its ledger entry)."""
        entry = self._entry(k)
        rel = entry.get("log")
        if not rel:
            raise TrialNotFoundError(f"trial {k} of {self.path} ({entry.get('status')}) has no log file")
        return self.path / rel

    def trial(self, k: int) -> TrialRecord:
        """Trial k read from its log; its SHA-256 is checked against the ledger's when ``verify_digests``.

        Raises TrialNotFoundError (k not in the ledger) or CorruptTrialError (file missing, changed, corrupt).
        """
        path = self.log_path(k)
        data = self._read_log(path)
        expected = self.ledger[k].get("log_sha256")
        if self.verify_digests and expected:
            actual = hashlib.sha256(data).hexdigest()
            if actual != expected:
                raise CorruptTrialError(
                    f"trial log {path}: SHA-256 {actual} differs from the ledger's {expected}; "
                    "the file changed after it was recorded (re-run the trial, or restore the file)"
                )
        stream = io.BytesIO(data)
        stream.name = str(path)  # named in error messages
        return read_trial(stream, expect_k=k)

    def signal(
        self, name: str, ks: list[int] | None = None, *, skip_corrupt: bool = False
    ) -> dict[int, np.ndarray]:
        """Signal ``name`` of each trial in ``ks`` (default: :meth:`trials_ok`), k -> array (N, ...).

        Decodes only that signal's chunks of each log (their CRCs are checked; the whole-file digest is
        checked by :meth:`trial`). A corrupt log raises CorruptTrialError, or with ``skip_corrupt`` is
        left out with a warning (also added to ``problems``).
        """
        out: dict[int, np.ndarray] = {}
        for k in self.trials_ok() if ks is None else ks:
            path = self.log_path(k)
            try:
                if not path.is_file():
                    raise CorruptTrialError(f"trial log {path} is listed in the ledger but does not exist")
                out[k] = read_signal(path, name)
            except CorruptTrialError as exc:
                if not skip_corrupt:
                    raise
                self._warn(f"trial {k} skipped: {exc}")
        return out

    def check_logs(self) -> dict[int, str]:
        """k -> what is wrong with trial k's log (missing, changed since the ledger recorded it, corrupt), for every
        trial of the ledger that has a log; a trial not listed here reads back whole."""
        bad: dict[int, str] = {}
        for k in self.ks:
            if not self.ledger[k].get("log"):
                continue
            try:
                self.trial(k)
            except (CorruptTrialError, TrialNotFoundError) as exc:
                bad[k] = str(exc).splitlines()[0]
        return bad

    def _entry(self, k: int) -> dict[str, Any]:
        if k not in self.ledger:
            have = f"{self.ks[0]}..{self.ks[-1]}" if self.ledger else "none"
            raise TrialNotFoundError(f"run {self.path} has no trial {k} in its ledger (trials: {have})")
        return self.ledger[k]

    def _read_log(self, path: Path) -> bytes:
        try:
            return path.read_bytes()
        except FileNotFoundError:
            raise CorruptTrialError(f"trial log {path} is listed in the ledger but does not exist") from None

    def _warn(self, message: str) -> None:
        log.warning("%s", message)
        self.problems.append(message)


def load_run(run_dir: str | Path, *, verify_digests: bool = True, strict: bool = True) -> Run:
    """Load the run directory ``run_dir`` (no trial log is read until asked for).

    Raises RunDirError if the directory, its run.json or its ledger.jsonl is missing or unreadable; with
    ``strict`` (the default) also for a damaged ledger line or Hydra config, which ``strict=False`` reports in
    ``Run.problems`` / ``Run.unreadable`` instead, loading the rest.
    """
    path = Path(run_dir)
    if not path.is_dir():
        raise RunDirError(f"run directory {path} does not exist (or is not a directory)")
    if not (path / RUN_JSON).is_file():
        raise RunDirError(
            f"{path} is not a run directory: it has no {RUN_JSON} (the trial manager writes run.json and "
            f"{LEDGER} there; for a sweep directory use load_sweep)"
        )
    info = _read_json(path / RUN_JSON, required=True)
    if not isinstance(info, dict):
        raise RunDirError(f"{path / RUN_JSON} holds a {type(info).__name__}, expected a JSON object")
    if not (path / LEDGER).is_file():
        logs = sorted((path / LOGS_DIR).glob("trial_*.mcap"))
        if logs:
            raise RunDirError(f"{path / LEDGER} is missing although {len(logs)} trial log(s) exist "
                              f"({logs[0].name} ...): the record of the committed trials is lost; restore it from a "
                              "backup")
        raise RunDirError(
            f"run {path} has no {LEDGER}: no trial has finished (status {info.get('status')!r})"
        )
    read = read_ledger(path / LEDGER, tolerant=not strict)
    problems, unreadable = list(read.problems), dict(read.unreadable)
    ledger: dict[int, dict[str, Any]] = {}
    for entry in read.entries:
        if entry["k"] in ledger:
            problems.append(f"{path / LEDGER}: trial {entry['k']} appears again; the later entry is used")
        ledger[entry["k"]] = entry
    for problem in problems:
        log.warning("%s", problem)
    summary = _read_json(path / SUMMARY_JSON, required=False, problems=problems)
    if summary is not None and not isinstance(summary, dict):
        problems.append(f"{path / SUMMARY_JSON} holds a JSON {type(summary).__name__}, expected an object; ignored")
        log.warning("%s", problems[-1])
    try:
        config = _read_config(path / HYDRA_CONFIG, problems)
        overrides = read_overrides(path / HYDRA_OVERRIDES)
    except RunDirError as exc:
        if strict:
            raise
        problems.append(str(exc))
        config, overrides = None, []
    run = Run(
        path=path,
        info=info,
        ledger=ledger,
        metrics=metrics_frame(ledger, path / LEDGER),
        summary=summary if isinstance(summary, dict) else None,
        config=config,
        overrides=overrides,
        problems=problems,
        verify_digests=verify_digests,
        unreadable=unreadable,
    )
    return run


def metrics_frame(ledger: dict[int, dict[str, Any]], where: Path | str = "ledger") -> pd.DataFrame:
    """The per-trial table: index k, columns status, each metric (first-seen order), wall_s, fault."""
    names: dict[str, None] = {}
    for entry in ledger.values():
        names.update(dict.fromkeys(entry.get("metrics") or {}))
    clash = sorted(set(names) & set(FIXED_COLUMNS))
    if clash:
        raise RunDirError(f"{where}: metric name(s) {clash} clash with the columns {list(FIXED_COLUMNS)}")
    ks = sorted(ledger)
    cols: dict[str, list[Any]] = {"status": [ledger[k].get("status") for k in ks]}
    for name in names:
        cols[name] = [_as_float((ledger[k].get("metrics") or {}).get(name)) for k in ks]
    cols["wall_s"] = [_as_float(ledger[k].get("wall_s")) for k in ks]
    cols["fault"] = [ledger[k].get("fault") for k in ks]
    frame = pd.DataFrame(cols, index=pd.Index(ks, name="k", dtype="int64"))
    for name in (*names, "wall_s"):
        frame[name] = frame[name].astype("float64")
    return frame


def _as_float(x: Any) -> float:
    return math.nan if x is None else float(x)


def _read_json(path: Path, *, required: bool, problems: list[str] | None = None) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        if required:
            raise RunDirError(f"{path} is missing") from None
        return None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        if required:
            raise RunDirError(f"{path} is unreadable or not JSON ({exc})") from exc
        # Optional files (summary.json) are derived from the ledger; their loss is not fatal.
        message = f"{path} is unreadable or not JSON ({exc}); ignored"
        log.warning("%s", message)
        if problems is not None:
            problems.append(message)
        return None


def _read_config(path: Path, problems: list[str]) -> dict[str, Any] | None:
    if not path.is_file():
        return None
    try:
        cfg = OmegaConf.load(path)
    except (OSError, OmegaConfBaseException, ValueError, yaml.YAMLError) as exc:
        raise RunDirError(f"{path} is not a readable YAML config ({str(exc).splitlines()[0]})") from exc
    try:
        return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
    except OmegaConfBaseException as exc:
        # e.g. ${hydra:...} interpolations, which only resolve inside a Hydra job
        message = f"{path}: interpolations left unresolved ({exc})"
        log.warning("%s", message)
        problems.append(message)
        return OmegaConf.to_container(cfg, resolve=False)  # type: ignore[return-value]


def read_overrides(path: Path) -> list[str]:
    """The override strings of a ``.hydra/overrides.yaml`` ([] when there is none); RunDirError if damaged."""
    if not path.is_file():
        return []
    try:
        items = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise RunDirError(f"{path} is not a readable YAML list ({exc})") from exc
    if items is None:
        return []
    if not isinstance(items, list) or not all(isinstance(x, str) for x in items):
        raise RunDirError(f"{path} should be a YAML list of override strings like '- learner.kLP=0.2'")
    return items
