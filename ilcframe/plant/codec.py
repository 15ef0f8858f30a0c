"""The wire format of the plant protocol (docs/plant_protocol.md): one message = ZeroMQ multipart frames

    frame 0       UTF-8 JSON header: {"protocol": "ilcframe.plant", "version": 1, "type": ..., "id": ..., ...,
                                      "arrays": [{"name", "dtype", "shape"}, ...], "blobs": [{"nbytes", ...}, ...]}
    frames 1..n   the arrays' raw bytes, C order, in the header's order (dtype "<f8", "<i8" or "|u1")
    then          one frame per blob (camera images: encoded bytes, described in the header)

Arrays go out as buffers without a copy (a C-contiguous little-endian float64 array is its own frame) and come
back as read-only views of the received frames. Anything malformed raises :class:`ProtocolError` naming what.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

PROTOCOL = "ilcframe.plant"
VERSION = 1
DTYPES = ("<f8", "<i8", "|u1")
MAX_HEADER_BYTES = 1 << 20


class ProtocolError(ValueError):
    """A message that does not follow the protocol; ``reason`` is the error name sent back."""

    def __init__(self, reason: str, detail: str):
        self.reason, self.detail = reason, detail
        super().__init__(f"{reason}: {detail}")


def _wire(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a)
    if a.dtype.kind == "f":
        a = a.astype("<f8", copy=False)
    elif a.dtype.kind == "b":
        a = a.astype("|u1")
    elif a.dtype.kind in "iu" and a.dtype != np.uint8:
        a = a.astype("<i8", copy=False)
    if a.dtype.str not in DTYPES:
        raise ProtocolError("bad_request", f"dtype {a.dtype} cannot be sent (allowed: {', '.join(DTYPES)})")
    return np.ascontiguousarray(a)


def encode(header: Mapping[str, Any], arrays: Mapping[str, np.ndarray] | None = None,
           blobs: Sequence[tuple[Mapping[str, Any], bytes]] = ()) -> list[Any]:
    """The frames of one message: header (with the array and blob descriptors added), array buffers, blobs."""
    wire = {name: _wire(a) for name, a in (arrays or {}).items()}
    head = {"protocol": PROTOCOL, "version": VERSION, **header,
            "arrays": [{"name": n, "dtype": a.dtype.str, "shape": list(a.shape)} for n, a in wire.items()],
            "blobs": [{**dict(meta), "nbytes": len(data)} for meta, data in blobs]}
    text = json.dumps(head, allow_nan=False, separators=(",", ":")).encode()
    return [text, *(memoryview(a).cast("B") if a.size else b"" for a in wire.values()),
            *(bytes(data) for _, data in blobs)]


def _buffer(frame: Any) -> memoryview:
    return memoryview(frame.buffer if hasattr(frame, "buffer") else frame)


class _NonFinite(Exception):
    pass


def _no_constant(name: str) -> Any:
    raise _NonFinite(name)


def decode_header(frame: Any) -> dict[str, Any]:
    raw = _buffer(frame)
    if raw.nbytes > MAX_HEADER_BYTES:
        raise ProtocolError("bad_request", f"header of {raw.nbytes} bytes exceeds {MAX_HEADER_BYTES}")
    try:
        head = json.loads(raw.tobytes(), parse_constant=_no_constant)
    except _NonFinite as e:
        raise ProtocolError("bad_request", f"header holds {e} (JSON has no NaN/inf)") from None
    except ValueError as e:  # JSONDecodeError, UnicodeDecodeError
        raise ProtocolError("bad_request", f"header is not JSON: {e}") from None
    if not isinstance(head, dict) or head.get("protocol") != PROTOCOL:
        raise ProtocolError("bad_request", f"header is not an {PROTOCOL} message")
    if head.get("version") != VERSION:
        raise ProtocolError("version", f"protocol version {head.get('version')!r} is not served (this side "
                                       f"speaks version {VERSION})")
    return head


def header_id(frames: Sequence[Any]) -> Any:
    """The ``id`` of a message that failed to decode, if its first frame is a JSON object at all (so a reply or an
    error can still be matched to its request); None otherwise."""
    try:
        head = json.loads(frames[0].bytes)
        return head.get("id") if isinstance(head, dict) else None
    except (IndexError, ValueError, AttributeError):
        return None


def decode(frames: Sequence[Any]) -> tuple[dict[str, Any], dict[str, np.ndarray], list[tuple[dict, bytes]]]:
    """(header, arrays by name, [(blob descriptor, bytes)]) of one message's frames."""
    if not frames:
        raise ProtocolError("bad_request", "empty message")
    head = decode_header(frames[0])
    specs, blob_specs = head.get("arrays", []), head.get("blobs", [])
    if not isinstance(specs, list) or not isinstance(blob_specs, list):
        raise ProtocolError("bad_request", "'arrays' and 'blobs' must be lists")
    if len(frames) != 1 + len(specs) + len(blob_specs):
        raise ProtocolError("bad_request", f"{len(frames) - 1} data frames for {len(specs)} arrays and "
                                           f"{len(blob_specs)} blobs")
    arrays: dict[str, np.ndarray] = {}
    for spec, frame in zip(specs, frames[1:]):
        if not isinstance(spec, dict) or not isinstance(spec.get("name"), str) \
                or not isinstance(spec.get("dtype"), str) or not isinstance(spec.get("shape"), list) \
                or not all(isinstance(s, int) and not isinstance(s, bool) for s in spec["shape"]):
            raise ProtocolError("bad_request", f"array descriptor {spec!r:.120} needs name, dtype (strings) and "
                                               "shape (a list of integers)")
        name, dtype, shape = spec["name"], spec["dtype"], tuple(spec["shape"])
        if dtype not in DTYPES or any(s < 0 for s in shape):
            raise ProtocolError("bad_request", f"array {name!r}: dtype {dtype!r}, shape {list(shape)}")
        buf = _buffer(frame)
        need = math.prod(shape) * np.dtype(dtype).itemsize  # exact: no int64 wrap-around
        if buf.nbytes != need:
            raise ProtocolError("bad_request", f"array {name!r} {dtype}{list(shape)} needs {need} bytes, got "
                                               f"{buf.nbytes}")
        if name in arrays:
            raise ProtocolError("bad_request", f"array {name!r} sent twice")
        arrays[name] = np.frombuffer(buf, dtype=dtype).reshape(shape)
    blobs = []
    for spec, frame in zip(blob_specs, frames[1 + len(specs):]):
        data = _buffer(frame).tobytes()
        if not isinstance(spec, dict) or spec.get("nbytes") != len(data):
            raise ProtocolError("bad_request", f"blob descriptor {spec!r} does not match its {len(data)} bytes")
        blobs.append((spec, data))
    return head, arrays, blobs


