"""Writing one trial to one MCAP file, atomically.

Layout and float encoding: :mod:`ilcframe.recording.mcap_schemas`. The file is built in memory, then written with the
run dir's atomic write (:func:`ilcframe.rundir.atomic.write_bytes_atomic`: a ``*.partial`` temporary, fsynced and
renamed), so ``<path>`` is either absent or a complete log: a crash never costs more than the trial in flight. Only
a hard kill can leave a ``*.partial`` behind, which the trial manager sets aside on resume.

Chunks. Each signal's messages are written contiguously and closed into their own chunk(s), so the chunk
index tells a reader which chunks hold which channel and reading one signal decompresses only its chunks.
"""

from __future__ import annotations

import base64
import hashlib
import io
import math
import os
import re
from collections.abc import Mapping
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import IO, Any

import numpy as np
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from ilcframe.recording import mcap_schemas as S
from ilcframe.rundir.atomic import write_bytes_atomic
from ilcframe.signals import CameraFrame, TrialRecord

_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_\-]*$")
try:
    _LIBRARY = f"ilcframe/{version('ilcframe')} {LIBRARY_IDENTIFIER}"
except PackageNotFoundError:  # running from a source tree that was never installed
    _LIBRARY = f"ilcframe {LIBRARY_IDENTIFIER}"


def write_trial(
    path: str | os.PathLike[str],
    record: TrialRecord,
    k: int,
    meta: Mapping[str, Any],
    *,
    time_offset_ns: int = 0,
) -> str:
    """Write trial ``k`` to the MCAP file ``path`` atomically; return the file's SHA-256 (hex).

    record: the trial (``t`` (N,), signals (N,) / (N, n) / (N, ...), metrics, status, info, frames).
            ``record.info["units"][name]`` (str) and ``record.info["channel_names"][name]`` (list of str, one
            per flattened channel) are copied to that signal's meta entry and channel metadata.
    meta:   the trial manager's JSON-serialisable extras (experiment, seed, config hash, ...).
    time_offset_ns: added to every log time (e.g. to lay trials end to end in Foxglove).
    Raises ValueError naming the signal/field for input that cannot be logged exactly.
    """
    path = Path(path)
    buf = io.BytesIO()
    write_trial_stream(buf, record, k, meta, time_offset_ns=time_offset_ns)
    data = buf.getvalue()
    write_bytes_atomic(path, data)
    return hashlib.sha256(data).hexdigest()


def write_trial_stream(
    stream: IO[bytes], record: TrialRecord, k: int, meta: Mapping[str, Any], *, time_offset_ns: int = 0
) -> None:
    """Write trial ``k`` as MCAP to a binary stream (e.g. ``io.BytesIO``); see :func:`write_trial`."""
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
        raise ValueError(f"trial number k must be a non-negative int, got {k!r}")
    if not isinstance(time_offset_ns, (int, np.integer)) or time_offset_ns < 0:
        raise ValueError(f"time_offset_ns must be a non-negative int, got {time_offset_ns!r}")
    k, offset = int(k), int(time_offset_ns)
    t = np.asarray(record.t, dtype=np.float64)
    if not np.all(np.isfinite(t)):
        raise ValueError("record.t holds NaN/inf; sample times must be finite")
    log_times = _log_times(t, offset, "record.t")
    signals = {name: _as_float_array(name, arr, t.shape[0]) for name, arr in record.signals.items()}
    info = S.encode_free(dict(record.info), "record.info")
    meta_free = S.encode_free(dict(meta), "meta")
    frame_times = [_frame_log_time(i, fr, offset) for i, fr in enumerate(record.frames)]
    units = _info_map(record.info, "units")
    channel_names = _info_map(record.info, "channel_names")
    entries = [_signal_entry(name, arr, units, channel_names) for name, arr in signals.items()]
    if record.status not in ("ok", "failed"):
        raise ValueError(f"record.status must be 'ok' or 'failed', got {record.status!r}")
    metrics, metrics_bits = S.encode_float_map(record.metrics)
    # (everything is validated before the first byte goes out)

    writer = Writer(stream, compression=CompressionType.ZSTD, enable_data_crcs=True)
    writer.start(profile="", library=_LIBRARY)
    ids = {
        name: writer.register_schema(name, SchemaEncoding.JSONSchema, S.schema_bytes(name))
        for name in S.SCHEMAS
    }

    # /trial/meta, alone in the first chunk so a reader can get shapes without touching the signals
    meta_msg = {
        "format_version": S.FORMAT_VERSION,
        "k": k,
        "n_samples": int(t.shape[0]),
        "t": t.tolist(),
        "signals": entries,
        "n_frames": len(record.frames),
        "meta": meta_free,
    }
    ch = writer.register_channel(S.TOPIC_META, MessageEncoding.JSON, ids[S.SCHEMA_META])
    writer.add_message(ch, offset, S.dumps(meta_msg).encode(), offset, 0)
    writer.flush()

    t_text = _json_numbers(t)
    for entry in entries:
        name = entry["name"]
        ch = writer.register_channel(
            entry["topic"], MessageEncoding.JSON, ids[S.SCHEMA_SAMPLE], _channel_metadata(entry)
        )
        add = writer.add_message
        for i, (lt, payload) in enumerate(zip(log_times, _sample_payloads(t_text, signals[name]))):
            add(ch, lt, payload, lt, i)
        writer.flush()

    if record.frames:
        ch = writer.register_channel(S.TOPIC_IMAGE, MessageEncoding.JSON, ids[S.SCHEMA_IMAGE])
        for i, (fr, lt) in enumerate(zip(record.frames, frame_times)):
            writer.add_message(ch, lt, _frame_payload(fr, lt), lt, i)
        writer.flush()

    summary = {"k": k, "status": record.status, "metrics": metrics, "info": info}
    if metrics_bits:
        summary["metrics_nonfinite"] = metrics_bits
    end = max([offset, *log_times[-1:], *frame_times])
    ch = writer.register_channel(S.TOPIC_SUMMARY, MessageEncoding.JSON, ids[S.SCHEMA_SUMMARY])
    writer.add_message(ch, end, S.dumps(summary).encode(), end, 0)
    writer.finish()


