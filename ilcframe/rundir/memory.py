"""The persistent feedforward memory of a campaign.

Layout under ``<run_dir>/memory/``::

    000000/            the learner's initial memory (before trial 1)
    000017/            the memory after trial 17: memory.npz (the arrays) + meta.json (k, keys, sha256 of the npz)
    last               text file holding the newest complete step ("000017")

A step directory is written as ``.tmp-000017-<pid>/``, every file fsynced, then renamed into place, so a step
directory that exists is complete. ``last`` is replaced atomically after the ledger line of that trial is written;
the ledger is the commit record (see :mod:`ilcframe.runner.manager`), ``last`` a convenience for people and tools.
Steps newer than the last committed trial, and temporaries a kill left, are listed by :meth:`MemoryStore.uncommitted`
for a resume to set aside (:mod:`ilcframe.rundir.uncommitted`); the store itself never deletes a step.

Loading checks everything it can against ``meta.json`` (the npz's SHA-256, its keys, each array's shape and dtype)
and turns every failure (a missing or truncated file, flipped bytes, a meta.json of the wrong JSON types) into a
:class:`~ilcframe.errors.RunDirError` naming the step directory and what is wrong.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ilcframe.errors import RunDirError
from ilcframe.experiment import Memory
from ilcframe.rundir.atomic import fsync_dir, write_bytes_atomic
from ilcframe.rundir.layout import MEMORY_DIR, step_name


class MemoryStore:
    def __init__(self, run_dir: str | os.PathLike):
        self.root = Path(run_dir) / MEMORY_DIR

    def path(self, k: int) -> Path:
        return self.root / step_name(k)

    def save(self, k: int, memory: Memory) -> Path:
        """Write the memory after trial ``k`` atomically; returns its directory."""
        self.root.mkdir(parents=True, exist_ok=True)
        final = self.path(k)
        tmp = self.root / f".tmp-{step_name(k)}-{os.getpid()}"
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir()
        arrays = {name: np.asarray(v) for name, v in memory.items()}
        with open(tmp / "memory.npz", "wb") as f:
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        digest = hashlib.sha256((tmp / "memory.npz").read_bytes()).hexdigest()
        meta = {"k": k, "keys": sorted(arrays), "sha256": digest,
                "shapes": {n: list(a.shape) for n, a in arrays.items()},
                "dtypes": {n: a.dtype.str for n, a in arrays.items()}}
        write_bytes_atomic(tmp / "meta.json", (json.dumps(meta, indent=2) + "\n").encode())
        fsync_dir(tmp)
        if final.exists():  # a step the resume did not set aside (a store used outside the trial manager): kept
            from ilcframe.rundir.uncommitted import set_aside

            set_aside(self.root.parent, [final], f"replaced by a new memory step {step_name(k)}")
        os.replace(tmp, final)
        fsync_dir(self.root)
        return final

    def load(self, k: int) -> Memory:
        d = self.path(k)
        try:
            meta = json.loads((d / "meta.json").read_text())
            blob = (d / "memory.npz").read_bytes()
        except (OSError, ValueError) as e:
            raise RunDirError(f"memory step {d} is missing or unreadable ({e}); the run dir is damaged") from None
        if not isinstance(meta, dict) or not isinstance(meta.get("sha256"), str):
            raise RunDirError(f"memory step {d}: meta.json is damaged (expected an object with a 'sha256' string)")
        if hashlib.sha256(blob).hexdigest() != meta["sha256"]:
            raise RunDirError(f"memory step {d}: memory.npz does not match its recorded sha256; refusing to use it")
        try:
            with np.load(d / "memory.npz", allow_pickle=False) as z:
                memory = {name: z[name].copy() for name in z.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as e:
            raise RunDirError(f"memory step {d}: memory.npz is not a readable array archive ({e})") from None
        _check_meta(d, meta, memory)
        return memory

    def set_last(self, k: int) -> None:
        write_bytes_atomic(self.root / "last", (step_name(k) + "\n").encode())

    def last(self) -> int | None:
        try:
            return int((self.root / "last").read_text().strip())
        except (OSError, ValueError):
            return None

    def uncommitted(self, k: int) -> list[Path]:
        """Step directories newer than trial ``k`` and the temporaries of a killed save: what a resume sets aside."""
        if not self.root.exists():
            return []
        return sorted(p for p in self.root.iterdir()
                      if p.name.startswith(".tmp-") or (p.is_dir() and p.name.isdigit() and int(p.name) > k))


def _check_meta(d: Path, meta: dict[str, Any], memory: Memory) -> None:
    """The arrays must be the ones meta.json lists, with its shapes and (when recorded) dtypes."""
    keys, shapes, dtypes = meta.get("keys"), meta.get("shapes"), meta.get("dtypes", {})
    if not isinstance(keys, list) or not isinstance(shapes, dict) or not isinstance(dtypes, dict):
        raise RunDirError(f"memory step {d}: meta.json is damaged ('keys' a list, 'shapes' and 'dtypes' objects)")
    if sorted(memory) != sorted(keys):
        raise RunDirError(f"memory step {d}: memory.npz holds {sorted(memory)}, meta.json lists {sorted(keys)}")
    for name, a in memory.items():
        if shapes.get(name) != list(a.shape):
            raise RunDirError(f"memory step {d}: array {name!r} has shape {list(a.shape)}, meta.json says "
                              f"{shapes.get(name)}")
        if name in dtypes and dtypes[name] != a.dtype.str:
            raise RunDirError(f"memory step {d}: array {name!r} has dtype {a.dtype.str}, meta.json says "
                              f"{dtypes[name]}")
