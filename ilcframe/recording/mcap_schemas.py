"""The MCAP layout of one trial log: topics, JSON schemas and the exact JSON encoding of floats.

One file holds one trial (DESIGN.md "A run on disk", ``logs/trial_00000k.mcap``). Every channel uses
``message_encoding="json"`` with a schema of encoding ``"jsonschema"``, so Foxglove can plot and show it:

    /trial/meta          1 message at log time 0: k, sample times t, each signal's shape/unit/channels, meta
    /signals/<name>      N messages, one per sample i: {"t": t_i, "value": [x_i flattened row-major]}
    /camera/image        one foxglove.CompressedImage per camera frame
    /trial/summary       1 message at the last log time: status, metrics, info

Log times are integer nanoseconds, ``log_time = round(t * 1e9) + time_offset_ns`` (trial start = 0).

Exactness. JSON numbers written with Python's ``repr`` (shortest round-trip form) come back as the same
binary64, -0.0 included. Strict JSON has no NaN or infinity, so a non-finite entry of a numeric array is
written as ``null`` (a gap in Foxglove's plot) and its IEEE-754 bit pattern, as 16 hex digits, goes into a
side table ``"nonfinite": {"<flat index>": "7ff8000000000000"}``: NaN payloads and signs survive bit-exactly.
Free-form JSON (``meta``, ``info``) writes a non-finite float as ``{"$float": "nan" | "inf" | "-inf"}``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

FORMAT_VERSION = 1

TOPIC_META = "/trial/meta"
TOPIC_SUMMARY = "/trial/summary"
TOPIC_IMAGE = "/camera/image"
SIGNAL_TOPIC_PREFIX = "/signals/"

SCHEMA_SAMPLE = "ilcframe.SignalSample"
SCHEMA_META = "ilcframe.TrialMeta"
SCHEMA_SUMMARY = "ilcframe.TrialSummary"
SCHEMA_IMAGE = "foxglove.CompressedImage"

_NONFINITE_TABLE = {
    "type": "object",
    "description": "flat index -> IEEE-754 binary64 bits (16 hex digits) of entries written as null",
    "additionalProperties": {"type": "string", "pattern": "^[0-9a-f]{16}$"},
}

_SAMPLE = {
    "title": SCHEMA_SAMPLE,
    "description": "One sample of a time-first signal: the row x(t_i), flattened row-major",
    "type": "object",
    "properties": {
        "t": {"type": "number", "description": "sample time since trial start, s"},
        "value": {"type": "array", "items": {"type": ["number", "null"]}},
        "nonfinite": _NONFINITE_TABLE,
    },
    "required": ["t", "value"],
}

_META = {
    "title": SCHEMA_META,
    "description": "What the trial log holds; written first",
    "type": "object",
    "properties": {
        "format_version": {"type": "integer"},
        "k": {"type": "integer", "description": "trial number, from 1"},
        "n_samples": {"type": "integer"},
        "t": {"type": "array", "items": {"type": "number"}, "description": "sample times, s"},
        "signals": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "name": {"type": "string"},
                    "topic": {"type": "string"},
                    "shape": {"type": "array", "items": {"type": "integer"}},
                    "dtype": {"type": "string"},
                    "unit": {"type": ["string", "null"]},
                    "channel_names": {"type": ["array", "null"], "items": {"type": "string"}},
                },
                "required": ["name", "topic", "shape", "dtype"],
            },
        },
        "n_frames": {"type": "integer"},
        "meta": {"type": "object", "description": "the trial manager's extras (seed, config hash, ...)"},
    },
    "required": ["format_version", "k", "n_samples", "t", "signals", "n_frames", "meta"],
}

_SUMMARY = {
    "title": SCHEMA_SUMMARY,
    "description": "Outcome of the trial; written last",
    "type": "object",
    "properties": {
        "k": {"type": "integer"},
        "status": {"type": "string", "enum": ["ok", "failed"]},
        "metrics": {"type": "object", "additionalProperties": {"type": ["number", "null"]}},
        "metrics_nonfinite": {
            "type": "object",
            "description": "metric name -> IEEE-754 bits of a metric written as null",
            "additionalProperties": {"type": "string"},
        },
        "info": {"type": "object"},
    },
    "required": ["k", "status", "metrics", "info"],
}

# The Foxglove well-known schema (foxglove/schemas, CompressedImage): the panel recognises it by this name.
# Our messages add a "t" field with the exact float capture time, allowed by the schema.
_IMAGE = {
    "title": SCHEMA_IMAGE,
    "description": "A compressed image",
    "type": "object",
    "properties": {
        "timestamp": {
            "type": "object",
            "title": "time",
            "properties": {
                "sec": {"type": "integer", "minimum": 0},
                "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
            },
            "description": "Timestamp of image",
        },
        "frame_id": {"type": "string", "description": "Frame of reference for the image"},
        "data": {"type": "string", "contentEncoding": "base64", "description": "Compressed image data"},
        "format": {"type": "string", "description": "Image format"},
    },
}

#: schema name -> JSON schema document
SCHEMAS: dict[str, dict[str, Any]] = {
    SCHEMA_SAMPLE: _SAMPLE,
    SCHEMA_META: _META,
    SCHEMA_SUMMARY: _SUMMARY,
    SCHEMA_IMAGE: _IMAGE,
}


def schema_bytes(name: str) -> bytes:
    """The UTF-8 JSON text of schema ``name`` (a key of :data:`SCHEMAS`)."""
    return json.dumps(SCHEMAS[name], separators=(",", ":")).encode()


def signal_topic(name: str) -> str:
    return SIGNAL_TOPIC_PREFIX + name


def float_bits(x: float) -> str:
    """IEEE-754 binary64 bit pattern of ``x`` as 16 lower-case hex digits."""
    return format(int(np.float64(x).view(np.uint64)), "016x")


def bits_float(h: str) -> float:
    """Inverse of :func:`float_bits`; raises ValueError on anything but 16 hex digits."""
    if len(h) != 16:
        raise ValueError(f"expected 16 hex digits of a binary64, got {h!r}")
    return float(np.uint64(int(h, 16)).view(np.float64))


def dumps(obj: Any) -> str:
    """Strict, compact JSON (NaN/inf raise: encode them first with the helpers here)."""
    return json.dumps(obj, separators=(",", ":"), allow_nan=False)


def encode_free(obj: Any, where: str) -> Any:
    """Free-form data (``meta``, ``info``) to strict-JSON-ready Python, non-finite floats tagged.

    Accepts dict (str keys), list/tuple, str, bool, int, float, None and numpy scalars/arrays (written as
    their Python values/lists). ``where`` names the place for error messages, e.g. ``"record.info"``.
    """
    if obj is None or isinstance(obj, (str, bool)):
        return obj
    if isinstance(obj, (int, np.integer)) and not isinstance(obj, np.bool_):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        if math.isfinite(x):
            return x
        return {"$float": "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")}
    if isinstance(obj, np.ndarray):
        return encode_free(obj.tolist(), where)
    if isinstance(obj, Mapping):
        out = {}
        for key, value in obj.items():
            if not isinstance(key, str):
                raise ValueError(f"{where}: key {key!r} is not a string; JSON objects need string keys")
            if key == "$float" and len(obj) == 1:
                raise ValueError(f"{where}: a dict with the single key '$float' is reserved for NaN/inf tags")
            out[key] = encode_free(value, f"{where}.{key}")
        return out
    if isinstance(obj, (list, tuple)):
        return [encode_free(v, f"{where}[{i}]") for i, v in enumerate(obj)]
    raise ValueError(
        f"{where}: value of type {type(obj).__name__} is not JSON-serialisable; "
        "use dict/list/str/int/float/bool/None (or numpy scalars/arrays)"
    )


_TAGGED = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}


def decode_free(obj: Any) -> Any:
    """Inverse of :func:`encode_free` (tags back to floats); raises ValueError on an unknown tag."""
    if isinstance(obj, dict):
        if len(obj) == 1 and "$float" in obj:
            tag = obj["$float"]
            if tag not in _TAGGED:
                raise ValueError(f"unknown float tag {tag!r}")
            return _TAGGED[tag]
        return {k: decode_free(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [decode_free(v) for v in obj]
    return obj


def encode_float_map(values: Mapping[str, float]) -> tuple[dict[str, float | None], dict[str, str]]:
    """Metrics-like name -> float map as (JSON numbers with null for non-finite, name -> bits of those)."""
    plain: dict[str, float | None] = {}
    bits: dict[str, str] = {}
    for name, value in values.items():
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"metric {name!r} is {value!r}, not a number") from None
        if math.isfinite(x):
            plain[name] = x
        else:
            plain[name] = None
            bits[name] = float_bits(x)
    return plain, bits


def decode_float_map(plain: Mapping[str, Any], bits: Mapping[str, str]) -> dict[str, float]:
    """Inverse of :func:`encode_float_map`; ValueError if a null has no bits or a value is no number."""
    out: dict[str, float] = {}
    for name, x in plain.items():
        if x is None:
            if name not in bits:
                raise ValueError(f"metric {name!r} is null without its bit pattern")
            out[name] = bits_float(bits[name])
        elif isinstance(x, (int, float)) and not isinstance(x, bool):
            out[name] = float(x)
        else:
            raise ValueError(f"metric {name!r} is {x!r}, not a number")
    return out
