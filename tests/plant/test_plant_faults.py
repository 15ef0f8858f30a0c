"""Plant faults, each injected at a known trial by the server's test hook (``$ILCFRAME_PLANT_FAULT``, see
ilcframe/plant/server.py), so nothing depends on where a kill lands or on how long a trial takes.

For each fault the campaign (``python -m ilcframe ... plant.remote=...`` in a subprocess) must end or retry as
docs/plant_protocol.md says, and exit within its bound, asserted with the subprocess's timeout:

    bound = plant.timeout_s * (plant.retries + 1) [+ the server's trial_timeout_s, for slow@K] + MARGIN_S

where MARGIN_S covers the process's start-up (Python, Hydra, building the experiment: about 4 s on an idle 2-core
machine) and the trials before the fault. Nothing of the faulty trial may be committed (no ledger line, no log, no
memory step), and the run continued after the plant is back must equal an uninterrupted in-process run bit for bit
(ledger metrics, log sha256s, memory arrays: ``assert_runs_identical``).
"""

from __future__ import annotations

import json
import signal
import threading
from pathlib import Path

import numpy as np
import pytest
import zmq
from _support import ROOT, assert_runs_identical, compose_config, ledger_entries, run_cli

from ilcframe.errors import ConfigError, PlantError, PlantLostError, PlantReplyError
from ilcframe.plant.client import PlantClient, PlantLink
from ilcframe.plant.codec import encode, seed_json
from ilcframe.plant.remote import RemoteExperiment
from ilcframe.plant.server import FAULT_ENV, PlantServer, parse_faults
from ilcframe.runner.manager import TrialManager
from ilcframe.runner.resume import resume_config
from ilcframe.runner.seeding import trial_rng

pytestmark = pytest.mark.slow  # campaigns against faulty servers; the fast tier skips it

N = 4
ARGS = ["experiment=finger", "campaign.progress=false", f"campaign.n_trials={N}"]
TIMEOUT_S = 2.0
MARGIN_S = 15.0


@pytest.fixture(scope="module")
def straight(tmp_path_factory) -> Path:
    """The uninterrupted in-process run every faulty run must end equal to."""
    run = tmp_path_factory.mktemp("straight") / "run"
    assert TrialManager.start(run, compose_config(ARGS)).run().status == "done"
    return run


def campaign(run: Path, port: int, retries: int, bound_s: float):
    """The campaign against 127.0.0.1:port in a subprocess; it must exit within ``bound_s`` (else TimeoutExpired)."""
    return run_cli([*ARGS, f"plant.remote=127.0.0.1:{port}", f"plant.timeout_s={TIMEOUT_S}",
                    f"plant.retries={retries}", f"hydra.run.dir={run}"], cwd=ROOT, timeout=bound_s)


def resume(run: Path, port: int, retries: int = 0) -> None:
    """Continue the run against the plant at ``port`` (in process); it must complete."""
    container = resume_config(run, [f"plant.remote=127.0.0.1:{port}", f"plant.timeout_s={TIMEOUT_S}",
                                    f"plant.retries={retries}"])
    result = TrialManager.open(run, container).run()
    assert result.status == "done", result.message
    assert "plant_error" not in json.loads((run / "run.json").read_text())


def assert_stopped_uncommitted(p, run: Path, k: int, error: str, *words: str) -> dict:
    """The campaign stopped at trial k (exit 3, one message, no traceback), trials 1..k-1 committed, nothing of k."""
    assert p.returncode == 3, p.stderr[-3000:]
    assert "Traceback" not in p.stderr, p.stderr[-3000:]
    info = json.loads((run / "run.json").read_text())
    assert info["status"] == "stopped" and info["plant_error"]["k"] == k, info
    assert info["plant_error"]["error"] == error, info["plant_error"]
    for w in words:
        assert w in info["plant_error"]["message"], (w, info["plant_error"]["message"])
    assert [e["k"] for e in ledger_entries(run)] == list(range(1, k))
    assert sorted(p.name for p in (run / "logs").iterdir()) == [f"trial_{i:06d}.mcap" for i in range(1, k)]
    assert sorted(p.name for p in (run / "memory").iterdir() if p.is_dir()) == [f"{i:06d}" for i in range(k)]
    assert (run / "memory" / "last").read_text().strip() == f"{k - 1:06d}"
    return info


