"""The plant side of the protocol: serves one experiment's plant over a ZeroMQ ROUTER socket.

One request at a time, in the serving thread (the simulator is single-threaded, and a rig runs one trial at a
time). Per request: check the header (protocol version, token, experiment name, k, seed), decode the arrays,
check them against the plant's limits (:func:`~ilcframe.plant.contract.check_request`) and only then execute. While a
trial runs the server sends a ``heartbeat`` at least every ``heartbeat_s`` (and ``progress`` samples when asked),
so a client tells a busy plant from a dead one; a trial running past ``trial_timeout_s`` is aborted with the
error ``trial_timeout``. Binding to anything but a loopback address requires a shared token.
"""

from __future__ import annotations

import hmac
import ipaddress
import json
import logging
import threading
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
import zmq

from ilcframe.errors import ConfigError, IlcError, PlantRefusedError
from ilcframe.plant.codec import VERSION, ProtocolError, decode, encode, frame_blobs, rng_from_seed
from ilcframe.plant.contract import SplitExperiment, check_request

log = logging.getLogger(__name__)


class _TrialTimeout(Exception):
    pass


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class PlantServer:
    """Serve ``experiment.plant`` on tcp://host:port (port 0: a free one, see :attr:`port`)."""

    def __init__(self, experiment: SplitExperiment, host: str = "127.0.0.1", port: int = 0,
                 token: str | None = None, trial_timeout_s: float = 600.0, heartbeat_s: float = 1.0):
        if not isinstance(experiment, SplitExperiment):
            raise ConfigError("experiment", f"experiment {getattr(experiment, 'name', experiment)!r} does not offer "
                                            "its plant for remote execution (no plant / plant_inputs / evaluate)")
        if not is_loopback(host) and not token:
            raise ConfigError("--token", f"serving on {host!r} (not loopback) requires a shared token",
                              "--token TOKEN or $ILCFRAME_PLANT_TOKEN")
        self.experiment, self.token = experiment, token
        self.trial_timeout_s, self.heartbeat_s = trial_timeout_s, heartbeat_s
        self.ctx = zmq.Context()
        self.sock = self.ctx.socket(zmq.ROUTER)
        self.sock.setsockopt(zmq.LINGER, 0)
        self.sock.setsockopt(zmq.ROUTER_MANDATORY, 1)  # a reply to a vanished client fails instead of queueing
        try:
            if port == 0:
                self.port = self.sock.bind_to_random_port(f"tcp://{host}")
            else:
                self.sock.bind(f"tcp://{host}:{port}")
                self.port = port
        except zmq.ZMQError as e:
            self.close()
            raise ConfigError("--port", f"cannot listen on {host}:{port}: {e}") from None
        self.host = host
        self.n_trials = 0

    def close(self) -> None:
        self.sock.close(0)
        self.ctx.term()

    # ------------------------------------------------------------------ loop
    def serve(self, stop: threading.Event | None = None, poll_ms: int = 100) -> None:
        """Answer requests until ``stop`` is set (checked every ``poll_ms``)."""
        poller = zmq.Poller()
        poller.register(self.sock, zmq.POLLIN)
        while stop is None or not stop.is_set():
            if not poller.poll(poll_ms):
                continue
            frames = self.sock.recv_multipart(copy=False)
            self._handle(frames[0].bytes, frames[1:])

    def _send(self, peer: bytes, header: Mapping[str, Any], arrays=None, blobs=()) -> None:
        try:
            self.sock.send_multipart([peer, *encode(header, arrays, blobs)], copy=False)
        except zmq.ZMQError as e:  # EHOSTUNREACH: the client went away; its retry will ask again
            log.warning("reply %s to a client that is gone: %s", header.get("type"), e)

    def _error(self, peer: bytes, rid: Any, reason: str, detail: str) -> None:
        log.warning("request %s refused (%s): %s", rid, reason, detail)
        self._send(peer, {"type": "error", "id": rid, "reason": reason, "detail": detail})

    def _handle(self, peer: bytes, frames) -> None:
        rid = None
        try:
            head, arrays, _ = decode(frames)
            rid = head.get("id")
            self._authorise(head)
            kind = head.get("type")
            if kind == "hello":
                self._send(peer, self._hello(rid))
            elif kind == "trial":
                self._trial(peer, rid, head, dict(arrays))
            else:
                raise ProtocolError("bad_request", f"unknown message type {kind!r} (hello, trial)")
        except ProtocolError as e:
            self._error(peer, rid if rid is not None else _request_id(frames), e.reason, e.detail)
        except PlantRefusedError as e:
            self._error(peer, rid, e.reason, e.detail)
        except _TrialTimeout as e:
            self._error(peer, rid, "trial_timeout", str(e))
        except IlcError as e:
            self._error(peer, rid, "plant_fault", str(e))
        except Exception as e:  # the server must outlive one broken trial; the client gets the reason
            log.exception("request %s failed", rid)
            self._error(peer, rid, "internal", f"{type(e).__name__}: {e}")

    def _authorise(self, head: Mapping[str, Any]) -> None:
        if self.token is not None:
            given = head.get("token")
            if not isinstance(given, str) or not hmac.compare_digest(given.encode(), self.token.encode()):
                raise ProtocolError("unauthorized", "missing or wrong token (plant.token)")
        name = head.get("experiment")
        if name != self.experiment.name:
            raise ProtocolError("experiment", f"this plant serves experiment {self.experiment.name!r}, the request "
                                              f"is for {name!r}")

    def _hello(self, rid: Any) -> dict[str, Any]:
        specs = self.experiment.plant.input_specs()
        return {"type": "hello", "id": rid, "experiment": self.experiment.name, "versions": [VERSION],
                "heartbeat_s": self.heartbeat_s, "trial_timeout_s": self.trial_timeout_s,
                "inputs": {name: s.as_json() for name, s in specs.items()}}

    def _trial(self, peer: bytes, rid: Any, head: Mapping[str, Any], inputs: dict[str, np.ndarray]) -> None:
        k = head.get("k")
        if isinstance(k, bool) or not isinstance(k, int) or k < 1:
            raise ProtocolError("bad_request", f"k must be an integer >= 1, got {k!r}")
        rng = rng_from_seed(head.get("seed"))
        every = head.get("progress_every", 0)
        if isinstance(every, bool) or not isinstance(every, int) or every < 0:
            raise ProtocolError("bad_request", f"progress_every must be an integer >= 0, got {every!r}")
        t0 = last = time.monotonic()
        count = 0

        def observe(t: float, sample: Mapping[str, np.ndarray]) -> None:
            nonlocal last, count
            now = time.monotonic()
            if now - t0 > self.trial_timeout_s:
                raise _TrialTimeout(f"trial {k} ran past the plant's limit of {self.trial_timeout_s} s")
            if every and count % every == 0:
                values = {n: np.asarray(v, dtype=float).reshape(-1).tolist() for n, v in sample.items()}
                self._send(peer, {"type": "progress", "id": rid, "k": k, "t": float(t),
                                  "values": _json_floats(values)})
                last = now
            elif now - last >= self.heartbeat_s:
                self._send(peer, {"type": "heartbeat", "id": rid, "k": k, "t": float(t)})
                last = now
            count += 1

        check_request(self.experiment.plant, inputs)  # before anything moves
        log.info("trial %d: executing", k)
        out = self.experiment.plant.execute(inputs, k, rng, observe)
        self.n_trials += 1
        execute_s = time.monotonic() - t0
        log.info("trial %d: done in %.3f s", k, execute_s)
        self._send(peer, {"type": "result", "id": rid, "k": k, "execute_s": execute_s, "info": out.info},
                   out.signals, frame_blobs(out.frames))


def _request_id(frames) -> Any:
    """The id of a request that failed to decode, if its header is JSON at all (so the client can match the error)."""
    try:
        head = json.loads(frames[0].bytes)
        return head.get("id") if isinstance(head, dict) else None
    except (IndexError, ValueError, AttributeError):
        return None


def _json_floats(values: dict[str, list[float]]) -> dict[str, list[float | None]]:
    """JSON has no NaN: non-finite values of a progress sample travel as null."""
    return {n: [x if np.isfinite(x) else None for x in v] for n, v in values.items()}
