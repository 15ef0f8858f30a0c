"""Reading a trial log written by :mod:`ilcframe.recording.writer` back into a :class:`TrialRecord`.

Integrity. Before trusting a byte the reader checks the two magics, the footer, and the summary CRC
(footer ``summary_crc`` = CRC-32 of the file from ``summary_start`` to the CRC field). :func:`read_trial` then
checks the data-section CRC of the DataEnd record (CRC-32 of every byte before it) and every chunk's CRC, so
any changed byte anywhere in the file is detected; :func:`read_signal` and :func:`read_trial_header` check the
summary and the CRCs of just the chunks they read (found through the chunk index), decoding nothing else.
Every failure becomes :class:`~ilcframe.errors.CorruptTrialError` naming the file and what was wrong, with the
mcap library's exception chained.

Round trip: ``t``, signals (float64, shapes (N,), (N, 1), (N, n), ... as written), metrics, status, info and
frames come back bit-exactly (NaN payloads included; see :mod:`ilcframe.recording.mcap_schemas`).
"""

from __future__ import annotations

import base64
import binascii
import contextlib
import io
import json
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk
from mcap.summary import Summary
from mcap.writer import MCAP0_MAGIC

from ilcframe.errors import CorruptTrialError
from ilcframe.recording import mcap_schemas as S
from ilcframe.signals import CameraFrame, TrialRecord

Source = str | os.PathLike[str] | IO[bytes]

_MAGIC = len(MCAP0_MAGIC)
_FOOTER = 1 + 8 + 8 + 8 + 4  # opcode, length, summary_start, summary_offset_start, summary_crc
_DATA_END = 1 + 8 + 4  # opcode, length, data_section_crc
# What the mcap library, zstd, struct and json raise on bytes that are not a well-formed log.
_PARSE_ERRORS = (
    McapError,
    ValueError,  # includes json.JSONDecodeError, mcap's CRCValidationError, UnicodeDecodeError
    KeyError,
    IndexError,
    TypeError,
    struct.error,
    EOFError,
    OverflowError,
    zstandard.ZstdError,
    binascii.Error,
)


@dataclass(frozen=True)
class SignalInfo:
    """One logged signal: its array shape (N, ...), unit and per-channel names (when given)."""

    name: str
    topic: str
    shape: tuple[int, ...]
    unit: str | None
    channel_names: list[str] | None


@dataclass(frozen=True)
class TrialHeader:
    """The ``/trial/meta`` message: trial number k, sample times t (N,), signals, frame count, meta."""

    k: int
    t: np.ndarray
    signals: dict[str, SignalInfo]
    n_frames: int
    meta: dict[str, Any]
    format_version: int


def read_trial(source: Source, *, expect_k: int | None = None) -> TrialRecord:
    """The whole trial in ``source`` (a path or a seekable binary stream), verified byte by byte.

    expect_k: if given, a log holding another trial number is rejected (a misplaced file).
    Raises CorruptTrialError (truncated, changed bytes, not our layout, wrong k) and FileNotFoundError.
    """
    with _open(source) as (stream, name):
        data = stream.read()
        return _TrialFile(io.BytesIO(data), name, whole=data).record(expect_k)


def read_trial_header(source: Source) -> TrialHeader:
    """Just the ``/trial/meta`` message (k, t, signal shapes/units, meta); reads only its chunk."""
    with _open(source) as (stream, name):
        return _TrialFile(stream, name).header()


def read_signal(source: Source, name: str) -> np.ndarray:
    """One signal, shape as written ((N,), (N, n), ...), float64; decodes only that signal's chunks.

    Raises KeyError (naming the signals present) if the log has no signal ``name``.
    """
    with _open(source) as (stream, fname):
        f = _TrialFile(stream, fname)
        header = f.header()
        if name not in header.signals:
            raise KeyError(f"{fname}: no signal '{name}'; it holds {sorted(header.signals)}")
        return f.signal(header, header.signals[name])


@contextlib.contextmanager
def _open(source: Source) -> Iterator[tuple[IO[bytes], str]]:
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        with open(path, "rb") as f:
            yield f, str(path)
    else:
        source.seek(0)
        yield source, getattr(source, "name", None) or f"<{type(source).__name__}>"


