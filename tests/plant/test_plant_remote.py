"""Campaigns against a plant in another process give the in-process run's results bit for bit (finger, and the
whole-arm campaign with its camera frames), and the plant refuses bad requests by name before moving anything."""

from __future__ import annotations

import json

import numpy as np
import pytest
from _support import assert_runs_identical, compose_config

from ilcframe.errors import ConfigError, PlantRefusedError
from ilcframe.plant.client import PlantClient, PlantLink
from ilcframe.plant.codec import VERSION, seed_json
from ilcframe.runner.manager import TrialManager
from ilcframe.runner.seeding import trial_rng

FINGER = ["experiment=finger", "campaign.progress=false"]


def run(run_dir, overrides):
    result = TrialManager.start(run_dir, compose_config(overrides)).run()
    assert result.status == "done", result.message
    return result


def test_finger_remote_campaign_equals_in_process(tmp_path, rig_thread):
    """(The `python -m ilcframe.plant serve` subprocess is exercised by test_plant_faults.)"""
    args = [*FINGER, "campaign.n_trials=3", "campaign.seed=4"]
    server = rig_thread(args)
    run(tmp_path / "local", args)
    run(tmp_path / "remote", [*args, f"plant.remote=127.0.0.1:{server.port}"])
    assert_runs_identical(tmp_path / "local", tmp_path / "remote", 3)
    assert server.n_trials == 3


@pytest.mark.slow
def test_wholearm_remote_campaign_equals_in_process_frames_included(tmp_path, rig_thread, wholearm_args):
    args = [*wholearm_args, "campaign.n_trials=2"]
    server = rig_thread(args)
    run(tmp_path / "local", args)
    run(tmp_path / "remote", [*args, f"plant.remote=127.0.0.1:{server.port}"])
    assert_runs_identical(tmp_path / "local", tmp_path / "remote", 2)  # log digests cover the camera frames
    from ilcframe.recording import load_run

    frames = load_run(tmp_path / "remote").trial(1).frames
    assert len(frames) >= 3 and frames[0].data[:2] in (b"\xff\xd8", b"\x89P")


REFUSALS = [
    ({"feedforward": np.full(401, 7.5)}, "limit", "above its limit 7.0 N m"),
    ({"feedforward": np.r_[np.zeros(400), np.nan]}, "non_finite", "first at flat index 400"),
    ({"feedforward": np.zeros(400)}, "shape", "shape (400,)"),
    ({"extra": np.zeros(401)}, "inputs", "unexpected ['extra']"),
    ({"feedforward": np.zeros(401, dtype=np.int64)}, "dtype", "float64"),
]


def test_the_plant_refuses_bad_requests_by_name_and_keeps_serving(rig_thread):
    from ilcframe.experiment import build_experiment

    server = rig_thread(FINGER)
    exp = build_experiment(compose_config(FINGER))
    good = exp.plant_inputs(exp.learner.initial(), 1)
    client = PlantClient(PlantLink(f"127.0.0.1:{server.port}", timeout_s=20), "finger")
    try:
        for change, reason, words in REFUSALS:
            with pytest.raises(PlantRefusedError) as e:
                client.run_trial(1, seed_json(trial_rng(0, 1)), {**good, **change})
            assert e.value.reason == reason and words in e.value.detail, (reason, e.value.detail)
        assert server.n_trials == 0  # refused before anything moved
        out = client.run_trial(1, seed_json(trial_rng(0, 1)), good)
        assert out.signals["measured"].shape == (401,) and server.n_trials == 1
    finally:
        client.close()


