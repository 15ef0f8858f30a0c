"""The campaign side of the protocol: sends a trial request to a plant and waits for its result.

A DEALER socket with poll timeouts. The plant sends a heartbeat at least every second while a trial runs; if
nothing arrives for ``timeout_s`` the plant is taken as lost (it died, hung or the link broke): the socket is
dropped and, up to ``retries`` times, the same request is sent again on a fresh one (the trial seed travels with it,
so a retried trial is the same trial). Each attempt has its own request id and every reply repeats it: a late reply
to an abandoned attempt is ignored (and logged), never taken as a later attempt's answer. A plant that keeps
heartbeating past its own ``trial_timeout_s`` (from its ``hello``) plus ``timeout_s`` is given up on too.

Refusals are not retried: they are the plant's answer; nor are the plant's failures (``trial_timeout``,
``plant_fault``, ``internal``: :class:`~ilcframe.errors.PlantError`). A reply that does not follow the protocol (not
JSON, frames or bytes missing, a field missing or of the wrong type, an unknown message type) raises
:class:`PlantReplyError` naming what was wrong; its socket is dropped.
"""

from __future__ import annotations

import itertools
import logging
import math
import os
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
import zmq

from ilcframe.errors import PlantError, PlantLostError, PlantRefusedError, PlantReplyError
from ilcframe.plant.codec import ProtocolError, decode, encode, header_id
from ilcframe.plant.contract import Observer, PlantOutput
from ilcframe.plant.link import PlantLink, parse_address
from ilcframe.signals import CameraFrame

log = logging.getLogger(__name__)

#: errors after which the plant has not moved and a request makes no sense to repeat
REFUSALS = ("inputs", "dtype", "shape", "non_finite", "limit", "reference", "unauthorized", "version",
            "experiment", "bad_request")


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


class PlantClient:
    def __init__(self, link: PlantLink, experiment: str):
        host, port = parse_address(link.remote)
        self.endpoint = f"tcp://{host}:{port}"
        self.link, self.experiment = link, experiment
        self.ctx = zmq.Context()
        self.sock: zmq.Socket | None = None
        self._ids = itertools.count(1)
        self._session = os.urandom(4).hex()
        self.last_execute_s: float | None = None
        self.trial_timeout_s: float | None = None  # the plant's own limit, from its hello
        self.n_ignored = 0  # late replies to abandoned attempts, ignored

    def close(self) -> None:
        self._drop()
        self.ctx.term()

    def _drop(self) -> None:
        if self.sock is not None:
            self.sock.close(0)
            self.sock = None

    def _socket(self) -> zmq.Socket:
        if self.sock is None:
            self.sock = self.ctx.socket(zmq.DEALER)
            self.sock.setsockopt(zmq.LINGER, 0)
            self.sock.connect(self.endpoint)
        return self.sock

    def hello(self) -> dict[str, Any]:
        """The plant's description (versions, inputs with limits, heartbeat); raises if it does not answer."""
        head, _, _ = self._exchange({"type": "hello"}, None, None)
        bad = self._bad_hello(head)
        if bad:
            self._drop()
            raise PlantReplyError(self.endpoint, "hello", bad)
        limit = head.get("trial_timeout_s")
        self.trial_timeout_s = float(limit) if _number(limit) and limit > 0 else None
        return head

    @staticmethod
    def _bad_hello(head: Mapping[str, Any]) -> str | None:
        inputs = head.get("inputs")
        if not isinstance(inputs, dict):
            return f"'inputs' must be an object (name -> {{shape, dtype, lo, hi, unit}}), got {inputs!r:.80}"
        for name, spec in inputs.items():
            shape = spec.get("shape") if isinstance(spec, dict) else None
            if not isinstance(shape, list) or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                                                      for s in shape):
                return f"input {name!r}: needs 'shape', a list of integers >= 0, got {spec!r:.80}"
        if not isinstance(head.get("versions"), list):
            return f"'versions' must be a list, got {head.get('versions')!r:.80}"
        for key in ("heartbeat_s", "trial_timeout_s"):
            if key in head and not (_number(head[key]) and head[key] > 0):
                return f"{key!r} must be a number of seconds > 0, got {head[key]!r:.80}"
        return None

    def run_trial(self, k: int, seed: Mapping[str, Any], inputs: Mapping[str, np.ndarray],
                  observe: Observer | None = None, progress_every: int = 0) -> PlantOutput:
        """Trial k on the plant; retried after a lost plant, refused requests raise PlantRefusedError."""
        header = {"type": "trial", "k": int(k), "seed": dict(seed), "progress_every": int(progress_every)}
        head, arrays, blobs = self._exchange(header, inputs, observe)
        frames = [CameraFrame(t=float(m["t"]), data=data, format=str(m.get("format", "jpeg")),
                              frame_id=str(m.get("frame_id", "camera"))) for m, data in blobs]
        self.last_execute_s = head.get("execute_s")  # the plant's own time for the trial (for the overhead)
        return PlantOutput(signals=dict(arrays), frames=frames, info=dict(head.get("info") or {}))

    def _exchange(self, header: dict[str, Any], arrays, observe: Observer | None):
        what = f"trial {header['k']}" if header["type"] == "trial" else "hello"
        for attempt in range(self.link.retries + 1):
            rid = f"{self._session}-{next(self._ids)}"
            frames = encode({**header, "id": rid, "experiment": self.experiment, "token": self.link.token}, arrays)
            try:
                reply = self._await(self._socket(), frames, rid, what, header.get("k"), observe)
            except PlantLostError as e:
                self._drop()  # a fresh socket drops whatever the old one still queued
                log.warning("%s, attempt %d of %d: %s", what, attempt + 1, self.link.retries + 1, e)
                continue
            except PlantError:
                self._drop()  # a malformed reply, or a plant running on past its limit: nothing more from it
                raise
            head = reply[0]
            if head.get("type") == "error":
                reason, detail = str(head.get("reason")), str(head.get("detail"))
                if reason in REFUSALS:
                    raise PlantRefusedError(reason, detail)
                raise PlantError(f"the plant at {self.endpoint} failed {what} ({reason}): {detail}")
            return reply
        raise PlantLostError(
            f"the plant at {self.endpoint} did not answer {what} within plant.timeout_s={self.link.timeout_s} s "
            f"({self.link.retries + 1} attempt(s)); the trial is not committed. Restart the rig server and "
            "continue with `python -m ilcframe resume=<run_dir>`")

    def _await(self, sock: zmq.Socket, frames, rid: str, what: str, k: int | None, observe: Observer | None):
        """The final reply (result / hello / error) to request ``rid``; heartbeats and progress on the way."""
        try:
            sock.send_multipart(frames, copy=False, flags=zmq.NOBLOCK)
        except zmq.Again:
            raise PlantLostError("the request could not be queued (no connection)") from None
        sent = time.monotonic()
        deadline = sent + self.link.timeout_s
        # a plant that heartbeats for ever: given up on after its own trial limit plus timeout_s
        hard = sent + self.trial_timeout_s + self.link.timeout_s if self.trial_timeout_s and k else math.inf
        final = "result" if k is not None else "hello"
        while True:
            left = min(deadline, hard) - time.monotonic()
            if left <= 0 or not sock.poll(int(left * 1000) + 1, zmq.POLLIN):
                now = time.monotonic()
                if now >= hard:
                    raise PlantError(
                        f"the plant at {self.endpoint} kept {what} running for {now - sent:.1f} s, past its own "
                        f"trial_timeout_s={self.trial_timeout_s} s plus plant.timeout_s={self.link.timeout_s} s, "
                        "without a result; the trial is not committed. Check the rig and continue with "
                        "`python -m ilcframe resume=<run_dir>`")
                if now >= deadline:
                    raise PlantLostError(f"no message for {self.link.timeout_s} s")
                continue
            message = sock.recv_multipart(copy=False)
            try:
                head, arrays, blobs = decode(message)
            except ProtocolError as e:
                stale = header_id(message)
                if isinstance(stale, str) and stale != rid:
                    self._ignore(what, stale, rid)
                    continue
                raise PlantReplyError(self.endpoint, what, e.detail) from None
            kind, mid = head.get("type"), head.get("id")
            if mid is None and kind == "error":
                mid = rid  # an error about a request the plant could not read: ours, the only one on this socket
            if not isinstance(mid, str):
                raise PlantReplyError(self.endpoint, what, f"a {kind!r} message without an id (a string), got "
                                                           f"{mid!r:.40}")
            if mid != rid:
                self._ignore(what, mid, rid)
                continue
            problem = _bad_reply(head, kind, final, k, blobs)
            if problem:
                raise PlantReplyError(self.endpoint, what, problem)
            deadline = time.monotonic() + self.link.timeout_s
            if kind == "heartbeat":
                continue
            if kind == "progress":
                if observe is not None:
                    values = {n: np.array([np.nan if x is None else x for x in v], dtype=float)
                              for n, v in head["values"].items()}
                    observe(float(head["t"]), values)
                continue
            return head, arrays, blobs

    def _ignore(self, what: str, stale: str, rid: str) -> None:
        self.n_ignored += 1
        log.warning("%s: ignored a late reply (id %s) to an abandoned attempt; waiting for id %s", what, stale, rid)


