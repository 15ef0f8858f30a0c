"""How a campaign reaches its plant: the ``plant`` section's ``remote``, ``retries``, ``timeout_s`` and ``token``.

Kept apart from the client (which needs pyzmq) so that every campaign, in process too, validates these keys.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ilcframe.errors import ConfigError


@dataclass(frozen=True)
class PlantLink:
    """How to reach a plant: the ``plant`` section's ``remote``, ``retries``, ``timeout_s``, ``token``."""

    remote: str | None = None
    retries: int = 0
    timeout_s: float = 10.0
    token: str | None = None

    def __post_init__(self) -> None:
        if self.remote is not None:
            parse_address(self.remote)
        if isinstance(self.retries, bool) or not isinstance(self.retries, int) or self.retries < 0:
            raise ConfigError("plant.retries", f"must be an integer >= 0, got {self.retries!r}")
        if isinstance(self.timeout_s, bool) or not isinstance(self.timeout_s, (int, float)) \
                or not 0 < self.timeout_s < math.inf:
            raise ConfigError("plant.timeout_s", f"must be a finite number of seconds > 0, got {self.timeout_s!r}")
        for key in ("remote", "token"):
            value = getattr(self, key)
            if value is not None and not isinstance(value, str):
                raise ConfigError(f"plant.{key}", f"must be a string or null, got {value!r}")

    @classmethod
    def from_section(cls, section: Mapping[str, Any] | None) -> PlantLink:
        s = dict(section or {})
        token = s.get("token") or os.environ.get("ILCFRAME_PLANT_TOKEN") or None
        return cls(s.get("remote"), s.get("retries", 0), s.get("timeout_s", 10.0), token)


def parse_address(remote: Any) -> tuple[str, int]:
    """HOST:PORT -> (host, port)."""
    host, sep, port = str(remote).rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError("plant.remote", f"must be HOST:PORT, got {remote!r}", "e.g. 127.0.0.1:5555")
    return host.strip("[]"), int(port)