class _TrialFile:
    """A trial log opened for reading: footer and summary verified on construction."""

    def __init__(self, stream: IO[bytes], name: str, whole: bytes | None = None):
        self._s = stream
        self.name = name
        with self._guard("reading the footer and summary"):
            self._summary = self._verified_summary()
            if whole is not None:
                self._check_data_crc(whole)
            self._topics = {ch.topic: ch for ch in self._summary.channels.values()}

    @contextlib.contextmanager
    def _guard(self, doing: str) -> Iterator[None]:
        try:
            yield
        except CorruptTrialError:
            raise
        except _PARSE_ERRORS as exc:
            raise CorruptTrialError(
                f"trial log {self.name} is corrupt or truncated ({doing}: {type(exc).__name__}: {exc}); "
                "delete it and re-run that trial, or restore it from a copy"
            ) from exc

    def _fail(self, problem: str) -> CorruptTrialError:
        return CorruptTrialError(f"trial log {self.name} is corrupt or truncated: {problem}")

    # -- integrity ---------------------------------------------------------------------------------------
    def _verified_summary(self) -> Summary:
        s = self._s
        size = s.seek(0, io.SEEK_END)
        if size < 2 * _MAGIC + _FOOTER + _DATA_END:
            raise self._fail(f"only {size} bytes, less than an empty MCAP file")
        s.seek(0)
        if s.read(_MAGIC) != MCAP0_MAGIC:
            raise self._fail("it does not start with the MCAP magic (not an MCAP file)")
        s.seek(size - _MAGIC)
        if s.read(_MAGIC) != MCAP0_MAGIC:
            raise self._fail("it does not end with the MCAP magic (the write did not finish)")
        s.seek(size - _MAGIC - _FOOTER)
        opcode, length, summary_start, _offsets, summary_crc = struct.unpack("<BQQQI", s.read(_FOOTER))
        if opcode != Opcode.FOOTER or length != _FOOTER - 9:
            raise self._fail("no valid footer record before the final magic")
        if not _MAGIC + _DATA_END <= summary_start <= size - _MAGIC - _FOOTER:
            raise self._fail(f"footer points the summary at byte {summary_start} of {size}")
        s.seek(summary_start)
        covered = s.read(size - _MAGIC - 4 - summary_start)  # summary + footer up to its CRC field
        if zlib.crc32(covered) != summary_crc:
            raise self._fail("summary CRC mismatch (summary or footer bytes changed)")
        self._summary_start = summary_start
        s.seek(0)
        summary = SeekingReader(s, validate_crcs=True).get_summary()
        if summary is None or not summary.chunk_indexes:
            raise self._fail("it has no chunk index")
        return summary

    def _check_data_crc(self, data: bytes) -> None:
        start = self._summary_start - _DATA_END
        opcode, length, crc = struct.unpack("<BQI", data[start : self._summary_start])
        if opcode != Opcode.DATA_END or length != 4:
            raise self._fail("no DataEnd record before the summary")
        # 0 means "not recorded" (MCAP spec); our writer always records it, foreign files may not
        if crc != 0 and zlib.crc32(data[:start]) != crc:
            raise self._fail("data section CRC mismatch (message bytes changed)")

    # -- messages ----------------------------------------------------------------------------------------
    def _messages(self, topic: str) -> list[Message]:
        """All messages of ``topic`` in sequence order, reading only the chunks that hold that channel."""
        channel = self._topics.get(topic)
        if channel is None:
            raise self._fail(f"no channel '{topic}' in the summary")
        out: list[Message] = []
        with self._guard(f"reading channel '{topic}'"):
            for ci in self._summary.chunk_indexes:
                if ci.message_index_offsets and channel.id not in ci.message_index_offsets:
                    continue
                # Read exactly the indexed span (the index is CRC-checked), so a corrupt length inside the
                # chunk record cannot make us read past it or allocate a huge buffer.
                self._s.seek(ci.chunk_start_offset)
                raw = self._s.read(ci.chunk_length)
                if len(raw) != ci.chunk_length or raw[0] != Opcode.CHUNK:
                    raise self._fail(f"chunk index points at byte {ci.chunk_start_offset}, which is no chunk")
                if struct.unpack_from("<Q", raw, 1)[0] != ci.chunk_length - 9:
                    raise self._fail(f"chunk at byte {ci.chunk_start_offset} has a wrong record length")
                chunk = Chunk.read(ReadDataStream(io.BytesIO(raw[9:])))
                if (len(chunk.data), chunk.uncompressed_size, chunk.compression) != (
                    ci.compressed_size,
                    ci.uncompressed_size,
                    ci.compression,
                ):
                    raise self._fail(f"chunk at byte {ci.chunk_start_offset} disagrees with its index")
                for rec in breakup_chunk(chunk, validate_crc=True):
                    if isinstance(rec, Message) and rec.channel_id == channel.id:
                        out.append(rec)
        out.sort(key=lambda m: m.sequence)
        if [m.sequence for m in out] != list(range(len(out))):
            raise self._fail(f"channel '{topic}' has missing or repeated message sequence numbers")
        return out

    def _single(self, topic: str) -> dict[str, Any]:
        msgs = self._messages(topic)
        if len(msgs) != 1:
            raise self._fail(f"channel '{topic}' has {len(msgs)} messages, expected 1")
        with self._guard(f"decoding '{topic}'"):
            obj = json.loads(msgs[0].data)
        if not isinstance(obj, dict):
            raise self._fail(f"'{topic}' message is not a JSON object")
        return obj

    # -- decoding ----------------------------------------------------------------------------------------
    def header(self) -> TrialHeader:
        m = self._single(S.TOPIC_META)
        with self._guard(f"decoding '{S.TOPIC_META}'"):
            if m["format_version"] != S.FORMAT_VERSION:
                raise self._fail(
                    f"format_version {m['format_version']!r}; this reader reads {S.FORMAT_VERSION}"
                )
            n = int(m["n_samples"])
            t = np.array(m["t"], dtype=np.float64).reshape(-1)
            if t.shape != (n,):
                raise self._fail(f"meta holds {t.size} sample times for n_samples={n}")
            signals: dict[str, SignalInfo] = {}
            for e in m["signals"]:
                info = SignalInfo(
                    name=str(e["name"]),
                    topic=str(e["topic"]),
                    shape=tuple(int(d) for d in e["shape"]),
                    unit=e.get("unit"),
                    channel_names=e.get("channel_names"),
                )
                if info.topic != S.signal_topic(info.name) or not info.shape or info.shape[0] != n:
                    raise self._fail(f"meta entry of signal '{info.name}' is inconsistent: {e}")
                signals[info.name] = info
            return TrialHeader(
                k=int(m["k"]),
                t=t,
                signals=signals,
                n_frames=int(m["n_frames"]),
                meta=S.decode_free(m["meta"]),
                format_version=int(m["format_version"]),
            )

    def signal(self, header: TrialHeader, info: SignalInfo) -> np.ndarray:
        msgs = self._messages(info.topic)
        n = header.t.shape[0]
        if len(msgs) != n:
            raise self._fail(f"signal '{info.name}' has {len(msgs)} samples, meta says {n}")
        width = int(np.prod(info.shape[1:], dtype=np.int64))
        with self._guard(f"decoding signal '{info.name}'"):
            # One json.loads for the whole channel: each payload is a complete JSON object.
            samples = json.loads(b"[" + b",".join(m.data for m in msgs) + b"]")
            t = np.array([d["t"] for d in samples], dtype=np.float64).reshape(-1)
            values = np.array([d["value"] for d in samples], dtype=np.float64).reshape(n, width)
            patched = np.zeros((n, width), dtype=bool)
            is_nan = np.isnan(values)
            for i, d in enumerate(samples):
                table = d.get("nonfinite")
                if table:
                    for j, bits in table.items():
                        patched[i, int(j)] = True
                        values[i, int(j)] = S.bits_float(bits)
        if not np.array_equal(t.view(np.uint64), header.t.view(np.uint64)):
            raise self._fail(f"sample times of signal '{info.name}' differ from the meta's t")
        if not np.array_equal(is_nan, patched):
            raise self._fail(f"signal '{info.name}' has null entries without (or bits for non-null) values")
        return values.reshape(info.shape)

    def frames(self, header: TrialHeader) -> list[CameraFrame]:
        if header.n_frames == 0:
            return []
        msgs = self._messages(S.TOPIC_IMAGE)
        if len(msgs) != header.n_frames:
            raise self._fail(f"{len(msgs)} camera frames, meta says {header.n_frames}")
        out = []
        with self._guard(f"decoding '{S.TOPIC_IMAGE}'"):
            for m in msgs:
                d = json.loads(m.data)
                out.append(
                    CameraFrame(
                        t=float(d["t"]),
                        data=base64.b64decode(d["data"], validate=True),
                        format=str(d["format"]),
                        frame_id=str(d["frame_id"]),
                    )
                )
        return out

    def record(self, expect_k: int | None = None) -> TrialRecord:
        header = self.header()
        if expect_k is not None and header.k != expect_k:
            raise self._fail(f"it holds trial {header.k}, expected trial {expect_k}")
        signals = {name: self.signal(header, info) for name, info in header.signals.items()}
        frames = self.frames(header)
        s = self._single(S.TOPIC_SUMMARY)
        with self._guard(f"decoding '{S.TOPIC_SUMMARY}'"):
            if int(s["k"]) != header.k:
                raise self._fail(f"summary says trial {s['k']}, meta says {header.k}")
            metrics = S.decode_float_map(s["metrics"], s.get("metrics_nonfinite", {}))
            info = S.decode_free(s["info"])
            status = s["status"]
            if status not in ("ok", "failed"):
                raise self._fail(f"status {status!r}")
            return TrialRecord(
                t=header.t, signals=signals, metrics=metrics, status=status, info=info, frames=frames
            )