# ---------------------------------------------------------------- the faults, end to end
def test_silent_server_stopped_mid_trial_is_given_up_on_then_resumed(tmp_path, rig_process, straight):
    """silent@3: the server SIGSTOPs itself at trial 3's first sample (socket open, no heartbeat): both attempts
    get nothing for plant.timeout_s, the campaign stops (PlantLostError); after SIGCONT the same server serves the
    resumed run."""
    rig = rig_process(ARGS, fault="silent@3")
    run = tmp_path / "run"
    p = campaign(run, rig.port, retries=1, bound_s=TIMEOUT_S * 2 + MARGIN_S)
    assert_stopped_uncommitted(p, run, 3, "PlantLostError", "did not answer trial 3", "(2 attempt(s))",
                               "not committed")
    assert rig.state() == "T"  # still stopped: it was the silence the campaign gave up on
    rig.proc.send_signal(signal.SIGCONT)
    resume(run, rig.port)
    assert_runs_identical(straight, run, N)


def test_trial_past_the_servers_trial_timeout_is_aborted_and_the_campaign_stops(tmp_path, rig_thread, straight):
    """slow@2: trial 2 runs on, heartbeating, past the server's trial_timeout_s=3 (longer than plant.timeout_s=2:
    the heartbeats keep the campaign waiting); the server aborts it with trial_timeout, which is not retried."""
    server = rig_thread(ARGS, trial_timeout_s=3.0, fault="slow@2")
    run = tmp_path / "run"
    p = campaign(run, server.port, retries=1, bound_s=3.0 + TIMEOUT_S * 2 + MARGIN_S)
    assert_stopped_uncommitted(p, run, 2, "PlantError", "(trial_timeout)", "ran past the plant's limit of 3.0 s")
    assert server.n_trials == 1
    resume(run, server.port)
    assert_runs_identical(straight, run, N)


def test_exception_inside_a_trial_is_answered_the_server_stays_up(tmp_path, rig_thread, straight):
    """exception@3: trial 3 raises on the server; it answers internal with the exception, the campaign stops at
    once (not retried, though retries=1), and the same server serves the resumed run."""
    server = rig_thread(ARGS, fault="exception@3")
    run = tmp_path / "run"
    p = campaign(run, server.port, retries=1, bound_s=TIMEOUT_S + MARGIN_S)
    assert_stopped_uncommitted(p, run, 3, "PlantError", "(internal)", "RuntimeError: injected fault exception@3")
    assert server.n_trials == 2
    resume(run, server.port)
    assert server.n_trials == N
    assert_runs_identical(straight, run, N)


def test_late_reply_to_an_abandoned_attempt_is_ignored(tmp_path, rig_thread, straight):
    """late@2: attempt 1's result is held back, the client gives up on it after plant.timeout_s and re-sends trial 2
    as attempt 2; the server first sends attempt 1's result (its id, every float signal offset by +1) on attempt
    2's socket, then attempt 2's. Taking the late one would change the run; the campaign ignores it by id."""
    server = rig_thread(ARGS, fault="late@2")
    run = tmp_path / "run"
    p = campaign(run, server.port, retries=1, bound_s=TIMEOUT_S * 2 + MARGIN_S)
    assert p.returncode == 0, p.stderr[-3000:]
    log = (run / "cli.log").read_text()
    assert "trial 2, attempt 1 of 2: no message for 2.0 s" in log
    assert "trial 2: ignored a late reply" in log  # it did arrive, on the live socket
    assert server.n_trials == N + 1
    assert_runs_identical(straight, run, N)


@pytest.mark.parametrize(("variant", "words"), [
    ("truncated", "array 'measured' <f8[401] needs 3208 bytes, got 1604"),
    ("arrays", "KeyError: 'measured'"),
])
def test_malformed_result_stops_the_campaign_with_its_reason(tmp_path, rig_thread, straight, variant, words):
    """malformed@2: a truncated array frame (the codec), a result without an array the experiment's evaluate
    reads (evaluate): PlantReplyError naming it, no traceback, nothing committed; the resumed run ends equal."""
    server = rig_thread(ARGS, fault=f"malformed:{variant}@2")
    run = tmp_path / "run"
    p = campaign(run, server.port, retries=1, bound_s=TIMEOUT_S + MARGIN_S)
    assert_stopped_uncommitted(p, run, 2, "PlantReplyError", "malformed reply to trial 2", words)
    resume(run, server.port)
    assert_runs_identical(straight, run, N)


