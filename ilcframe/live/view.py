"""A Foxglove WebSocket server streaming a running campaign (``campaign.live=true``; the ``foxglove-sdk`` package).

Open Foxglove, "Open connection", ``ws://localhost:8765`` (``campaign.live_port``). Topics and schemas are those of
the trial logs (``ilcframe.recording.mcap_schemas``), so a layout made for the MCAP logs works live:

    /signals/<name>   ilcframe.SignalSample {t, value, k}: while trial k runs, every ``live_decimation``-th sample of
                      the signals its plant reports (finger: desired, measured, command; whole-arm: theta,
                      pose_true, command); when it ends, the other signals of its record, decimated alike
    /camera/image     foxglove.CompressedImage: the trial's camera frames, when the trial ends
    /trial/summary    ilcframe.TrialSummary {k, status, metrics, info}: the trial's metrics
    /trial/live       {k, state: "running" | "done", t}: which trial is in flight

Log times are wall-clock nanoseconds (a live view's time axis); each message also carries the trial time ``t``.
Non-finite values are sent as null. A client sees a channel once it is advertised and it has subscribed: the
signal channels appear with trial 1's first sample, so a client connected before the campaign may miss a few of
them; from trial 2 on it gets every one. Publishing costs nothing when no client is subscribed to a channel.
"""

from __future__ import annotations

import base64
import logging
import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from ilcframe.config.campaign import CampaignConfig
from ilcframe.errors import ConfigError
from ilcframe.experiment import Experiment, Memory
from ilcframe.plant.contract import Observer, SplitExperiment, run_split_trial
from ilcframe.recording import mcap_schemas as S
from ilcframe.signals import TrialRecord

log = logging.getLogger(__name__)

TOPIC_LIVE = "/trial/live"
_LIVE_SCHEMA = {"title": "ilcframe.TrialLive", "type": "object",
                "properties": {"k": {"type": "integer"}, "state": {"type": "string", "enum": ["running", "done"]},
                               "t": {"type": ["number", "null"]}}, "required": ["k", "state"]}


def _clean(values) -> list[float | None]:
    return [x if math.isfinite(x) else None for x in np.asarray(values, dtype=float).reshape(-1).tolist()]


