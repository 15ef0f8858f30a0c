"""The plant side of the protocol: serves one experiment's plant over a ZeroMQ ROUTER socket.

One request at a time, in the serving thread (the simulator is single-threaded, and a rig runs one trial at a
time). Per request: check the header (protocol version, token, experiment name, k, seed), decode the arrays,
check them against the plant's limits (:func:`~ilcframe.plant.contract.check_request`) and only then execute. While a
trial runs the server sends a ``heartbeat`` at least every ``heartbeat_s`` (and ``progress`` samples when asked),
so a client tells a busy plant from a dead one; a trial running past ``trial_timeout_s`` is aborted with the
error ``trial_timeout``; an exception inside a trial is answered with the error ``plant_fault`` (an ilcframe error)
or ``internal`` (anything else), and the server goes on serving. Binding to anything but a loopback address
requires a shared token.

Test hook (fault injection): ``$ILCFRAME_PLANT_FAULT`` (or the ``fault`` argument) arms faults at given trials,
``KIND@K[,KIND@K...]``, each fired once, by the first request for trial K that passes the checks. Unset or empty,
nothing is armed and the server behaves as described above; a set hook is logged as a warning at start-up, and a
malformed one is refused (ConfigError). The tests of ``tests/plant/test_plant_faults.py`` arm it; nothing else does.

============================  =================================================================================
``exception@K``               trial K raises RuntimeError at its first sample (the server answers ``internal``)
``silent@K``                  the server process SIGSTOPs itself at trial K's first sample: no heartbeat, no
                              reply, its socket stays open (SIGCONT lets it go on)
``kill@K``                    the server process SIGKILLs itself at trial K's first sample
``slow@K``                    trial K stalls at its first sample, heartbeating, until it is past
                              ``trial_timeout_s`` (the server answers ``trial_timeout``)
``late@K``                    trial K runs, but its result is held back (no reply, no heartbeat); the next request
                              for trial K (the client's retry) first gets that held result, with the first
                              attempt's id and every float signal offset by +1 (taking it would show), then its own
``malformed[:VARIANT]@K``     trial K runs and is answered with a broken result: ``truncated`` (default: the first
                              array frame cut to half), ``frames`` (the last frame missing), ``json`` (the header
                              cut, not JSON), ``kind`` (an unknown message type), ``type`` (``info`` a string),
                              ``fields`` (no ``k``), ``id`` (no ``id``), ``arrays`` (the first array left out)
============================  =================================================================================
"""

from __future__ import annotations

import hmac
import ipaddress
import logging
import os
import signal
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import zmq

from ilcframe.errors import ConfigError, IlcError, PlantRefusedError
from ilcframe.plant.codec import VERSION, ProtocolError, decode, encode, frame_blobs, header_id, rng_from_seed
from ilcframe.plant.contract import SplitExperiment, check_request

log = logging.getLogger(__name__)

#: the environment variable of the test hook (module docstring)
FAULT_ENV = "ILCFRAME_PLANT_FAULT"
#: faults that fire inside the trial, at its first sample
IN_TRIAL_FAULTS = ("exception", "silent", "kill", "slow")
#: faults that act on the trial's reply
REPLY_FAULTS = ("late", "malformed")
MALFORMED_VARIANTS = ("truncated", "frames", "json", "kind", "type", "fields", "id", "arrays")


class _TrialTimeout(Exception):
    pass


@dataclass(frozen=True)
class Fault:
    """One armed fault of the test hook: ``kind`` at trial ``k`` (``variant``: which malformation)."""

    kind: str
    k: int
    variant: str | None = None

    def __str__(self) -> str:
        return f"{self.kind}{':' + self.variant if self.variant else ''}@{self.k}"


