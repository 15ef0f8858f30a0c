"""Resume checks: reload a run's saved config, apply the overrides given with ``resume=``, refuse harmful ones.

Overrides that keep the memory meaningful (``campaign.n_trials``, ``campaign.tol``, the other stop rules; see
``ilcframe.config.campaign.RESUMABLE_KEYS``) are accepted. Any other change — a different plant, learner, gain,
seed — would continue learning from a memory built for another experiment, so it is refused with a message that
names every changed key.

Code: run.json records the code the run was made with (``rundir.code_identity``). Resuming under other code (another
version, or changed source) logs a warning naming what differs (and the run records the new code, keeping the old
in ``code_history``); with ``campaign.strict_code=true`` it is refused instead, since a changed plant or learner
could make the stored memory mean something else.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ilcframe import rundir
from ilcframe.config.campaign import RESUMABLE_KEYS
from ilcframe.errors import ResumeMismatchError, RunDirError

log = logging.getLogger(__name__)


def plain_overrides(overrides: list[str]) -> list[str]:
    out = []
    for o in overrides:
        if o.startswith(("+", "~")) or "=" not in o:
            raise ResumeMismatchError(
                f"resume accepts plain key=value overrides only, got {o!r} (allowed keys: {', '.join(RESUMABLE_KEYS)})"
            )
        out.append(o)
    return out


def resume_config(run_dir: str | Path, overrides: list[str]) -> dict[str, Any]:
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RunDirError(f"resume: {run_dir} is not a directory")
    if not (run_dir / rundir.RUN_JSON).exists() and (run_dir / rundir.RUN_CONFIG).exists():
        raise RunDirError(f"resume: {run_dir} holds a run whose start was interrupted (no {rundir.RUN_JSON}): run the "
                          f"command that started it again with hydra.run.dir={run_dir}; it starts the run anew and "
                          "sets the leftovers aside")
    if not (run_dir / rundir.RUN_JSON).exists() or not (run_dir / rundir.RUN_CONFIG).exists():
        raise RunDirError(f"resume: {run_dir} is not an ilcframe run (no {rundir.RUN_JSON} / {rundir.RUN_CONFIG})")
    saved = rundir.load_config(run_dir)
    info = rundir.read_run_json(run_dir)
    if rundir.config_hash(saved) != info.get("config_hash"):
        raise RunDirError(
            f"resume: {run_dir / rundir.RUN_CONFIG} no longer matches the config hash in run.json; it was edited "
            "by hand. Restore it, or start a new run."
        )
    try:
        merged = OmegaConf.merge(OmegaConf.create(saved), OmegaConf.from_dotlist(plain_overrides(overrides)))
        new = OmegaConf.to_container(merged, resolve=True)
    except OmegaConfBaseException as e:
        raise ResumeMismatchError(f"resume: cannot apply the overrides {overrides}: {str(e).splitlines()[0]}") from None
    changed = rundir.identity_changes(saved, new)
    if changed:
        lines = [f"  {change}" for change in changed]
        raise ResumeMismatchError(
            "resume refused: these overrides would change the experiment the stored memory was learned on:\n"
            + "\n".join(lines)
            + f"\nOn resume only these keys may change: {', '.join(RESUMABLE_KEYS)}. Start a new run for the rest."
        )
    check_code(run_dir, info, new)
    return new


def check_code(run_dir: Path, info: dict[str, Any], container: dict[str, Any]) -> None:
    """Warn (or, with ``campaign.strict_code``, refuse) when the code differs from the code that made the run."""
    diffs = rundir.code_differences(info.get("code"), rundir.code_identity())
    if not diffs:
        return
    what = "; ".join(diffs)
    if (container.get("campaign") or {}).get("strict_code") is True:
        raise ResumeMismatchError(
            f"resume refused (campaign.strict_code=true): {run_dir} was made with other code: {what}. "
            "Resume with the code the run was made with, or with campaign.strict_code=false to continue anyway."
        )
    log.warning("resuming %s under other code than it was made with: %s (campaign.strict_code=true refuses this)",
                run_dir, what)
