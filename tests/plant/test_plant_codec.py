"""The wire format: arrays and blobs round-trip bit for bit without copies on the way out; malformed messages are
named; the trial seed that travels rebuilds the campaign's Generator exactly."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ilcframe.plant.codec import VERSION, ProtocolError, decode, encode, rng_from_seed, seed_json
from ilcframe.runner.seeding import trial_rng


def test_arrays_and_blobs_round_trip_exactly():
    rng = np.random.default_rng(3)
    arrays = {"a": rng.normal(size=(5, 3)), "nan": np.array([np.nan, np.inf, -0.0]), "i": np.arange(4),
              "empty": np.zeros((0, 2)), "mask": np.array([True, False])}
    frames = encode({"type": "result", "id": "x"}, arrays, [({"kind": "camera_frame", "t": 0.5}, b"\xff\xd8jpeg")])
    assert frames[1].obj is arrays["a"] or np.shares_memory(np.frombuffer(frames[1], dtype="<f8"), arrays["a"])
    head, out, blobs = decode([bytes(f) for f in frames])
    assert head["type"] == "result" and head["version"] == VERSION
    for name in ("a", "nan", "i", "empty"):
        assert out[name].dtype == arrays[name].dtype and out[name].shape == arrays[name].shape
        assert out[name].tobytes() == arrays[name].tobytes()
    assert out["mask"].tolist() == [1, 0]
    assert blobs == [({"kind": "camera_frame", "t": 0.5, "nbytes": 6}, b"\xff\xd8jpeg")]


def _frames(**change):
    head = {"protocol": "ilcframe.plant", "version": VERSION, "type": "trial", "arrays":
            [{"name": "x", "dtype": "<f8", "shape": [3]}], "blobs": [], **change}
    return [json.dumps(head).encode(), np.zeros(3).tobytes()]


@pytest.mark.parametrize(("frames", "reason", "words"), [
    (_frames(version=2), "version", "version 2"),
    (_frames(protocol="other"), "bad_request", "not an ilcframe.plant"),
    (_frames()[:1], "bad_request", "0 data frames"),
    (_frames(arrays=[{"name": "x", "dtype": "<f8", "shape": [4]}]), "bad_request", "needs 32 bytes, got 24"),
    (_frames(arrays=[{"name": "x", "dtype": ">f8", "shape": [3]}]), "bad_request", "dtype '>f8'"),
    ([b"{not json", b""], "bad_request", "not JSON"),
    (_frames(arrays=[{"name": "x", "dtype": "<f8", "shape": "3"}]), "bad_request", "shape (a list of integers)"),
    (_frames(arrays=[{"name": "x", "dtype": "<f8", "shape": [1.5, 2]}]), "bad_request", "shape (a list of integers)"),
    (_frames(arrays=["x"]), "bad_request", "needs name, dtype (strings)"),
    ([_frames()[0].replace(b'"trial"', b'"trial", "t": NaN'), np.zeros(3).tobytes()], "bad_request",
     "header holds NaN"),
])
def test_malformed_messages_are_named(frames, reason, words):
    with pytest.raises(ProtocolError) as e:
        decode(frames)
    assert e.value.reason == reason and words in e.value.detail


def test_the_travelling_seed_rebuilds_the_trial_generator():
    for seed, k in ((0, 1), (7, 12), (2**40 + 3, 999)):
        sent = json.loads(json.dumps(seed_json(trial_rng(seed, k))))
        assert rng_from_seed(sent).normal(size=50).tobytes() == trial_rng(seed, k).normal(size=50).tobytes()
    with pytest.raises(ProtocolError, match="pool_size"):
        rng_from_seed({"bit_generator": "PCG64", "entropy": 1})
    with pytest.raises(ValueError, match="PCG64"):
        seed_json(np.random.Generator(np.random.MT19937(1)))