def test_killed_server_stops_the_campaign_and_a_retry_or_resume_ends_bit_identical(tmp_path, rig_process,
                                                                                     rig_thread, straight):
    """kill@2: the server SIGKILLs itself at trial 2's first sample; without retries the campaign stops with trial 2
    uncommitted. Resumed against a new server that kills itself at trial 3 and is replaced on the same port (by a
    server in this process, quicker to start), the campaign retries trial 3 there and completes."""
    run = tmp_path / "run"
    rig = rig_process(ARGS, fault="kill@2")
    p = campaign(run, rig.port, retries=0, bound_s=TIMEOUT_S + MARGIN_S)
    assert rig.proc.wait(timeout=10) == -signal.SIGKILL
    assert_stopped_uncommitted(p, run, 2, "PlantLostError", "did not answer trial 2", "not committed")

    rig2 = rig_process(ARGS, fault="kill@3")
    restarted = []

    def replace() -> None:
        rig2.proc.wait(timeout=120)  # it dies at trial 3 by itself: no race on where a kill lands
        restarted.append(rig_thread(ARGS, port=rig2.port))

    replacer = threading.Thread(target=replace)
    replacer.start()
    resume(run, rig2.port, retries=30)
    replacer.join(timeout=130)
    assert rig2.proc.returncode == -signal.SIGKILL
    assert restarted and restarted[0].n_trials == N - 2  # trial 3 (retried) and 4 ran on the replacement
    assert_runs_identical(straight, run, N)


# ---------------------------------------------------------------- the client, against broken replies
@pytest.mark.parametrize(("variant", "words"), [
    ("truncated", "array 'measured' <f8[401] needs 3208 bytes, got 1604"),
    ("frames", "3 data frames for 4 arrays and 0 blobs"),
    ("json", "header is not JSON"),
    ("kind", "a message of type 'outcome' (expected heartbeat, progress, result, error)"),
    ("type", "'info' is not an object"),
    ("fields", "a result without 'k'"),
    ("id", "a 'result' message without an id"),
    ("arrays", "does not fit experiment 'finger' (KeyError: 'measured')"),
])
def test_each_malformed_result_is_a_named_reply_error_and_the_server_goes_on(rig_thread, variant, words):
    from ilcframe.experiment import build_experiment

    server = rig_thread(ARGS, fault=f"malformed:{variant}@1")
    exp = build_experiment(compose_config(ARGS))
    remote = RemoteExperiment(exp, PlantClient(PlantLink(f"127.0.0.1:{server.port}", retries=2, timeout_s=20),
                                               "finger"))
    memory = exp.learner.initial()
    try:
        with pytest.raises(PlantReplyError) as e:
            remote.run_trial(memory, 1, trial_rng(0, 1))
        assert words in e.value.problem, e.value.problem
        assert "malformed reply to trial 1" in str(e.value) and "resume=<run_dir>" in str(e.value)
        again = remote.run_trial(memory, 1, trial_rng(0, 1))  # the fault fired once; the server still serves
    finally:
        remote.close()
    assert again.metrics == exp.run_trial(memory, 1, trial_rng(0, 1)).metrics
    assert server.n_trials == 2


class FakePlant:
    """A ROUTER on 127.0.0.1 answering each request with ``answer(head) -> [frames lists]`` (the replies), for the
    replies no correct server sends. ``stop()`` ends it."""

    def __init__(self, answer, forever=None):
        self.ctx = zmq.Context()
        self.sock = self.ctx.socket(zmq.ROUTER)
        self.sock.setsockopt(zmq.LINGER, 0)
        self.port = self.sock.bind_to_random_port("tcp://127.0.0.1")
        self.answer, self.forever, self.done = answer, forever, threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        while not self.done.is_set():
            if not self.sock.poll(20):
                continue
            peer, *frames = self.sock.recv_multipart()
            head = json.loads(frames[0])
            for reply in self.answer(head):
                self.sock.send_multipart([peer, *reply])
            while self.forever is not None and head["type"] == "trial" and not self.done.wait(self.forever):
                self.sock.send_multipart([peer, *encode({"type": "heartbeat", "id": head["id"], "k": head["k"],
                                                          "t": 0.0})])

    def client(self, **link) -> PlantClient:
        return PlantClient(PlantLink(f"127.0.0.1:{self.port}", **{"timeout_s": 20, **link}), "finger")

    def stop(self) -> None:
        self.done.set()
        self.thread.join(timeout=10)
        self.sock.close(0)
        self.ctx.term()


def hello_reply(head, **change):
    return encode({"type": "hello", "id": head["id"], "experiment": "finger", "versions": [1], "heartbeat_s": 1.0,
                   "trial_timeout_s": 600.0, "inputs": {"x": {"shape": [3], "dtype": "<f8"}}, **change})


def result_reply(head, **change):
    return encode({"type": "result", "id": head["id"], "k": head.get("k"), "execute_s": 0.01, "info": {},
                   **change}, {"measured": np.zeros(3)})


