"""``python -m ilcframe.plant serve experiment=<name> [overrides] --port P``: serve an experiment's simulated plant
over the plant protocol (``ilcframe.plant``, docs/plant_protocol.md), the twin of a lab's rig.

    python -m ilcframe.plant serve experiment=finger --port 5555
    python -m ilcframe.plant serve experiment=finger --port 0 --port-file /tmp/rig.port    # a free port, written out
    python -m ilcframe experiment=finger plant.remote=127.0.0.1:5555                     # the campaign against it

The config is composed exactly as the campaign's (same overrides: same plant, same reference), built with
``build_experiment``; the server binds 127.0.0.1 unless ``--host`` says otherwise, and then requires ``--token``
(or ``$ILCFRAME_PLANT_TOKEN``). SIGINT/SIGTERM stop it cleanly. Exit codes: 0 stopped, 2 bad input.

``$ILCFRAME_PLANT_FAULT`` is a test hook (fault injection at a given trial, see :mod:`ilcframe.plant.server`);
unset, it does nothing.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
from pathlib import Path

from ilcframe.errors import IlcError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m ilcframe.plant", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("serve", help="serve an experiment's simulated plant")
    s.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. experiment=finger plant.payload_mass=0.2")
    s.add_argument("--port", type=int, required=True, help="TCP port; 0 picks a free one")
    s.add_argument("--port-file", type=Path, help="write the port (a decimal line) to this file once listening")
    s.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1; others need --token)")
    s.add_argument("--token", default=os.environ.get("ILCFRAME_PLANT_TOKEN"), help="shared token clients must send")
    s.add_argument("--trial-timeout", type=float, default=600.0, help="abort a trial running longer, s")
    return p


def serve(args: argparse.Namespace) -> int:
    from ilcframe.config.store import compose_config, register_schemas
    from ilcframe.experiment import build_experiment
    from ilcframe.plant.server import PlantServer
    from ilcframe.rundir import write_bytes_atomic

    register_schemas()
    experiment = build_experiment(compose_config("config", args.overrides))
    server = PlantServer(experiment, args.host, args.port, args.token, args.trial_timeout)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        if args.port_file is not None:
            write_bytes_atomic(args.port_file, f"{server.port}\n".encode())  # never seen half-written
        logging.getLogger("ilcframe.plant").info("serving experiment %s on tcp://%s:%d", experiment.name, args.host,
                                               server.port)
        print(f"tcp://{args.host}:{server.port}", flush=True)
        server.serve(stop)
    finally:
        server.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.INFO, format="[%(asctime)s][%(name)s][%(levelname)s] %(message)s")
    args = _parser().parse_args(argv)
    try:
        return serve(args)
    except IlcError as e:
        print(f"error: {e}", file=sys.stderr)
        if os.environ.get("ILCFRAME_DEBUG"):
            raise
        return 2


if __name__ == "__main__":
    sys.exit(main())
