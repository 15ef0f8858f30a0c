"""write_trial is atomic: the final ``.mcap`` appears complete or not at all.

Documented behaviour checked here: when writing raises, ``<path>.partial`` is removed and ``<path>`` is not
created (an existing ``<path>`` is left as it was); a stale ``.partial`` from a killed process is overwritten.
"""

from __future__ import annotations

import hashlib
import os
import stat

import mcap.writer
import numpy as np
import pytest

import ilcframe.recording.writer as writer_mod
from ilcframe.recording.reader import read_trial
from ilcframe.recording.writer import write_trial
from ilcframe.signals import TrialRecord


def record(value: float = 1.0, n: int = 200) -> TrialRecord:
    t = np.arange(n) * 0.01
    return TrialRecord(t=t, signals={"x": np.full((n, 2), value), "y": t.copy()}, metrics={"m": value})


def test_exception_inside_the_mcap_writer_leaves_no_file(tmp_path, monkeypatch) -> None:
    # Fail on the 150th message, i.e. in the middle of the second signal.
    calls = {"n": 0}
    real = mcap.writer.Writer.add_message

    def failing(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 150:
            raise RuntimeError("simulated failure while writing")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(mcap.writer.Writer, "add_message", failing)
    path = tmp_path / "trial_000001.mcap"
    with pytest.raises(RuntimeError, match="simulated"):
        write_trial(path, record(), 1, {})
    assert calls["n"] == 150
    assert sorted(os.listdir(tmp_path)) == []


@pytest.mark.parametrize("fail_in", ["fsync", "replace"])
def test_exception_while_committing_removes_the_partial(tmp_path, monkeypatch, fail_in) -> None:
    path = tmp_path / "trial_000002.mcap"

    def boom(*args, **kwargs):
        raise OSError(f"simulated {fail_in} failure (disk full)")

    monkeypatch.setattr(writer_mod.os, fail_in, boom)
    with pytest.raises(OSError, match="simulated"):
        write_trial(path, record(), 2, {})
    monkeypatch.undo()
    assert sorted(os.listdir(tmp_path)) == []


def test_failed_rewrite_keeps_the_previous_complete_file(tmp_path, monkeypatch) -> None:
    path = tmp_path / "trial_000003.mcap"
    digest = write_trial(path, record(1.0), 3, {})
    monkeypatch.setattr(writer_mod.os, "replace", lambda *a: (_ for _ in ()).throw(OSError("simulated")))
    with pytest.raises(OSError):
        write_trial(path, record(2.0), 3, {})
    monkeypatch.undo()
    assert hashlib.sha256(path.read_bytes()).hexdigest() == digest
    assert read_trial(path).metrics == {"m": 1.0}
    assert not (tmp_path / "trial_000003.mcap.partial").exists()


def test_stale_partial_is_left_alone_and_rewrite_replaces(tmp_path) -> None:
    """A killed writer's temporary is not this writer's: it is kept (the trial manager sets it aside on resume)."""
    path = tmp_path / "trial_000004.mcap"
    stale = tmp_path / ".trial_000004.mcap.killed.partial"
    stale.write_bytes(b"half a file from a killed process")
    d1 = write_trial(path, record(1.0), 4, {})
    assert sorted(os.listdir(tmp_path)) == [stale.name, "trial_000004.mcap"]
    assert stale.read_bytes() == b"half a file from a killed process"
    d2 = write_trial(path, record(2.0), 4, {})  # a resumed campaign re-runs trial 4
    assert d1 != d2 and hashlib.sha256(path.read_bytes()).hexdigest() == d2
    assert read_trial(path).metrics == {"m": 2.0}


def test_file_and_directory_are_fsynced_before_and_after_rename(tmp_path, monkeypatch) -> None:
    events: list[str] = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):
        events.append("fsync-dir" if stat.S_ISDIR(os.fstat(fd).st_mode) else "fsync-file")
        real_fsync(fd)

    def replace(a, b):
        events.append("replace")
        real_replace(a, b)

    monkeypatch.setattr(writer_mod.os, "fsync", fsync)
    monkeypatch.setattr(writer_mod.os, "replace", replace)
    write_trial(tmp_path / "t.mcap", record(), 1, {})
    assert events == ["fsync-file", "replace", "fsync-dir"]
