"""Setting aside what a trial that did not commit left behind: moved into ``uncommitted/<time>/``, never deleted.

A resume finds, beyond the ledger's last line, the memory step and log of the trial that was in flight (or their
temporaries). They are not part of the run any more: the trial is rerun. They are moved, keeping their paths
relative to the run dir, into ``uncommitted/<YYYY-MM-DD_HH-MM-SS[-N]>/``, so a log recorded on a real rig is never
lost, and one log line names where they went.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import time
from collections.abc import Iterable
from pathlib import Path

from ilcframe.rundir.atomic import fsync_dir
from ilcframe.rundir.layout import HYDRA_DIR, LOCK, RUN_JSON, UNCOMMITTED_DIR

log = logging.getLogger(__name__)


def set_aside(run_dir: str | os.PathLike, paths: Iterable[Path], why: str) -> Path | None:
    """Move ``paths`` (inside ``run_dir``) into a new ``uncommitted/<time>/`` dir; return it (None if none)."""
    run_dir = Path(run_dir)
    paths = [Path(p) for p in paths if Path(p).exists()]
    if not paths:
        return None
    dest = _new_dir(run_dir / UNCOMMITTED_DIR)
    for p in paths:
        target = dest / p.relative_to(run_dir)
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(p, target)
        fsync_dir(p.parent)
    fsync_dir(dest)
    log.info("set aside %s in %s (%s)", ", ".join(str(p.relative_to(run_dir)) for p in paths),
             dest.relative_to(run_dir), why)
    return dest


def keep_copy(run_dir: str | os.PathLike, path: Path, why: str) -> Path:
    """Keep ``path`` as it is now in a new ``uncommitted/<time>/`` dir, before the caller replaces it (a hard link:
    the same bytes, no copy; a copy where links are not possible). Returns the kept file."""
    run_dir = Path(run_dir)
    target = _new_dir(run_dir / UNCOMMITTED_DIR) / path.relative_to(run_dir)
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(path, target)
    except OSError:
        shutil.copy2(path, target)
    fsync_dir(target.parent)
    log.info("kept %s as %s (%s)", path.relative_to(run_dir), target.relative_to(run_dir), why)
    return target


def _new_dir(root: Path) -> Path:
    root.mkdir(exist_ok=True)
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
    for n in range(1000):
        d = root / (stamp if n == 0 else f"{stamp}-{n}")
        try:
            d.mkdir()
        except FileExistsError:
            continue
        return d
    raise FileExistsError(f"{root}: no free name for {stamp}")


def remove_unstarted(run_dir: str | os.PathLike, parent_named: str | None = None) -> None:
    """Remove a run dir that Hydra created but no run was started in (a config refused before anything was
    written): it holds nothing but ``.hydra/``, Hydra's ``*.log`` and the lock. A dir holding anything else is left
    alone. Then its parent too if that is named ``parent_named`` (``trials/<experiment>/``) and left empty."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir() or (run_dir / RUN_JSON).exists():
        return
    if all(p.name in (HYDRA_DIR, LOCK) or p.name.endswith(".log") for p in run_dir.iterdir()):
        shutil.rmtree(run_dir, ignore_errors=True)
        if parent_named is not None and run_dir.parent.name == parent_named:
            with contextlib.suppress(OSError):  # not empty: other runs live there
                run_dir.parent.rmdir()
