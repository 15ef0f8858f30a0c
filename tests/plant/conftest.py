"""Fixtures of the plant-protocol tests: rig servers on 127.0.0.1 only, in a thread or a subprocess, each with a
bounded start-up wait and stopped by the test's teardown."""

from __future__ import annotations

import os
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
    """``python -m ilcframe.rig serve`` in a subprocess; ``lines`` collects its stderr as it comes."""

    def __init__(self, overrides: list[str], port_file: Path, port: int = 0, extra: tuple[str, ...] = ()):
        port_file.unlink(missing_ok=True)
        env = {**os.environ, "MPLBACKEND": "Agg"}
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "ilcframe.rig", "serve", *overrides, "--port", str(port), "--port-file",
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

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(timeout=10)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.kill()


@pytest.fixture
def rig_process(tmp_path):
    made: list[RigProcess] = []

    def start(overrides: list[str], port: int = 0, extra: tuple[str, ...] = ()) -> RigProcess:
        rig = RigProcess(overrides, tmp_path / f"port{len(made)}", port, extra)
        made.append(rig)
        return rig

    yield start
    for rig in made:
        rig.stop()


@pytest.fixture
def rig_thread():
    """A PlantServer for the composed overrides, serving from a thread of this process."""
    from ilcframe.config.store import compose_config
    from ilcframe.experiment import build_experiment
    from ilcframe.plant.server import PlantServer

    made = []

    def start(overrides: list[str], port: int = 0, **kw) -> PlantServer:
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
