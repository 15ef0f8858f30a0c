"""A trial log is a real MCAP file that Foxglove can plot: read it with the plain ``mcap`` reader only.

Checks the schemas (names, jsonschema encoding, every message valid against its schema), channels (topics,
json encoding), message counts (against the file's own Statistics record), log times (integer ns), the
foxglove.CompressedImage frames, strict JSON (no NaN/Infinity tokens), and the chunk layout that lets a reader
decode one signal without the others. Exact equality throughout (integers, strings, bit patterns).
"""

from __future__ import annotations

import base64
import io
import json
import math

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.well_known import MessageEncoding, SchemaEncoding

from ilcframe.recording.writer import write_trial_stream
from ilcframe.signals import CameraFrame, TrialRecord


def _strict(text: bytes):
    def refuse(token):
        raise AssertionError(f"non-standard JSON token {token} (browsers' JSON.parse would reject it)")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def log_bytes() -> tuple[bytes, TrialRecord]:
    n = 40
    rng = np.random.default_rng(3)
    q = rng.standard_normal((n, 2))
    q[4, 1] = math.nan
    q[9, 0] = -math.inf
    rec = TrialRecord(
        t=np.arange(n) * 0.0125,
        signals={"q": q, "u": rng.standard_normal(n), "e": rng.standard_normal((n, 1))},
        metrics={"rms": 0.5, "nan_metric": math.nan},
        status="ok",
        info={"units": {"q": "rad"}, "channel_names": {"q": ["shoulder", "elbow"]}, "x": math.inf},
        frames=[CameraFrame(t=0.1, data=b"\x89PNG fake", format="png", frame_id="top")],
    )
    buf = io.BytesIO()
    write_trial_stream(buf, rec, 4, {"seed": 9}, time_offset_ns=5_000_000_000)
    return buf.getvalue(), rec


def _messages(data: bytes):
    reader = make_reader(io.BytesIO(data), validate_crcs=True)
    return reader, list(reader.iter_messages())


def test_schemas_and_channels(log_bytes) -> None:
    data, _ = log_bytes
    reader, _ = _messages(data)
    summary = reader.get_summary()
    schemas = {s.id: s for s in summary.schemas.values()}
    assert {s.name for s in schemas.values()} == {
        "ilcframe.SignalSample",
        "ilcframe.TrialMeta",
        "ilcframe.TrialSummary",
        "foxglove.CompressedImage",
    }
    assert all(s.encoding == SchemaEncoding.JSONSchema for s in schemas.values())
    channels = {c.topic: c for c in summary.channels.values()}
    assert set(channels) == {
        "/trial/meta",
        "/trial/summary",
        "/camera/image",
        "/signals/q",
        "/signals/u",
        "/signals/e",
    }
    assert all(c.message_encoding == MessageEncoding.JSON for c in channels.values())
    assert schemas[channels["/signals/q"].schema_id].name == "ilcframe.SignalSample"
    assert schemas[channels["/camera/image"].schema_id].name == "foxglove.CompressedImage"
    assert channels["/signals/q"].metadata == {
        "shape": "[40,2]",
        "dtype": "float64",
        "unit": "rad",
        "channel_names": '["shoulder","elbow"]',
    }


def test_message_counts_times_and_order(log_bytes) -> None:
    data, rec = log_bytes
    reader, msgs = _messages(data)
    stats = reader.get_summary().statistics
    by_topic: dict[str, list] = {}
    for _schema, channel, message in msgs:
        by_topic.setdefault(channel.topic, []).append(message)
    counts = {topic: len(v) for topic, v in by_topic.items()}
    assert counts == {"/trial/meta": 1, "/signals/q": 40, "/signals/u": 40, "/signals/e": 40,
                      "/camera/image": 1, "/trial/summary": 1}  # fmt: skip
    assert stats.message_count == 123
    offset = 5_000_000_000
    want_ns = [offset + round(t * 1e9) for t in rec.t.tolist()]
    for topic in ("/signals/q", "/signals/u", "/signals/e"):
        assert [m.log_time for m in by_topic[topic]] == want_ns
        assert [m.sequence for m in by_topic[topic]] == list(range(40))
    assert by_topic["/trial/meta"][0].log_time == offset  # trial start
    assert by_topic["/trial/summary"][0].log_time == want_ns[-1]  # last sample
    # iter_messages yields log-time order: meta first, summary last
    assert msgs[0][1].topic == "/trial/meta" and msgs[-1][1].topic == "/trial/summary"
    assert (stats.message_start_time, stats.message_end_time) == (offset, want_ns[-1])


def test_payloads_are_strict_json_valid_against_their_schemas(log_bytes) -> None:
    jsonschema = pytest.importorskip("jsonschema")
    data, rec = log_bytes
    _, msgs = _messages(data)
    validators = {}
    for schema, channel, message in msgs:
        if schema.id not in validators:
            doc = _strict(schema.data)
            jsonschema.Draft7Validator.check_schema(doc)
            validators[schema.id] = jsonschema.Draft7Validator(doc)
        obj = _strict(message.data)
        errors = list(validators[schema.id].iter_errors(obj))
        assert not errors, (channel.topic, errors[0].message)
    sample = _strict(next(m.data for _, c, m in msgs if c.topic == "/signals/q" and m.sequence == 4))
    assert sample["value"][1] is None and sample["nonfinite"] == {"1": "7ff8000000000000"}
    assert sample["t"] == rec.t[4]
    assert sample["value"][0] == rec.signals["q"][4, 0]


def test_camera_frames_follow_foxglove_compressed_image(log_bytes) -> None:
    data, rec = log_bytes
    _, msgs = _messages(data)
    (img,) = [(c, m) for _, c, m in msgs if c.topic == "/camera/image"]
    obj = _strict(img[1].data)
    assert obj["timestamp"] == {"sec": 5, "nsec": 100_000_000}  # offset 5 s + t = 0.1 s
    assert obj["frame_id"] == "top" and obj["format"] == "png"
    assert base64.b64decode(obj["data"]) == rec.frames[0].data
    assert img[1].log_time == 5_100_000_000


def test_each_signal_lives_in_its_own_chunks(log_bytes) -> None:
    # The chunk index (message_index_offsets) must say which channels a chunk holds: a reader of one
    # signal then skips every other chunk. Here: one chunk per channel group, none shared between signals.
    data, _ = log_bytes
    reader, _ = _messages(data)
    summary = reader.get_summary()
    topic = {c.id: c.topic for c in summary.channels.values()}
    per_chunk = [sorted(topic[i] for i in ci.message_index_offsets) for ci in summary.chunk_indexes]
    signal_chunks = [c for c in per_chunk if any(t.startswith("/signals/") for t in c)]
    assert all(len(c) == 1 for c in signal_chunks), per_chunk
    assert sorted(c[0] for c in signal_chunks) == ["/signals/e", "/signals/q", "/signals/u"]
    assert all(ci.compression == "zstd" for ci in summary.chunk_indexes)
