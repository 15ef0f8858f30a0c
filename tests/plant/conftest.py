"""Fixtures of the plant-protocol tests: rig servers on 127.0.0.1 only, in a thread or a subprocess, each with a
bounded start-up wait and stopped by the test's teardown."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from ilcframe.bench.plant import QUICK_WHOLEARM

ROOT = Path(__file__).resolve().parents[2]
FINGER = ["experiment=finger", "campaign.progress=false"]
#: the short single-mode push of the whole-arm campaign (no planning), camera frames in the loop
WHOLEARM = [*QUICK_WHOLEARM, "campaign.progress=false"]


@pytest.fixture
def finger_args() -> list[str]:
    return list(FINGER)


@pytest.fixture
def wholearm_args() -> list[str]:
    return list(WHOLEARM)


class RigProcess:
    """``python -m ilcframe.plant serve`` in a subprocess; ``lines`` collects its stderr as it comes. ``fault``: the
    server's test hook (``$ILCFRAME_PLANT_FAULT``, e.g. ``"silent@3"``); none unless given."""

    def __init__(self, overrides: list[str], port_file: Path, port: int = 0, extra: tuple[str, ...] = (),
                 fault: str | None = None):
        port_file.unlink(missing_ok=True)
        env = {k: v for k, v in os.environ.items() if k != "ILCFRAME_PLANT_FAULT"}
        env.update({"MPLBACKEND": "Agg", **({"ILCFRAME_PLANT_FAULT": fault} if fault else {})})
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "ilcframe.plant", "serve", *overrides, "--port", str(port), "--port-file",
             str(port_file), *extra], cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        deadline = time.monotonic() + 90
        while not port_file.exists():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.stop()
                raise AssertionError("rig server did not start:\n" + "".join(self.lines[-20:]))
            time.sleep(0.05)
        self.port = int(port_file.read_text())

    def _read(self) -> None:
        for line in self.proc.stderr:
            self.lines.append(line)

    def wait_for(self, text: str, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(text in line for line in self.lines):
                return True
            time.sleep(0.002)
        return False

    def state(self) -> str:
        """The process state from /proc (R running, S sleeping, T stopped, ...; "gone" once it has exited)."""
        try:
            return Path(f"/proc/{self.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            return "gone"

    def wait_state(self, state: str, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while self.state() != state and time.monotonic() < deadline:
            time.sleep(0.01)
        return self.state() == state

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(timeout=10)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGCONT)  # a server its test hook stopped (silent@K) must see SIGTERM
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.kill()


@pytest.fixture
def rig_process(tmp_path):
    made: list[RigProcess] = []

    def start(overrides: list[str], port: int = 0, extra: tuple[str, ...] = (), fault: str | None = None) -> RigProcess:
        rig = RigProcess(overrides, tmp_path / f"port{len(made)}", port, extra, fault)
        made.append(rig)
        return rig

    yield start
    for rig in made:
        rig.stop()


@pytest.fixture
def rig_thread():
    """A PlantServer for the composed overrides, serving from a thread of this process (keyword arguments go to
    PlantServer: ``trial_timeout_s``, ``fault`` (the test hook; none unless given: never read from this process's
    environment) ...)."""
    from ilcframe.config.store import compose_config
    from ilcframe.experiment import build_experiment
    from ilcframe.plant.server import PlantServer

    made = []

    def start(overrides: list[str], port: int = 0, **kw) -> PlantServer:
        kw.setdefault("fault", "")
        server = PlantServer(build_experiment(compose_config("config", overrides)), "127.0.0.1", port, **kw)
        stop = threading.Event()
        thread = threading.Thread(target=server.serve, args=(stop, 20), daemon=True)
        thread.start()
        made.append((server, stop, thread))
        return server

    yield start
    for server, stop, thread in made:
        stop.set()
        thread.join(timeout=30)
        server.close()
