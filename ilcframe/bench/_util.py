"""Helpers shared by the benchmarks: JSON-line output with the machine they ran on."""

from __future__ import annotations

import json
import os
import platform
import sys
from typing import Any


def machine() -> dict[str, Any]:
    return {
        "machine": platform.machine(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
    }


def emit(bench: str, **fields: Any) -> None:
    """Print one JSON line ``{"bench": bench, ..., "machine": {...}}`` and flush."""
    print(json.dumps({"bench": bench, **fields, "machine": machine()}), flush=True)
    sys.stdout.flush()
