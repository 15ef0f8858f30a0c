"""The plan the learning campaign consumes, and its versioned files (JSON + npz).

:class:`Plan` holds the references on the plan's time grid t_i = i dt, i = 0..N-1 (the paper's T = 6.01 s at
dt = 0.01 s gives N = 602); all arrays are time-first. A plan file is a pair ``<stem>.json`` (format version,
task, seed, the rig and object configs it was planned for and their hashes, the subgoals of the chosen
contact-state sequence, the search statistics, the npz's SHA-256) and ``<stem>.npz`` (the arrays).
:func:`load_plan` refuses, with :class:`~ilcframe.errors.PlanMismatchError`, a plan made for another rig or
object configuration than the one given (the hash is the SHA-256 of the validated config as canonical JSON, so
defaults spelled out or left implicit hash alike), naming the differing keys.

The manipulation modes are stored as :class:`~ilcframe.wholearm.mechanics.modes.ManipulationMode` ints and the
fingers as 0 left / 1 right, with their names in ``mode_names`` and ``finger_names``; a file whose names differ
from this ilcframe's is refused. A file that names the control-mode swaps ``n_switches``, ``switch_subgoals`` and
``task.goal.min_mode_switches`` is read with those keys named ``n_swaps``, ``swap_subgoals`` and
``task.goal.min_swaps`` (:data:`RENAMED_INFO_KEYS`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ilcframe.errors import DamagedFileError, MissingFileError, PlanMismatchError
from ilcframe.experiment import typed_section
from ilcframe.rundir.atomic import write_bytes_atomic
from ilcframe.wholearm.mechanics.layout import FINGERS, ObjectConfig, RigConfig
from ilcframe.wholearm.mechanics.modes import ManipulationMode
from ilcframe.wholearm.planning.features import Feature

PLAN_FORMAT = "ilcframe.plan"
PLAN_VERSION = 1
#: keys that plan files may hold under another name: (path in the JSON object) -> the key's name in this ilcframe
RENAMED_INFO_KEYS = {
    ("n_switches",): "n_swaps",
    ("switch_subgoals",): "swap_subgoals",
    ("task", "goal", "min_mode_switches"): "min_swaps",
}


@dataclass(frozen=True)
class Plan:
    """References for whole-arm learning on the grid ``t`` (N,) s.

    velocity_finger (N,) int8: 0 left / 1 right is velocity-controlled at t_i (the other is
    torque-controlled); theta_v (N,) rad, thetadot_v (N,) rad/s: the velocity finger's joint reference
    (absolute link angle); tau_trial1 (N,), tau_trial2 (N,) N m: the torque finger's reference torque for
    trials 1 and 2 (they differ at
        every sample, so the gradient law's first difference exists);
    tau_range (N, 2) N m: [tau_min, tau_max] of the torque finger (eqs. 2-3); NaN where no quasi-static range
        exists (inside some dynamic/caging parts);
    manipulation_mode (N,) int8: a :class:`~ilcframe.wholearm.mechanics.modes.ManipulationMode` (0 quasi-static,
        1 dynamic, 2 caging);
    object_pose (N, 3): desired object pose (x m, y m, phi rad) of the object frame;
    switch_times (K,) s: times of the control-mode swaps, where the velocity finger changes (the first sample of
        the new assignment).
    """

    t: np.ndarray
    velocity_finger: np.ndarray
    theta_v: np.ndarray
    thetadot_v: np.ndarray
    tau_trial1: np.ndarray
    tau_trial2: np.ndarray
    tau_range: np.ndarray
    manipulation_mode: np.ndarray
    object_pose: np.ndarray
    switch_times: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.t)
        for f in dataclasses.fields(self):
            a = getattr(self, f.name)
            if f.name != "switch_times" and (a.ndim == 0 or a.shape[0] != n):
                raise ValueError(f"Plan.{f.name} has shape {a.shape}; its first axis must be N = {n}")
        if self.tau_range.shape != (n, 2) or self.object_pose.shape != (n, 3):
            raise ValueError("Plan.tau_range must be (N, 2) and Plan.object_pose (N, 3)")

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    @property
    def torque_finger(self) -> np.ndarray:
        """(N,) int8: 1 - velocity_finger."""
        return (1 - self.velocity_finger).astype(np.int8)

    def mode_names(self) -> np.ndarray:
        """(N,) the manipulation mode of each sample by name."""
        return np.array(ManipulationMode.labels(), dtype=object)[self.manipulation_mode]


@dataclass
class PlanBundle:
    """A :class:`Plan` with what made it.

    ``info``: JSON-serialisable metadata (task, planner config, seed, rig/object configs and hashes, the
    path's subgoals with their contacts, the network, search statistics). ``details``: extra time-first arrays
    for validation and figures: ``theta`` (N, 2) both planned joint angles, ``qdot`` (N, 5) the planned rates,
    ``edge`` (N,) the path motion each sample belongs to, ``kind_code`` (N,) how it was made (index into
    :data:`ilcframe.wholearm.planning.planner.PIECE_KINDS`), ``subgoal_time`` (K+1,), ``subgoal_q`` (K+1, 5).
    """

    plan: Plan
    info: dict[str, Any]
    details: dict[str, np.ndarray] = field(default_factory=dict)


def feature_row(f: Feature) -> list:
    """A contact feature as a JSON row [body, finger, owner, vertex, edge]."""
    return [f.body, f.finger, f.owner, f.vertex, f.edge]


def features_from_rows(rows: list[list] | None) -> tuple[Feature, ...]:
    """Features from the JSON rows of :func:`feature_row`."""
    return tuple(
        Feature(r[0], None if r[1] is None else int(r[1]), r[2], int(r[3]), int(r[4])) for r in rows or []
    )


# ---------------------------------------------------------------------------------------------- hashing
def _canonical(d: Any) -> str:
    return json.dumps(d, sort_keys=True, separators=(",", ":"), default=float)


def config_dict(section: Any, schema: type) -> dict[str, Any]:
    """The validated config (a RigConfig / ObjectConfig, or a section to validate) as a plain dict."""
    obj = section if isinstance(section, schema) else typed_section(section, schema, schema.__name__)
    return json.loads(_canonical(dataclasses.asdict(obj)))


def config_hash(section: Any, schema: type) -> str:
    """SHA-256 (hex) of the validated config as canonical JSON."""
    return hashlib.sha256(_canonical(config_dict(section, schema)).encode()).hexdigest()


def _diff(a: Any, b: Any, prefix: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _diff(a.get(k), b.get(k), f"{prefix}.{k}" if prefix else str(k))
        return out
    return [] if a == b else [prefix]


# ---------------------------------------------------------------------------------------------- files
def _paths(stem: str | Path) -> tuple[Path, Path]:
    stem = Path(stem)
    if stem.suffix in (".json", ".npz"):
        stem = stem.with_suffix("")
    return stem.with_suffix(".json"), stem.with_suffix(".npz")


def save_plan(bundle: PlanBundle, stem: str | Path) -> tuple[Path, Path]:
    """Write ``<stem>.npz`` then ``<stem>.json`` (each atomically); returns their paths."""
    jpath, npath = _paths(stem)
    arrays = {f"plan.{f.name}": np.asarray(getattr(bundle.plan, f.name)) for f in dataclasses.fields(Plan)}
    arrays.update({f"details.{k}": np.asarray(v) for k, v in bundle.details.items()})
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    blob = buf.getvalue()
    npath.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(npath, blob)
    meta = {
        "format": PLAN_FORMAT,
        "version": PLAN_VERSION,
        "npz": npath.name,
        "npz_sha256": hashlib.sha256(blob).hexdigest(),
        "arrays": {k: list(v.shape) for k, v in arrays.items()},
        "mode_names": list(ManipulationMode.labels()),
        "finger_names": list(FINGERS),
        **bundle.info,
    }
    write_bytes_atomic(jpath, (json.dumps(meta, indent=1, default=_json_default) + "\n").encode())
    return jpath, npath


def _plan_arrays(npath: Path, blob: bytes) -> tuple[Plan, dict[str, np.ndarray]]:
    """The Plan and all arrays of a plan's npz; DamagedFileError naming what is wrong."""
    try:
        with np.load(io.BytesIO(blob), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as e:
        raise DamagedFileError(f"plan file {npath} is damaged: not a readable array archive ({e})") from None
    missing = [f.name for f in dataclasses.fields(Plan) if f"plan.{f.name}" not in arrays]
    if missing:
        raise DamagedFileError(f"plan file {npath} is damaged: arrays {missing} are missing")
    wrong = [k for k, a in arrays.items() if k.startswith("plan.") and a.dtype.kind not in "biuf"]
    if wrong:
        raise DamagedFileError(f"plan file {npath} is damaged: arrays {wrong} are not numeric")
    try:
        plan = Plan(**{f.name: arrays[f"plan.{f.name}"] for f in dataclasses.fields(Plan)})
    except (ValueError, TypeError) as e:
        raise DamagedFileError(f"plan file {npath} is damaged: {e}") from None
    return plan, arrays


def _json_default(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON-serialisable: {type(x).__name__}")


def read_info(stem: str | Path) -> dict[str, Any]:
    """The JSON half of a plan file, its keys named as this ilcframe names them (:data:`RENAMED_INFO_KEYS`); no
    checks beyond the format and the mode and finger names."""
    jpath, _ = _paths(stem)
    if not jpath.is_file():
        raise MissingFileError(
            f"plan file {jpath} does not exist; make one with `python -m ilcframe.plan task=...`"
        )
    try:
        info = json.loads(jpath.read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise DamagedFileError(f"plan file {jpath} is damaged: not readable JSON ({e})") from None
    if not isinstance(info, dict):
        raise DamagedFileError(f"plan file {jpath} is damaged: a JSON {type(info).__name__}, expected an object")
    if info.get("format") != PLAN_FORMAT:
        raise PlanMismatchError(f"{jpath} is not an ilcframe plan file (format {info.get('format')!r})")
    if info.get("version") != PLAN_VERSION:
        raise PlanMismatchError(
            f"{jpath} has plan format version {info.get('version')}, this ilcframe reads version "
            f"{PLAN_VERSION}; "
            "re-plan with `python -m ilcframe.plan`"
        )
    for key, kind in (("npz_sha256", str), ("rig_hash", str), ("object_hash", str), ("arrays", dict)):
        if not isinstance(info.get(key), kind):
            raise DamagedFileError(f"plan file {jpath} is damaged: '{key}' should be a JSON "
                                   f"{'string' if kind is str else 'object'}, got {info.get(key)!r:.60}")
    for key, names in (("mode_names", ManipulationMode.labels()), ("finger_names", FINGERS)):
        if key in info and info[key] != list(names):
            raise PlanMismatchError(
                f"plan file {jpath} numbers its {key.split('_')[0]}s {info[key]!r:.80}, this ilcframe numbers them "
                f"{list(names)}; re-plan with `python -m ilcframe.plan task=...`"
            )
    return _renamed(info)


def _renamed(info: dict[str, Any]) -> dict[str, Any]:
    """``info`` with the keys of :data:`RENAMED_INFO_KEYS` under their names (where the new name is not set)."""
    for path, name in RENAMED_INFO_KEYS.items():
        parent: Any = info
        for k in path[:-1]:
            parent = parent.get(k) if isinstance(parent, dict) else None
        if isinstance(parent, dict) and path[-1] in parent:
            value = parent.pop(path[-1])
            if parent.get(name) is None:
                parent[name] = value
    return info


def load_plan(stem: str | Path, rig: Any = None, obj: Any = None) -> PlanBundle:
    """Load a plan file; if ``rig`` / ``obj`` (RigConfig / ObjectConfig or config sections) are given, refuse
    with PlanMismatchError a plan made for another configuration, naming the keys that differ."""
    jpath, npath = _paths(stem)
    info = read_info(jpath)
    for what, given, schema in (("rig", rig, RigConfig), ("object", obj, ObjectConfig)):
        if given is None:
            continue
        h = config_hash(given, schema)
        if h != info[f"{what}_hash"]:
            keys = _diff(info.get(f"{what}_config", {}), config_dict(given, schema))
            raise PlanMismatchError(
                f"plan {jpath} was made for another {what} configuration "
                f"({info.get(f'{what}_name')!r}, hash {info[f'{what}_hash'][:12]}) than the one given "
                f"(hash {h[:12]}); differing keys: {', '.join(keys[:12]) or 'unknown'}. "
                f"Re-plan for this {what} with `python -m ilcframe.plan task=...` or load the plan with the "
                f"{what} config it was made for"
            )
    try:
        blob = npath.read_bytes()
    except OSError as e:
        raise MissingFileError(f"plan file {npath} (the arrays of {jpath.name}) is missing or unreadable ({e})") \
            from None
    if hashlib.sha256(blob).hexdigest() != info["npz_sha256"]:
        raise PlanMismatchError(
            f"{npath} does not match {jpath.name} (SHA-256 differs): the plan files are corrupt"
        )
    plan, arrays = _plan_arrays(npath, blob)
    details = {k.split(".", 1)[1]: v for k, v in arrays.items() if k.startswith("details.")}
    info = {k: v for k, v in info.items() if k not in ("format", "version", "npz", "npz_sha256", "arrays")}
    return PlanBundle(plan, info, details)