def frame_blobs(frames: Sequence[Any]) -> list[tuple[dict[str, Any], bytes]]:
    """Camera frames (:class:`~ilcframe.signals.CameraFrame`) as blobs."""
    return [({"kind": "camera_frame", "t": float(f.t), "format": str(f.format), "frame_id": str(f.frame_id)},
             bytes(f.data)) for f in frames]


def seed_json(rng: np.random.Generator) -> dict[str, Any]:
    """The seed of a trial's Generator as it travels: its SeedSequence's entropy, spawn key and pool size."""
    if not isinstance(rng.bit_generator, np.random.PCG64):
        raise ValueError(f"the trial Generator must use PCG64, got {type(rng.bit_generator).__name__}")
    ss = rng.bit_generator.seed_seq
    if not isinstance(ss, np.random.SeedSequence) or not isinstance(ss.entropy, int):
        raise ValueError("the trial Generator must be seeded from a SeedSequence with integer entropy")
    return {"bit_generator": "PCG64", "entropy": int(ss.entropy), "spawn_key": [int(x) for x in ss.spawn_key],
            "pool_size": int(ss.pool_size)}


def rng_from_seed(seed: Any) -> np.random.Generator:
    """The Generator a :func:`seed_json` describes (bit for bit the campaign's)."""
    try:
        if seed["bit_generator"] != "PCG64":
            raise ProtocolError("bad_request", f"seed.bit_generator {seed['bit_generator']!r} (only PCG64)")
        entropy, key, pool = int(seed["entropy"]), tuple(int(x) for x in seed["spawn_key"]), int(seed["pool_size"])
    except (KeyError, TypeError, ValueError):
        need = "bit_generator, entropy, spawn_key, pool_size"
        raise ProtocolError("bad_request", f"seed {seed!r} needs {need}") from None
    if entropy < 0 or any(x < 0 for x in key) or pool < 4:
        raise ProtocolError("bad_request", f"seed {seed!r}: entropy and spawn_key must be >= 0, pool_size >= 4")
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(entropy, spawn_key=key, pool_size=pool)))
