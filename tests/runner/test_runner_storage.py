"""Seeding, the memory store and the ledger: the pieces that make a campaign resumable."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ilcframe.errors import RunDirError
from ilcframe.rundir import MemoryStore, append_entry, read_ledger, repair_ledger, set_aside
from ilcframe.runner.seeding import trial_rng


def test_trial_rng_is_the_kth_spawned_child_and_depends_only_on_seed_and_k():
    # SeedSequence(seed).spawn(k + 1)[k] has spawn_key (k,): the documented equivalence
    child = np.random.SeedSequence(7).spawn(4)[3]
    ref = np.random.Generator(np.random.PCG64(child)).random(5)
    assert np.array_equal(trial_rng(7, 3).random(5), ref)
    assert not np.array_equal(trial_rng(7, 3).random(5), trial_rng(7, 4).random(5))
    assert not np.array_equal(trial_rng(7, 3).random(5), trial_rng(8, 3).random(5))
    with pytest.raises(ValueError):
        trial_rng(0, 0)


def test_memory_round_trip_is_bit_exact_and_tamper_is_detected(tmp_path):
    store = MemoryStore(tmp_path)
    rng = np.random.default_rng(1)
    mem = {"tau": rng.normal(size=(601, 2)), "J1": np.array([np.pi, -0.0, 1e-300])}
    store.save(3, mem)
    store.set_last(3)
    back = store.load(3)
    assert store.last() == 3
    assert back.keys() == mem.keys()
    for k in mem:
        assert back[k].tobytes() == mem[k].tobytes()
    npz = tmp_path / "memory" / "000003" / "memory.npz"
    blob = bytearray(npz.read_bytes())
    blob[-40] ^= 0xFF
    npz.write_bytes(bytes(blob))
    with pytest.raises(RunDirError, match="sha256"):
        store.load(3)


def test_uncommitted_lists_newer_steps_and_temporaries_and_set_aside_moves_them(tmp_path):
    store = MemoryStore(tmp_path)
    for k in range(4):
        store.save(k, {"u": np.full(3, float(k))})
    (tmp_path / "memory" / ".tmp-000004-123").mkdir()
    assert [p.name for p in store.uncommitted(2)] == [".tmp-000004-123", "000003"]
    dest = set_aside(tmp_path, store.uncommitted(2), "a test")
    names = sorted(p.name for p in (tmp_path / "memory").iterdir())
    assert names == ["000000", "000001", "000002"]
    assert dest.parent == tmp_path / "uncommitted"
    assert sorted(p.name for p in (dest / "memory").iterdir()) == [".tmp-000004-123", "000003"]
    np.testing.assert_array_equal(MemoryStore(dest).load(3)["u"], np.full(3, 3.0))  # moved whole, still loadable


def test_torn_ledger_line_is_ignored_and_repaired(tmp_path):
    path = tmp_path / "ledger.jsonl"
    for k in (1, 2):
        append_entry(path, {"k": k, "status": "ok", "metrics": {"e": 0.5 / k}})
    with open(path, "a") as f:
        f.write('{"k": 3, "status": "o')  # a crash in the middle of the append
    state = read_ledger(path)
    assert [e["k"] for e in state.entries] == [1, 2] and state.torn
    repair_ledger(path, state)
    append_entry(path, {"k": 3, "status": "ok", "metrics": {"e": 0.1}})
    lines = path.read_text().splitlines()
    assert [json.loads(line)["k"] for line in lines] == [1, 2, 3]
