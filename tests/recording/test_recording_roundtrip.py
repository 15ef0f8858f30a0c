"""write_trial -> read_trial must give back exactly what was written (bit for bit, shapes, frames, metadata).

Tolerance: none. Every float is compared by its IEEE-754 bit pattern (``view(np.uint64)``), so NaN payloads,
the sign of NaN and of zero, infinities and subnormals must all survive.
"""

from __future__ import annotations

import hashlib
import io
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from ilcframe.recording.reader import read_signal, read_trial, read_trial_header
from ilcframe.recording.writer import write_trial, write_trial_stream
from ilcframe.signals import CameraFrame, TrialRecord, time_grid


def bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def assert_same_record(got: TrialRecord, want: TrialRecord) -> None:
    assert np.array_equal(bits(got.t), bits(want.t))
    assert list(got.signals) == list(want.signals)
    for name, arr in want.signals.items():
        assert got.signals[name].dtype == np.float64, name
        assert got.signals[name].shape == arr.shape, name
        assert np.array_equal(bits(got.signals[name]), bits(arr)), name
    assert got.metrics.keys() == want.metrics.keys()
    for name, x in want.metrics.items():
        assert bits(np.array(got.metrics[name])) == bits(np.array(x)), name
    assert got.status == want.status
    assert got.frames == want.frames


def special_values() -> np.ndarray:
    """NaNs with different payloads and signs, +-inf, +-0, subnormals, extremes (as binary64 bit patterns)."""
    patterns = [
        0x7FF8000000000000,  # the canonical quiet NaN
        0xFFF8000000000000,  # negative quiet NaN (what 0*inf gives on x86)
        0x7FF0000000000001,  # signalling NaN, payload 1
        0x7FF8DEADBEEF0001,  # quiet NaN with a payload
        0x7FF0000000000000,  # +inf
        0xFFF0000000000000,  # -inf
        0x8000000000000000,  # -0.0
        0x0000000000000001,  # smallest subnormal
        0x7FEFFFFFFFFFFFFF,  # largest finite
    ]
    return np.array(patterns, dtype=np.uint64).view(np.float64)


def make_record(n: int = 50, seed: int = 0) -> TrialRecord:
    rng = np.random.default_rng(seed)
    t = time_grid((n - 1) * 0.01, 0.01)
    special = special_values()
    q = rng.standard_normal((n, 3))
    q.flat[: special.size] = special
    return TrialRecord(
        t=t,
        signals={
            "scalar": rng.standard_normal(n),  # (N,)
            "column": rng.standard_normal((n, 1)),  # (N, 1)
            "q": q,  # (N, 3) with every special value
            "jac": rng.standard_normal((n, 2, 3)),  # (N, 2, 3)
            "empty": np.zeros((n, 0)),  # (N, 0)
        },
        metrics={"rms_joint_error_rad": 0.0123, "diverged": math.nan, "peak": -math.inf},
        status="failed",
        info={
            "units": {"q": "rad", "scalar": "N m"},
            "channel_names": {"q": ["q1", "q2", "q3"]},
            "fault": "object dropped at t=0.3 s",
            "nested": {"nan": math.nan, "list": [1, 2.5, -math.inf, None, True, "x"]},
        },
        frames=[
            CameraFrame(t=0.0, data=b"\xff\xd8\xff\xe0 jpeg bytes \x00\x01", format="jpeg", frame_id="cam0"),
            CameraFrame(t=0.123456789012345, data=bytes(range(256)), format="png", frame_id="cam1"),
        ],
    )


def test_round_trip_through_bytesio_is_bit_exact() -> None:
    record = make_record()
    buf = io.BytesIO()
    write_trial_stream(buf, record, 7, {"seed": 42, "config_hash": "abc"})
    got = read_trial(io.BytesIO(buf.getvalue()))
    assert_same_record(got, record)
    # info: NaN compares unequal, so compare the NaN entry separately
    assert math.isnan(got.info["nested"].pop("nan"))
    want_info = {**record.info, "nested": {"list": record.info["nested"]["list"]}}
    assert got.info == want_info


def test_round_trip_through_file_returns_sha256_of_file(tmp_path) -> None:
    record = make_record(n=20)
    path = tmp_path / "trial_000003.mcap"
    digest = write_trial(path, record, 3, {"experiment": "finger"})
    assert digest == hashlib.sha256(path.read_bytes()).hexdigest()
    assert_same_record(read_trial(path), record)
    assert_same_record(read_trial(str(path)), record)