def test_wrong_experiment_token_and_version_are_refused(rig_thread):
    import zmq

    server = rig_thread(FINGER, token="s3cret")
    link = PlantLink(f"127.0.0.1:{server.port}", timeout_s=20, token="s3cret")
    for client_link, name, reason in ((link, "tendon_tap", "experiment"),
                                      (PlantLink(link.remote, timeout_s=20, token="wrong"), "finger", "unauthorized")):
        client = PlantClient(client_link, name)
        with pytest.raises(PlantRefusedError) as e:
            client.hello()
        assert e.value.reason == reason
        client.close()
    ok = PlantClient(link, "finger")
    hello = ok.hello()
    ok.close()
    assert hello["versions"] == [VERSION] and hello["inputs"]["feedforward"]["hi"] == 7.0
    ctx = zmq.Context()
    sock = ctx.socket(zmq.DEALER)
    sock.connect(f"tcp://127.0.0.1:{server.port}")
    sock.send_multipart([json.dumps({"protocol": "ilcframe.plant", "version": 99, "type": "hello", "id": "v99"})
                         .encode()])
    assert sock.poll(20000)
    reply = json.loads(sock.recv_multipart()[0])
    sock.close(0)
    ctx.term()
    assert reply["type"] == "error" and reply["reason"] == "version" and reply["id"] == "v99"


def test_serving_beyond_localhost_needs_a_token():
    from ilcframe.experiment import build_experiment
    from ilcframe.plant.server import PlantServer

    with pytest.raises(ConfigError, match="requires a shared token"):
        PlantServer(build_experiment(compose_config(FINGER)), "0.0.0.0", 0)


def test_bad_remote_address_is_one_config_error(tmp_path):
    with pytest.raises(ConfigError, match=r"plant\.remote.*HOST:PORT"):
        TrialManager.start(tmp_path / "r", compose_config([*FINGER, "plant.remote=nohost"]))
    assert not (tmp_path / "r").exists()


def test_a_remote_plant_streams_progress_samples_while_it_runs(rig_thread):
    from ilcframe.experiment import build_experiment
    from ilcframe.plant.remote import RemoteExperiment

    server = rig_thread(FINGER)
    exp = build_experiment(compose_config(FINGER))
    remote = RemoteExperiment(exp, PlantClient(PlantLink(f"127.0.0.1:{server.port}", timeout_s=20), "finger"))
    seen = []
    try:
        rec = remote.run_trial_observed(exp.learner.initial(), 1, trial_rng(0, 1),
                                        lambda t, v: seen.append((t, v)), 10)
    finally:
        remote.close()
    assert [t for t, _ in seen] == pytest.approx(rec.t[::10].tolist(), abs=1e-12)
    assert np.array([v["measured"][0] for _, v in seen]).tobytes() == rec.signals["measured"][::10, 0].tobytes()
    assert set(seen[0][1]) == {"desired", "measured", "command"}


def test_a_campaign_whose_feedforward_exceeds_the_rig_limit_stops_uncommitted(tmp_path, rig_thread):
    """In process the simulator saturates (the runner's divergence rule catches this campaign); a served plant
    refuses the first request beyond its torque limit, and the campaign stops with that trial uncommitted."""
    args = [*FINGER, "campaign.n_trials=10", "learner.kLP=400", "learner.kLD=0", "learner.q_filter.cutoff_hz=null",
            "campaign.divergence_factor=1000"]
    server = rig_thread(args)
    result = TrialManager.start(tmp_path, compose_config([*args, f"plant.remote=127.0.0.1:{server.port}"])).run()
    info = json.loads((tmp_path / "run.json").read_text())
    k = info["plant_error"]["k"]
    assert result.status == "stopped" and info["status"] == "stopped" and k >= 2
    assert "(limit)" in info["plant_error"]["message"] and "7.0 N m" in info["plant_error"]["message"]
    assert len((tmp_path / "ledger.jsonl").read_text().splitlines()) == k - 1 == server.n_trials
    assert not (tmp_path / "logs" / f"trial_{k:06d}.mcap").exists()


def test_cli_with_no_rig_listening_fails_with_one_line_and_leaves_no_run(tmp_path):
    import socket

    from _support import ROOT, run_cli

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    run_dir = tmp_path / "run"
    p = run_cli([*FINGER, f"plant.remote=127.0.0.1:{port}", "plant.timeout_s=0.5", f"hydra.run.dir={run_dir}"],
                cwd=ROOT)
    assert p.returncode == 2, p.stderr
    errors = [line for line in p.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "did not answer hello" in errors[0] and "Traceback" not in p.stderr
    assert not run_dir.exists()