def parse_faults(spec: str | None) -> dict[int, Fault]:
    """``"KIND@K[,KIND@K...]"`` -> {K: Fault}; None or blank: none armed. ConfigError naming what is wrong."""
    faults: dict[int, Fault] = {}
    allowed = (f"KIND@K[,KIND@K...], KIND one of {', '.join(IN_TRIAL_FAULTS + REPLY_FAULTS)}, "
               f"malformed:VARIANT with VARIANT one of {', '.join(MALFORMED_VARIANTS)}")
    for item in (spec or "").split(","):
        item = item.strip()
        if not item:
            continue
        what, sep, k_text = item.rpartition("@")
        kind, _, variant = what.partition(":")
        ok = sep and k_text.isdigit() and int(k_text) >= 1 and kind in IN_TRIAL_FAULTS + REPLY_FAULTS
        if ok and variant and (kind != "malformed" or variant not in MALFORMED_VARIANTS):
            ok = False
        if not ok:
            raise ConfigError(FAULT_ENV, f"cannot read the fault {item!r}", allowed)
        k = int(k_text)
        if k in faults:
            raise ConfigError(FAULT_ENV, f"two faults for trial {k} ({faults[k]}, {item})", allowed)
        faults[k] = Fault(kind, k, (variant or "truncated") if kind == "malformed" else None)
    return faults


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class PlantServer:
    """Serve ``experiment.plant`` on tcp://host:port (port 0: a free one, see :attr:`port`).

    ``fault``: the test hook's spec (module docstring); None reads ``$ILCFRAME_PLANT_FAULT``; unset: no fault."""

    def __init__(self, experiment: SplitExperiment, host: str = "127.0.0.1", port: int = 0,
                 token: str | None = None, trial_timeout_s: float = 600.0, heartbeat_s: float = 1.0,
                 fault: str | None = None):
        if not isinstance(experiment, SplitExperiment):
            raise ConfigError("experiment", f"experiment {getattr(experiment, 'name', experiment)!r} does not offer "
                                            "its plant for remote execution (no plant / plant_inputs / evaluate)")
        if not is_loopback(host) and not token:
            raise ConfigError("--token", f"serving on {host!r} (not loopback) requires a shared token",
                              "--token TOKEN or $ILCFRAME_PLANT_TOKEN")
        self.faults = parse_faults(os.environ.get(FAULT_ENV) if fault is None else fault)
        self.experiment, self.token = experiment, token
        self.trial_timeout_s, self.heartbeat_s = trial_timeout_s, heartbeat_s
        self._held: tuple[int, list[Any]] | None = None  # the late@K fault's result, held back: (k, frames)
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
        if self.faults:
            log.warning("test fault hook armed (%s): %s", FAULT_ENV, ", ".join(map(str, self.faults.values())))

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
        self._send_frames(peer, encode(header, arrays, blobs), header.get("type"))

    def _send_frames(self, peer: bytes, frames: list[Any], what: Any) -> None:
        try:
            self.sock.send_multipart([peer, *frames], copy=False)
        except zmq.ZMQError as e:  # EHOSTUNREACH: the client went away; its retry will ask again
            log.warning("reply %s to a client that is gone: %s", what, e)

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
            self._error(peer, rid if rid is not None else header_id(frames), e.reason, e.detail)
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
        fault: Fault | None = None  # the test hook's, taken below once the request passed its checks

        def heartbeat(t: float) -> None:
            nonlocal last
            self._send(peer, {"type": "heartbeat", "id": rid, "k": k, "t": float(t)})
            last = time.monotonic()

        def observe(t: float, sample: Mapping[str, np.ndarray]) -> None:
            nonlocal last, count
            if count == 0 and fault is not None and fault.kind in IN_TRIAL_FAULTS:
                self._fault_in_trial(fault, t0, lambda: heartbeat(t))
            now = time.monotonic()
            if now - t0 > self.trial_timeout_s:
                raise _TrialTimeout(f"trial {k} ran past the plant's limit of {self.trial_timeout_s} s")
            if every and count % every == 0:
                values = {n: np.asarray(v, dtype=float).reshape(-1).tolist() for n, v in sample.items()}
                self._send(peer, {"type": "progress", "id": rid, "k": k, "t": float(t),
                                  "values": _json_floats(values)})
                last = now
            elif now - last >= self.heartbeat_s:
                heartbeat(t)
            count += 1

        check_request(self.experiment.plant, inputs)  # before anything moves
        fault = self.faults.pop(k, None)  # the test hook: fired once, by the first checked request for trial k
        if self._held is not None and self._held[0] == k:  # late@k: the abandoned attempt's reply comes now
            log.warning("test fault hook: the held result of trial %d, sent late", k)
            self._send_frames(peer, self._held[1], "result (late)")
            self._held = None
        log.info("trial %d: executing", k)
        out = self.experiment.plant.execute(inputs, k, rng, observe)
        self.n_trials += 1
        execute_s = time.monotonic() - t0
        log.info("trial %d: done in %.3f s", k, execute_s)
        header = {"type": "result", "id": rid, "k": k, "execute_s": execute_s, "info": out.info}
        blobs = frame_blobs(out.frames)
        if fault is not None and fault.kind == "late":
            log.warning("test fault hook: %s, the result of trial %d is held back", fault, k)
            stale = {n: a + 1.0 if a.dtype.kind == "f" else a for n, a in out.signals.items()}
            self._held = (k, encode(header, stale, blobs))
            return
        frames = encode(header, out.signals, blobs)
        if fault is not None and fault.kind == "malformed":
            log.warning("test fault hook: %s, trial %d answered with a broken result", fault, k)
            frames = _malformed(str(fault.variant), header, out.signals, blobs, frames)
        self._send_frames(peer, frames, "result")

    def _fault_in_trial(self, fault: Fault, t0: float, heartbeat) -> None:
        log.warning("test fault hook: %s fires", fault)
        if fault.kind == "exception":
            raise RuntimeError(f"injected fault {fault} (test hook ${FAULT_ENV})")
        if fault.kind == "silent":  # the whole process stops: no heartbeat, no reply, the socket stays open
            os.kill(os.getpid(), signal.SIGSTOP)
        elif fault.kind == "kill":
            os.kill(os.getpid(), signal.SIGKILL)
        elif fault.kind == "slow":  # a live rig that runs on: heartbeats until it is past trial_timeout_s
            step = min(self.heartbeat_s, self.trial_timeout_s) / 4
            last = time.monotonic()
            while time.monotonic() - t0 <= self.trial_timeout_s:
                time.sleep(step)
                if time.monotonic() - last >= self.heartbeat_s / 2:
                    heartbeat()
                    last = time.monotonic()


def _malformed(variant: str, header: dict[str, Any], arrays: Mapping[str, np.ndarray], blobs,
               frames: list[Any]) -> list[Any]:
    """The test hook's broken result (module docstring) in place of the good ``frames``."""
    if variant == "truncated":
        first = bytes(frames[1])
        return [frames[0], first[:len(first) // 2], *frames[2:]]
    if variant == "frames":
        return frames[:-1]
    if variant == "json":
        text = bytes(frames[0])
        return [text[:len(text) // 2], *frames[1:]]
    if variant == "arrays":
        return encode(header, dict(list(arrays.items())[1:]), blobs)
    changed = dict(header)
    if variant == "kind":
        changed["type"] = "outcome"
    elif variant == "type":
        changed["info"] = "not an object"
    elif variant == "fields":
        del changed["k"]
    elif variant == "id":
        del changed["id"]
    return encode(changed, arrays, blobs)


def _json_floats(values: dict[str, list[float]]) -> dict[str, list[float | None]]:
    """JSON has no NaN: non-finite values of a progress sample travel as null."""
    return {n: [x if np.isfinite(x) else None for x in v] for n, v in values.items()}
