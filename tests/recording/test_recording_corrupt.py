"""Truncated or damaged trial logs raise CorruptTrialError naming the file: no garbage, no other error.

The sweep is exhaustive on a small log (~6 kB): truncation at every byte offset, and every single byte
flipped (xor 0xFF) and bit-flipped (xor 0x01). ``read_trial`` checks CRCs covering every byte, so it must
reject all of them. ``read_signal`` checks only what it reads, so it must either reject the file or return
the exact original array (bit patterns equal).
"""

from __future__ import annotations

import io

import mcap.writer
import numpy as np
import pytest

from ilcframe.errors import CorruptTrialError
from ilcframe.recording.reader import read_signal, read_trial, read_trial_header
from ilcframe.recording.writer import write_trial, write_trial_stream
from ilcframe.signals import CameraFrame, TrialRecord


@pytest.fixture(scope="module")
def small_log() -> tuple[bytes, TrialRecord]:
    rng = np.random.default_rng(11)
    n = 5
    q = rng.standard_normal((n, 2))
    q[1, 1] = np.nan
    rec = TrialRecord(
        t=np.arange(n) * 0.1,
        signals={"q": q, "u": rng.standard_normal(n)},
        metrics={"rms": 0.25},
        info={"units": {"q": "rad"}},
        frames=[CameraFrame(t=0.2, data=b"\xff\xd8tiny")],
    )
    buf = io.BytesIO()
    write_trial_stream(buf, rec, 1, {"seed": 3})
    return buf.getvalue(), rec


def _named(data: bytes) -> io.BytesIO:
    stream = io.BytesIO(data)
    stream.name = "logs/trial_000001.mcap"
    return stream


def _damaged(data: bytes):
    for i in range(len(data)):
        yield f"truncated to {i} bytes", data[:i]
        for mask in (0xFF, 0x01):
            yield f"byte {i} xor {mask:#x}", data[:i] + bytes([data[i] ^ mask]) + data[i + 1 :]


def test_every_truncation_and_byte_flip_is_detected(small_log) -> None:
    data, rec = small_log
    want_q = rec.signals["q"].view(np.uint64)
    n_partial_ok = 0
    for what, bad in _damaged(data):
        with pytest.raises(CorruptTrialError, match=r"trial log logs/trial_000001\.mcap is corrupt"):
            read_trial(_named(bad))
            pytest.fail(f"{what}: read_trial accepted a damaged file")
        try:
            got = read_signal(_named(bad), "q")
        except CorruptTrialError:
            continue
        assert np.array_equal(got.view(np.uint64), want_q), f"{what}: read_signal returned wrong data"
        n_partial_ok += 1
    # damage in other channels' chunks does not stop reading 'q' (the index lets it skip them)
    assert n_partial_ok > 0


def test_messages_say_what_is_wrong(tmp_path, small_log) -> None:
    data, _ = small_log
    path = tmp_path / "trial_000001.mcap"
    cases = {
        b"": "less than an empty MCAP file",
        data[:-1]: "does not end with the MCAP magic",
        b"not an mcap" + data[11:]: "does not start with the MCAP magic",
    }
    for content, problem in cases.items():
        path.write_bytes(content)
        with pytest.raises(CorruptTrialError, match=problem) as err:
            read_trial(path)
        assert str(path) in str(err.value)
    flipped = bytearray(data)
    flipped[len(data) // 3] ^= 0x10  # in the data section
    path.write_bytes(bytes(flipped))
    with pytest.raises(CorruptTrialError, match="CRC") as err:
        read_trial(path)
    assert str(path) in str(err.value)


def test_valid_mcap_of_another_layout_is_rejected(tmp_path) -> None:
    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as f:
        w = mcap.writer.Writer(f)
        w.start()
        sid = w.register_schema("x", "jsonschema", b"{}")
        ch = w.register_channel("/other", "json", sid)
        w.add_message(ch, 0, b"{}", 0)
        w.finish()
    with pytest.raises(CorruptTrialError, match="no channel '/trial/meta'"):
        read_trial(path)
    with pytest.raises(CorruptTrialError, match="no channel '/trial/meta'"):
        read_trial_header(path)


def test_wrong_trial_number_is_rejected(tmp_path, small_log) -> None:
    _, rec = small_log
    path = tmp_path / "trial_000002.mcap"
    write_trial(path, rec, 1, {})
    with pytest.raises(CorruptTrialError, match="holds trial 1, expected trial 2"):
        read_trial(path, expect_k=2)


def test_missing_file_is_file_not_found(tmp_path) -> None:
    with pytest.raises(FileNotFoundError):
        read_trial(tmp_path / "nope.mcap")