def _bad_reply(head: Mapping[str, Any], kind: Any, final: str, k: int | None, blobs) -> str | None:
    """What is wrong with a reply of ours (None: nothing): its type and the fields the campaign reads."""
    allowed = ("heartbeat", "progress", final, "error") if k is not None else (final, "error")
    if kind not in allowed:
        return f"a message of type {kind!r} (expected {', '.join(allowed)})"
    if kind == "error":
        for key in ("reason", "detail"):
            if not isinstance(head.get(key), str):
                return f"an error without {key!r} (a string), got {head.get(key)!r:.80}"
    elif kind == "progress":
        values = head.get("values")
        if not _number(head.get("t")):
            return f"a progress message whose 't' is not a number: {head.get('t')!r:.40}"
        if not isinstance(values, dict) or not all(
                isinstance(v, list) and all(x is None or _number(x) for x in v) for v in values.values()):
            return "a progress message whose 'values' is not an object of lists of numbers (or null)"
    elif kind == "result":
        got = head.get("k")
        if "k" not in head or isinstance(got, bool) or not isinstance(got, int):
            return f"a result without 'k' (an integer), got {got!r:.40}"
        if got != k:
            return f"the result of trial {got} to the request for trial {k}"
        if not (_number(head.get("execute_s")) and head["execute_s"] >= 0):
            return f"a result whose 'execute_s' is not a number of seconds: {head.get('execute_s')!r:.40}"
        if not isinstance(head.get("info", {}), (dict, type(None))):
            return f"a result whose 'info' is not an object: {head.get('info')!r:.60}"
        for i, (meta, _) in enumerate(blobs):
            if not _number(meta.get("t")) or not isinstance(meta.get("format", ""), str) \
                    or not isinstance(meta.get("frame_id", ""), str):
                return f"blob {i} (a camera frame) needs 't' (a number), 'format' and 'frame_id' (strings): " \
                       f"{meta!r:.80}"
    return None