class LiveView:
    """The WebSocket server and its channels (one private foxglove Context, so nothing leaks to other sinks)."""

    def __init__(self, name: str, host: str = "127.0.0.1", port: int = 8765, decimation: int = 5):
        try:
            import foxglove
        except ImportError:
            raise ConfigError("campaign.live", "the live view needs the foxglove-sdk package",
                              "pip install 'ilcframe[rig]'") from None
        self._fg = foxglove
        self.decimation = decimation
        self.ctx = foxglove.Context()
        try:
            self.server = foxglove.start_server(name=f"ilcframe {name}", host=host, port=port, context=self.ctx)
        except Exception as e:  # the SDK raises its own error types for a busy port
            raise ConfigError("campaign.live_port", f"cannot start the live view on {host}:{port}: {e}",
                              "a free port, or 0 for any") from None
        self.port = int(self.server.port)
        self._channels: dict[str, Any] = {}
        self.summary = self._channel(S.TOPIC_SUMMARY, S.SCHEMA_SUMMARY, S.schema_bytes(S.SCHEMA_SUMMARY))
        self.live = self._channel(TOPIC_LIVE, "ilcframe.TrialLive", S.dumps(_LIVE_SCHEMA).encode())
        self.image = self._channel(S.TOPIC_IMAGE, S.SCHEMA_IMAGE, S.schema_bytes(S.SCHEMA_IMAGE))
        log.info("live view: ws://%s:%d", host, self.port)

    def _channel(self, topic: str, schema_name: str, schema: bytes):
        ch = self._channels.get(topic)
        if ch is None:
            ch = self._fg.Channel(topic, schema=self._fg.Schema(name=schema_name, encoding="jsonschema", data=schema),
                                  message_encoding="json", context=self.ctx)
            self._channels[topic] = ch
        return ch

    def _signal(self, name: str):
        return self._channel(S.signal_topic(name), S.SCHEMA_SAMPLE, S.schema_bytes(S.SCHEMA_SAMPLE))

    def topics(self) -> list[str]:
        return sorted(self._channels)

    def _log(self, ch, msg: Mapping[str, Any]) -> None:
        ch.log(S.dumps(msg).encode(), log_time=time.time_ns())

    def trial_started(self, k: int) -> None:
        self._log(self.live, {"k": k, "state": "running", "t": None})

    def sample(self, k: int, t: float, values: Mapping[str, np.ndarray]) -> None:
        for name, v in values.items():
            self._log(self._signal(name), {"t": float(t), "value": _clean(v), "k": k})

    def trial_finished(self, k: int, record: TrialRecord, streamed: set[str]) -> None:
        step = self.decimation
        for name, arr in record.signals.items():
            if name in streamed:
                continue
            ch = self._signal(name)
            a = np.asarray(arr, dtype=float)
            for i in range(0, a.shape[0], step):
                self._log(ch, {"t": float(record.t[i]), "value": _clean(a[i]), "k": k})
        for f in record.frames:
            sec, nsec = divmod(time.time_ns(), 1_000_000_000)
            self._log(self.image, {"timestamp": {"sec": sec, "nsec": nsec}, "frame_id": f.frame_id,
                                   "data": base64.b64encode(bytes(f.data)).decode("ascii"), "format": f.format,
                                   "t": float(f.t)})
        metrics, bits = S.encode_float_map(record.metrics)
        summary = {"k": k, "status": record.status, "metrics": metrics, "info": S.encode_free(record.info, "info")}
        if bits:
            summary["metrics_nonfinite"] = bits
        self._log(self.summary, summary)
        self._log(self.live, {"k": k, "state": "done", "t": float(record.t[-1]) if record.t.size else None})

    def close(self) -> None:
        self.server.stop()


class LiveExperiment:
    """The campaign's experiment, its trials streamed to a :class:`LiveView` (same numbers, same order)."""

    def __init__(self, inner: Experiment, view: LiveView):
        self.inner, self.view = inner, view
        self.name, self.metrics = inner.name, inner.metrics
        self.primary_metric, self.learner = inner.primary_metric, inner.learner

    def run_trial(self, memory: Memory, k: int, rng: np.random.Generator) -> TrialRecord:
        view, every = self.view, self.view.decimation
        streamed: set[str] = set()
        count = 0

        def observe(t: float, values: Mapping[str, np.ndarray]) -> None:
            nonlocal count
            # a remote plant already sends every `every`-th sample; a local one reports them all
            if remote or count % every == 0:
                streamed.update(values)
                view.sample(k, t, values)
            count += 1

        remote = hasattr(self.inner, "run_trial_observed")
        view.trial_started(k)
        record = run_observed(self.inner, memory, k, rng, observe, every)
        view.trial_finished(k, record, streamed)
        return record

    def close(self) -> None:
        try:
            getattr(self.inner, "close", lambda: None)()
        finally:
            self.view.close()


def run_observed(exp: Experiment, memory: Memory, k: int, rng: np.random.Generator,
                 observe: Observer, every: int) -> TrialRecord:
    """Trial k with ``observe`` called on the plant's samples where the experiment offers them (a remote plant
    streams every ``every``-th one); an experiment without a split plant runs as usual."""
    observed = getattr(exp, "run_trial_observed", None)
    if observed is not None:
        return observed(memory, k, rng, observe, every)
    if isinstance(exp, SplitExperiment):
        return run_split_trial(exp, memory, k, rng, observe)
    return exp.run_trial(memory, k, rng)


def live_experiment(exp: Experiment, camp: CampaignConfig) -> LiveExperiment:
    view = LiveView(exp.name, "127.0.0.1", camp.live_port, camp.live_decimation)
    return LiveExperiment(exp, view)