def _as_float_array(name: str, arr: Any, n: int) -> np.ndarray:
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValueError(
            f"signal name {name!r} cannot be a topic; use letters, digits, '_' and '-' (e.g. 'q_desired')"
        )
    a = np.asarray(arr)
    if a.dtype.kind not in "biuf":
        raise ValueError(
            f"signal '{name}' has dtype {a.dtype}; only real numbers (stored as float64) are logged"
        )
    if a.ndim == 0 or a.shape[0] != n:
        raise ValueError(f"signal '{name}' has shape {a.shape}; its first axis must be N={n}")
    return a.astype(np.float64, copy=False)


def _info_map(info: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    value = info.get(key)
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ValueError(f"record.info['{key}'] must map signal names to values, got {type(value).__name__}")
    return value


def _signal_entry(name: str, arr: np.ndarray, units: Mapping, channel_names: Mapping) -> dict[str, Any]:
    width = int(np.prod(arr.shape[1:], dtype=np.int64))
    unit = units.get(name)
    if unit is not None and not isinstance(unit, str):
        raise ValueError(f"record.info['units']['{name}'] must be a string, got {unit!r}")
    names = channel_names.get(name)
    if names is not None:
        names = list(names)
        if len(names) != width or not all(isinstance(c, str) for c in names):
            raise ValueError(
                f"record.info['channel_names']['{name}'] must be {width} strings "
                f"(one per channel of shape {arr.shape[1:]}), got {names!r}"
            )
    return {
        "name": name,
        "topic": S.signal_topic(name),
        "shape": list(arr.shape),
        "dtype": "float64",
        "unit": unit,
        "channel_names": names,
    }


def _channel_metadata(entry: Mapping[str, Any]) -> dict[str, str]:
    md = {"shape": S.dumps(entry["shape"]), "dtype": entry["dtype"]}
    if entry["unit"] is not None:
        md["unit"] = entry["unit"]
    if entry["channel_names"] is not None:
        md["channel_names"] = S.dumps(entry["channel_names"])
    return md


def _log_times(t: np.ndarray, offset: int, where: str) -> list[int]:
    ns = np.rint(t * 1e9)
    if ns.size and ns.min() + offset < 0:
        raise ValueError(f"{where} starts at {t.min()} s < 0; pass time_offset_ns so log times stay >= 0")
    if ns.size and ns.max() + offset >= 2**63:
        raise ValueError(f"{where} reaches {t.max()} s; log times in ns overflow")
    return [int(x) + offset for x in ns.tolist()]


def _frame_log_time(i: int, frame: CameraFrame, offset: int) -> int:
    if not isinstance(frame.data, (bytes, bytearray, memoryview)):
        raise ValueError(f"record.frames[{i}].data must be bytes, got {type(frame.data).__name__}")
    if not isinstance(frame.t, (int, float, np.integer, np.floating)) or not math.isfinite(frame.t):
        raise ValueError(f"record.frames[{i}].t must be a finite number, got {frame.t!r}")
    return _log_times(np.array([float(frame.t)]), offset, f"record.frames[{i}].t")[0]


def _frame_payload(frame: CameraFrame, log_time: int) -> bytes:
    sec, nsec = divmod(log_time, 1_000_000_000)
    msg = {
        "timestamp": {"sec": sec, "nsec": nsec},
        "frame_id": str(frame.frame_id),
        "data": base64.b64encode(bytes(frame.data)).decode("ascii"),
        "format": str(frame.format),
        "t": float(frame.t),
    }
    return S.dumps(msg).encode()


def _json_numbers(x: np.ndarray) -> list[str]:
    """Shortest round-trip JSON text of each entry of a finite 1-D array (one C-level json.dumps)."""
    if x.size == 0:
        return []
    return S.dumps(x.tolist())[1:-1].split(",")


def _sample_payloads(t_text: list[str], arr: np.ndarray) -> list[bytes]:
    """One ``{"t":..,"value":[..]}`` JSON payload per row of ``arr`` (N, ...), non-finite entries tabled."""
    n = arr.shape[0]
    flat = arr.reshape(n, -1)
    width = flat.shape[1]
    if n == 0:
        return []
    finite = np.isfinite(flat)
    rows = flat.tolist()
    bad_rows = np.flatnonzero(~finite.all(axis=1))
    for i in bad_rows.tolist():
        rows[i] = [x if ok else None for x, ok in zip(rows[i], finite[i].tolist())]
    if width == 0:
        values = [""] * n
    else:
        # json.dumps of the whole (N, w) list at once; numbers never contain brackets, so "],[" splits rows.
        values = S.dumps(rows)[2:-2].split("],[")
    out = [b'{"t":' + ti.encode() + b',"value":[' + v.encode() + b"]}" for ti, v in zip(t_text, values)]
    for i in bad_rows.tolist():
        table = {str(j): S.float_bits(flat[i, j]) for j in np.flatnonzero(~finite[i]).tolist()}
        out[i] = out[i][:-1] + b',"nonfinite":' + S.dumps(table).encode() + b"}"
    return out