def _trial(client, k=1):
    return client.run_trial(k, seed_json(trial_rng(0, k)), {"x": np.zeros(3)})


@pytest.mark.parametrize(("reply", "words"), [
    (lambda h: [encode({"type": "progress", "id": h["id"], "k": 1, "t": 0.0, "values": {"m": ["x"]}})],
     "'values' is not an object of lists of numbers"),
    (lambda h: [encode({"type": "error", "id": h["id"], "detail": "d"})], "an error without 'reason'"),
    (lambda h: [result_reply(h, k=7)], "the result of trial 7 to the request for trial 1"),
    (lambda h: [result_reply(h, execute_s="1")], "'execute_s' is not a number"),
    (lambda h: [encode({"type": "result", "id": h["id"], "k": 1, "execute_s": 0.0}, None, [({"format": "png"}, b"x")])],
     "blob 0 (a camera frame) needs 't'"),
    (lambda h: [[b'{"protocol": "ilcframe.plant", "version": 1, "type": "result", "id": "' + h["id"].encode()
                 + b'", "k": NaN}']], "header holds NaN"),
])
def test_replies_the_campaign_cannot_read_are_named_never_a_traceback(reply, words):
    plant = FakePlant(lambda h: [hello_reply(h)] if h["type"] == "hello" else reply(h))
    client = plant.client()
    try:
        client.hello()
        with pytest.raises(PlantReplyError) as e:
            _trial(client)
        assert words in e.value.problem, e.value.problem
    finally:
        client.close()
        plant.stop()


def test_a_late_reply_with_another_id_is_ignored_even_when_it_is_malformed():
    """Replies to an earlier request on the same socket (another id), well formed or not, never end the wait."""
    def answer(h):
        if h["type"] == "hello":
            return [hello_reply(h)]
        return [encode({"type": "result", "id": "old-1", "k": h["k"], "execute_s": 0.0}, {"measured": np.ones(3)}),
                [json.dumps({"protocol": "ilcframe.plant", "version": 1, "type": "result", "id": "old-2",
                             "arrays": [{"name": "m", "dtype": "<f8", "shape": [9]}], "blobs": []}).encode(), b"x"],
                result_reply(h)]

    plant = FakePlant(answer)
    client = plant.client()
    try:
        client.hello()
        out = _trial(client)
    finally:
        client.close()
        plant.stop()
    assert out.signals["measured"].tolist() == [0.0, 0.0, 0.0] and client.n_ignored == 2


def test_a_plant_heartbeating_past_its_own_trial_timeout_is_given_up_on():
    """A plant whose trial never ends but heartbeats (its trial_timeout broken): the client stops waiting after the
    plant's trial_timeout_s plus plant.timeout_s, with a PlantError that is not retried."""
    plant = FakePlant(lambda h: [hello_reply(h, trial_timeout_s=0.5)] if h["type"] == "hello" else [], forever=0.05)
    client = plant.client(timeout_s=0.5, retries=3)
    try:
        client.hello()
        with pytest.raises(PlantError) as e:
            _trial(client)
    finally:
        client.close()
        plant.stop()
    assert not isinstance(e.value, (PlantLostError, PlantReplyError))
    assert "past its own trial_timeout_s=0.5 s plus plant.timeout_s=0.5 s" in str(e.value)


def test_a_hello_the_campaign_cannot_read_is_named():
    plant = FakePlant(lambda h: [hello_reply(h, inputs=["x"])])
    client = plant.client()
    try:
        with pytest.raises(PlantReplyError, match="'inputs' must be an object"):
            client.hello()
    finally:
        client.close()
        plant.stop()


# ---------------------------------------------------------------- the test hook itself
def test_the_fault_hook_is_inert_unless_set_and_refuses_what_it_cannot_read(monkeypatch):
    from ilcframe.experiment import build_experiment

    exp = build_experiment(compose_config(ARGS))
    monkeypatch.delenv(FAULT_ENV, raising=False)
    server = PlantServer(exp)
    assert server.faults == {}
    server.close()
    monkeypatch.setenv(FAULT_ENV, "late@2, malformed@3,malformed:json@4")
    server = PlantServer(exp)
    assert {k: str(f) for k, f in server.faults.items()} == {2: "late@2", 3: "malformed:truncated@3",
                                                            4: "malformed:json@4"}
    server.close()
    for bad in ("slow", "slow@0", "nap@2", "late:json@2", "malformed:bits@2", "late@2,slow@2"):
        with pytest.raises(ConfigError, match=FAULT_ENV):
            parse_faults(bad)
    assert parse_faults("") == parse_faults(" ") == {}
