"""``python -m ilcframe.bench plant``: the per-trial overhead of a remote plant (``python -m ilcframe.plant serve``
in another process on localhost) against the same trial in process, for the finger and the whole-arm trial.

Per experiment, trials alternate in process / remote (same memory, same seed) so the shared machine's load hits
both alike. Printed (JSON line ``plant_overhead`` per experiment):

- ``in_process_s``: median wall time of ``run_trial`` in process;
- ``remote_s``: median wall time of the same trial through the protocol (request, execute, reply, decode, metrics);
- ``execute_in_process_s`` / ``execute_remote_s``: the plant's execution alone, here and in the server (``execute_s``
  of the reply);
- ``protocol_s``: median over trials of (remote wall - remote execution) - (in-process wall - in-process execution):
  what the remote path adds (encoding, transfer, waking the other process, decoding), independent of how fast the
  two processes happen to simulate on a shared machine;
- ``overhead_fraction``: protocol_s / in_process_s. Target: < 0.05 on localhost;
- ``hello_rtt_s``: median round trip of a ``hello`` (no trial): the transport's floor on this machine.

Options: ``--trials N`` (default 6; the finger runs 5N, its trials are short), ``--quick`` (the whole-arm push
reference instead of the planned task).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ilcframe.bench._util import emit
from ilcframe.config.store import compose_config
from ilcframe.experiment import build_experiment
from ilcframe.plant.client import PlantClient, PlantLink
from ilcframe.plant.remote import RemoteExperiment
from ilcframe.runner.seeding import trial_rng

CASES = {
    "finger": ["experiment=finger"],
    "wholearm": ["experiment=wholearm_asym_hexagon"],
}
QUICK_WHOLEARM = ["experiment=wholearm_asym_hexagon", "reference.kind=push", "reference.push.move_s=0.5",
                  "reference.push.duration_s=1.0", "trial.camera_rate_hz=20"]


def _serve(overrides: list[str], port_file: Path) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-m", "ilcframe.plant", "serve", *overrides, "--port", "0",
                             "--port-file", str(port_file)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 600  # a first whole-arm serve may plan
    while not port_file.exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise RuntimeError(f"the rig server for {overrides} did not start")
        time.sleep(0.1)
    return proc


def measure(name: str, overrides: list[str], n_trials: int, tmp: Path) -> None:
    exp = build_experiment(compose_config("config", overrides))
    proc = _serve(overrides, tmp / f"{name}.port")
    client = PlantClient(PlantLink(f"127.0.0.1:{int((tmp / f'{name}.port').read_text())}", timeout_s=120), exp.name)
    remote = RemoteExperiment(exp, client)
    try:
        client.hello()
        rtt = []
        for _ in range(20):  # the floor: one small request and reply, nothing executed
            t0 = time.perf_counter()
            client.hello()
            rtt.append(time.perf_counter() - t0)
        memory = exp.learner.initial()
        local_s, local_exec, remote_s, remote_exec = [], [], [], []
        for k in range(1, n_trials + 1):
            t0 = time.perf_counter()
            inputs = exp.plant_inputs(memory, k)  # run_trial's own steps, timed apart
            t1 = time.perf_counter()
            out = exp.plant.execute(inputs, k, trial_rng(0, k))
            local_exec.append(time.perf_counter() - t1)
            rec = exp.evaluate(memory, k, inputs, out)
            local_s.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            rec_remote = remote.run_trial(memory, k, trial_rng(0, k))
            remote_s.append(time.perf_counter() - t0)
            remote_exec.append(float(client.last_execute_s))
            if rec_remote.metrics != rec.metrics:
                raise RuntimeError(f"{name} trial {k}: remote metrics differ from in-process")
            memory = exp.learner.update(memory, rec, k) if rec.status == "ok" else memory
    finally:
        client.close()
        proc.terminate()
        proc.wait(timeout=30)
    med = statistics.median
    # what the remote path adds outside the plant's execution, trial by trial
    protocol = med([(r - re) - (lo - le) for r, re, lo, le in zip(remote_s, remote_exec, local_s, local_exec)])
    frac = protocol / med(local_s)
    emit("plant_overhead", experiment=exp.name, n_trials=n_trials, in_process_s=round(med(local_s), 4),
         remote_s=round(med(remote_s), 4), execute_in_process_s=round(med(local_exec), 4),
         execute_remote_s=round(med(remote_exec), 4), protocol_s=round(protocol, 5), hello_rtt_s=round(med(rtt), 5),
         overhead_fraction=round(frac, 4), target_fraction=0.05, meets_target=frac < 0.05,
         n_frames=len(rec.frames), n_samples=int(rec.t.size))


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(prog="python -m ilcframe.bench plant")
    ap.add_argument("--trials", type=int, default=6)
    ap.add_argument("--quick", action="store_true", help="the whole-arm push reference (no planning)")
    args = ap.parse_args(argv)
    cases = dict(CASES, wholearm=QUICK_WHOLEARM) if args.quick else CASES
    os.environ.setdefault("MPLBACKEND", "Agg")
    with tempfile.TemporaryDirectory() as tmp:
        for name, overrides in cases.items():
            n = args.trials * (5 if name == "finger" else 1)  # a finger trial is ~50 ms: more of them
            measure(name, [*overrides, "campaign.progress=false"], n, Path(tmp))
