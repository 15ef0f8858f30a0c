"""The project's exceptions.

Every message says what was wrong, where (which key, file, body, vertex, finger, joint), and what to do about it.
All derive from :class:`IlcError` so the CLI can print them without a traceback.
"""

from __future__ import annotations


class IlcError(Exception):
    """Base class of every error ilcframe raises on purpose."""


class ConfigError(IlcError, ValueError):
    """A configuration value is invalid; the message names the key and what is allowed."""

    def __init__(self, key: str, problem: str, allowed: str | None = None):
        self.key = key
        msg = f"config key '{key}': {problem}"
        if allowed:
            msg += f" (allowed: {allowed})"
        super().__init__(msg)


class GeometryError(IlcError, ValueError):
    """A polygon or a rig layout is invalid (non-convex, clockwise, degenerate, overlapping)."""


class SingularContactError(IlcError, ArithmeticError):
    """A contact configuration makes a kinematic solve singular (the condition number is reported)."""


class InfeasiblePlanError(IlcError):
    """The planner found no plan within its budget; the message says what was explored and what blocked it."""


class PlanMismatchError(IlcError):
    """A plan file was made for another rig/object configuration than the one it is loaded for."""


class MarkerLostError(IlcError):
    """One or more object markers could not be detected in a camera frame."""


class JointLimitError(IlcError, ValueError):
    """A reference leaves the joint limits; the message names the finger, the joint and the time."""


class DivergenceError(IlcError):
    """A campaign diverged (NaN/inf, or error above the configured factor of trial 1's)."""


class ResumeMismatchError(IlcError):
    """A resume was asked with overrides that would make the stored memory meaningless."""


class RunDirError(IlcError):
    """A run directory is missing, not a run, or unreadable."""


class CorruptTrialError(IlcError):
    """A trial log file is truncated or corrupt; the message names the file."""


class PlantError(IlcError):
    """A plant in another process (``ilcframe.plant``) could not run a trial; nothing of that trial is committed."""


class PlantRefusedError(PlantError):
    """The plant refused a trial request before moving anything; ``reason`` is the protocol's error name
    (``limit``, ``shape``, ``non_finite``, ``unauthorized``, ``version``, ``experiment``, ...)."""

    def __init__(self, reason: str, detail: str):
        self.reason, self.detail = reason, detail
        super().__init__(f"the plant refused the request ({reason}): {detail}")


class PlantLostError(PlantError):
    """The plant did not answer in time or disconnected during a trial (after ``plant.retries`` retries)."""


class PlantReplyError(PlantError):
    """The plant sent a message that does not follow the protocol (docs/plant_protocol.md); ``problem`` says what
    was wrong with it. Nothing of the trial is committed."""

    def __init__(self, endpoint: str, what: str, problem: str):
        self.problem = problem
        super().__init__(f"the plant at {endpoint} sent a malformed reply to {what}: {problem}; the trial is not "
                         "committed. Fix the plant (or its link) and continue with "
                         "`python -m ilcframe resume=<run_dir>`")


class ContractError(IlcError):
    """An experiment or learner broke the contract of :mod:`ilcframe.experiment` (a declared metric missing from a
    record, a memory with other keys, shapes or dtypes than the learner's ``initial()``): a bug in that experiment."""


class DamagedFileError(IlcError, ValueError):
    """A file ilcframe reads (plan, camera, markers, image, run-dir file) is truncated, holds flipped bytes, the
    wrong JSON/YAML types, misses keys or has arrays of the wrong shape or dtype; the message names the file and
    what is damaged."""


class MissingFileError(IlcError, FileNotFoundError):
    """A file a config or command names does not exist; the message says how to make or find one."""
