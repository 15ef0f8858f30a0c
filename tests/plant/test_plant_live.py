"""campaign.live=true: a WebSocket client (Foxglove's protocol, subprotocol foxglove.sdk.v1) connected during a
short campaign is advertised the log topics and receives the running trial's samples and the trial summaries."""

from __future__ import annotations

import json
import struct
import threading
import time

import pytest
from _support import compose_config

from ilcframe.runner.manager import TrialManager


def _watch(port: int, got: dict, stop: threading.Event) -> None:
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], open_timeout=20) as ws:
        got["connected"] = True
        subs: dict[int, str] = {}
        deadline = time.monotonic() + 120
        while not stop.is_set() and time.monotonic() < deadline:
            try:
                msg = ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            except ConnectionClosed:  # the campaign ended and closed the server
                return
            if isinstance(msg, str):
                op = json.loads(msg)
                if op.get("op") == "advertise":
                    new = []
                    for ch in op["channels"]:
                        got["advertised"][ch["topic"]] = ch["schemaName"]
                        sid = len(subs) + 1
                        subs[sid] = ch["topic"]
                        new.append({"id": sid, "channelId": ch["id"]})
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
            elif msg[0] == 1:  # messageData: opcode, subscription id (u32), log time (u64), payload
                sid, _ = struct.unpack_from("<IQ", msg, 1)
                got["messages"].setdefault(subs[sid], []).append(json.loads(msg[13:]))


def test_live_view_streams_a_running_campaign(tmp_path, finger_args):
    cfg = compose_config([*finger_args, "campaign.n_trials=6", "campaign.live=true", "campaign.live_port=0",
                          "campaign.live_decimation=10"])
    manager = TrialManager.start(tmp_path / "run", cfg)
    port = manager.experiment.view.port
    got: dict = {"advertised": {}, "messages": {}}
    stop = threading.Event()
    watcher = threading.Thread(target=_watch, args=(port, got, stop), daemon=True)
    watcher.start()
    deadline = time.monotonic() + 30
    while not got.get("connected") or "/trial/summary" not in got["advertised"]:
        assert time.monotonic() < deadline, "no advertise from the live server"
        time.sleep(0.05)
    time.sleep(0.5)  # let the subscription land before trial 1
    assert manager.run().status == "done"
    deadline = time.monotonic() + 20
    while len(got["messages"].get("/trial/summary", [])) < 6 and time.monotonic() < deadline:
        time.sleep(0.05)
    stop.set()
    watcher.join(timeout=10)

    adv = got["advertised"]
    assert adv["/trial/summary"] == "ilcframe.TrialSummary" and adv["/trial/live"] == "ilcframe.TrialLive"
    assert adv["/camera/image"] == "foxglove.CompressedImage"
    for name in ("desired", "measured", "command", "actual", "feedforward", "error"):  # log topics, log schema
        assert adv[f"/signals/{name}"] == "ilcframe.SignalSample"
    msgs = got["messages"]
    summaries = msgs["/trial/summary"]
    assert [m["k"] for m in summaries] == [1, 2, 3, 4, 5, 6]
    ledger = [json.loads(line) for line in (tmp_path / "run" / "ledger.jsonl").read_text().splitlines()]
    assert [m["metrics"] for m in summaries] == [e["metrics"] for e in ledger]
    # streamed while the trial ran: 401 samples, every 10th. The signal channels are advertised with trial 1's first
    # sample and a trial takes ~0.1 s, so on a loaded machine the client's subscription may land a trial or two
    # late; from the first trial it sees on, it sees every sample, and it sees trials 5 and 6 whole.
    every = pytest.approx([0.05 * i for i in range(41)], abs=1e-12)
    seen = [[m["t"] for m in msgs["/signals/measured"] if m["k"] == k] for k in range(2, 7)]
    first = next(i for i, ts in enumerate(seen) if ts)
    assert first <= 3 and all(ts == every for ts in seen[first + 1:]), seen
    states = [(m["k"], m["state"]) for m in msgs["/trial/live"]]
    assert states[:2] == [(1, "running"), (1, "done")]
