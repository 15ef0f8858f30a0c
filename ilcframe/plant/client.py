"""The campaign side of the protocol: sends a trial request to a plant and waits for its result.

A DEALER socket with poll timeouts. The plant sends a heartbeat at least every second while a trial runs; if
nothing arrives for ``timeout_s`` the plant is taken as lost (it died, hung or the link broke): the socket is
dropped and, up to ``retries`` times, the same request is sent again on a fresh one (the trial seed travels with it,
so a retried trial is the same trial). Replies carry the request's id; a late reply to an abandoned attempt is
ignored. Refusals are not retried: they are the plant's answer.
"""

from __future__ import annotations

import itertools
import logging
import os
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
import zmq

from ilcframe.errors import PlantError, PlantLostError, PlantRefusedError
from ilcframe.plant.codec import ProtocolError, decode, encode
from ilcframe.plant.contract import Observer, PlantOutput
from ilcframe.plant.link import PlantLink, parse_address
from ilcframe.signals import CameraFrame

log = logging.getLogger(__name__)

#: errors after which the plant has not moved and a request makes no sense to repeat
REFUSALS = ("inputs", "dtype", "shape", "non_finite", "limit", "reference", "unauthorized", "version",
            "experiment", "bad_request")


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
        return head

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
                reply = self._await(self._socket(), frames, rid, observe)
            except PlantLostError as e:
                self._drop()  # a fresh socket drops whatever the old one still queued
                log.warning("%s, attempt %d of %d: %s", what, attempt + 1, self.link.retries + 1, e)
                continue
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

    def _await(self, sock: zmq.Socket, frames, rid: str, observe: Observer | None):
        try:
            sock.send_multipart(frames, copy=False, flags=zmq.NOBLOCK)
        except zmq.Again:
            raise PlantLostError("the request could not be queued (no connection)") from None
        deadline = time.monotonic() + self.link.timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or not sock.poll(int(left * 1000) + 1, zmq.POLLIN):
                if time.monotonic() >= deadline:
                    raise PlantLostError(f"no message for {self.link.timeout_s} s")
                continue
            try:
                head, arrays, blobs = decode(sock.recv_multipart(copy=False))
            except ProtocolError as e:
                raise PlantError(f"the plant at {self.endpoint} sent a malformed message: {e}") from None
            if head.get("id") != rid:
                continue  # a late reply to an abandoned attempt
            deadline = time.monotonic() + self.link.timeout_s
            kind = head.get("type")
            if kind == "heartbeat":
                continue
            if kind == "progress":
                if observe is not None:
                    values = {n: np.array([np.nan if x is None else x for x in v], dtype=float)
                              for n, v in (head.get("values") or {}).items()}
                    observe(float(head.get("t", 0.0)), values)
                continue
            return head, arrays, blobs