def test_header_and_single_signal_reads(tmp_path) -> None:
    record = make_record(n=30)
    path = tmp_path / "t.mcap"
    write_trial(path, record, 5, {"seed": 1, "bad": math.inf})
    header = read_trial_header(path)
    assert header.k == 5
    assert header.meta == {"seed": 1, "bad": math.inf}
    assert np.array_equal(bits(header.t), bits(record.t))
    assert header.n_frames == 2
    assert {n: s.shape for n, s in header.signals.items()} == {n: a.shape for n, a in record.signals.items()}
    assert header.signals["q"].unit == "rad" and header.signals["q"].channel_names == ["q1", "q2", "q3"]
    assert header.signals["column"].unit is None
    for name, arr in record.signals.items():
        got = read_signal(path, name)
        assert got.shape == arr.shape and np.array_equal(bits(got), bits(arr))
    with pytest.raises(KeyError, match=r"no signal 'nope'.*column"):
        read_signal(path, "nope")


def test_other_numeric_dtypes_are_stored_as_float64() -> None:
    n = 6
    rec = TrialRecord(
        t=np.arange(n) * 0.5,
        signals={
            "i": np.arange(n, dtype=np.int32),
            "b": np.array([True, False] * 3),
            "f32": np.linspace(0, 1, n, dtype=np.float32).reshape(n, 1),
        },
        metrics={},
    )
    buf = io.BytesIO()
    write_trial_stream(buf, rec, 1, {})
    got = read_trial(buf)
    for name, arr in rec.signals.items():
        assert got.signals[name].dtype == np.float64
        # exact: int32, bool and float32 values are all representable in binary64
        assert np.array_equal(got.signals[name], arr.astype(np.float64))


def test_no_signals_no_frames_single_sample() -> None:
    rec = TrialRecord(t=np.array([0.25]), signals={}, metrics={"m": 1.0})
    buf = io.BytesIO()
    write_trial_stream(buf, rec, 0, {})
    got = read_trial(buf)
    assert_same_record(got, rec)
    assert got.info == {}


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda r: r.signals.update({"bad name": r.t}), "signal name 'bad name'"),
        (lambda r: r.signals.update({"z": r.t.astype(complex)}), "signal 'z' has dtype complex"),
        (lambda r: r.signals.update({"short": r.t[:-1]}), "signal 'short' has shape"),
        (lambda r: r.t.__setitem__(2, math.nan), "record.t holds NaN"),
        (lambda r: r.info.update({"obj": object()}), r"record.info.obj: value of type object"),
        (lambda r: r.info.update({"units": {"q": 3}}), r"record.info\['units'\]\['q'\] must be a string"),
        (lambda r: r.info.update({"channel_names": {"q": ["a"]}}), r"must be 3 strings"),
        (lambda r: r.info.update({"units": ["rad"]}), r"record.info\['units'\] must map signal names"),
        (lambda r: r.frames.append(CameraFrame(t=math.nan, data=b"")), r"frames\[2\].t must be a finite"),
        (lambda r: r.frames.append(CameraFrame(t=1.0, data="str")), r"frames\[2\].data must be bytes"),
        (lambda r: r.metrics.update({"m": "high"}), r"metric 'm' is 'high', not a number"),
        (lambda r: setattr(r, "status", "diverged"), r"record.status must be 'ok' or 'failed'"),
    ],
)
def test_bad_input_is_refused_with_a_message_naming_it(change, match) -> None:
    record = make_record(n=10)
    change(record)
    buf = io.BytesIO()
    with pytest.raises(ValueError, match=match):
        write_trial_stream(buf, record, 1, {})
    assert buf.getvalue() == b""  # validated before the first byte is written


def test_negative_times_need_an_offset() -> None:
    rec = TrialRecord(t=np.array([-0.5, 0.0, 0.5]), signals={"x": np.ones(3)}, metrics={})
    with pytest.raises(ValueError, match="time_offset_ns"):
        write_trial_stream(io.BytesIO(), rec, 1, {})
    buf = io.BytesIO()
    write_trial_stream(buf, rec, 1, {}, time_offset_ns=10**9)
    assert_same_record(read_trial(buf), rec)


finite_or_special = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True, width=64),
    st.sampled_from(special_values().tolist()),
    st.integers(0, 2**64 - 1).map(lambda b: float(np.uint64(b).view(np.float64))),  # any bit pattern
)


@settings(max_examples=40, deadline=None)
@given(
    arr=hnp.arrays(
        np.float64,
        st.tuples(st.integers(1, 12), st.integers(0, 4)).map(lambda s: s if s[1] else (s[0],)),
        elements=finite_or_special,
    ),
    dt=st.floats(1e-6, 1.0),
    metric=finite_or_special,
)
def test_any_float64_array_round_trips_bit_exactly(arr, dt, metric) -> None:
    # Property: for arbitrary binary64 bit patterns (incl. every NaN payload) the round trip is exact.
    t = np.arange(arr.shape[0]) * dt
    rec = TrialRecord(t=t, signals={"x": arr}, metrics={"m": metric})
    buf = io.BytesIO()
    write_trial_stream(buf, rec, 1, {})
    assert_same_record(read_trial(buf), rec)
