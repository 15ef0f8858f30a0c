"""Validation-only builds: every check of a build, none of its expensive stages.

A builder calls :func:`expensive_stage` right before a stage that is slow and checks no config value of its own (the
whole-arm planner's search, which can take tens of seconds). Normally that call does nothing. Inside
``with validation_only():`` it raises :class:`ValidationComplete`: the config passed every check that precedes the
stage, and the build stops there. The config fuzzer (``ilcframe.bench.fuzz``, ``tests/config/test_config_fuzz.py``)
builds this way, so what it checks depends on the config, never on how fast the machine is.

:class:`ValidationComplete` derives from ``BaseException`` (not ``Exception``): it is no error, and no
``except Exception`` on the way up may turn it into one.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

_ACTIVE: ContextVar[bool] = ContextVar("ilcframe_validation_only", default=False)


class ValidationComplete(BaseException):
    """Raised by :func:`expensive_stage` inside :func:`validation_only`: all checks before ``stage`` passed."""

    def __init__(self, stage: str):
        self.stage = stage
        super().__init__(f"validated up to {stage}")


@contextmanager
def validation_only() -> Iterator[None]:
    """Builds inside this block stop at their first :func:`expensive_stage` with :class:`ValidationComplete`."""
    token = _ACTIVE.set(True)
    try:
        yield
    finally:
        _ACTIVE.reset(token)


def expensive_stage(stage: str) -> None:
    """Mark the start of an expensive stage that checks no config value (``stage`` names it, e.g. "whole-arm
    planner search"); raises :class:`ValidationComplete` inside :func:`validation_only`, else does nothing."""
    if _ACTIVE.get():
        raise ValidationComplete(stage)
