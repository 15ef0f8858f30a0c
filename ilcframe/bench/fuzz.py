"""``python -m ilcframe.bench fuzz``: bad config overrides against every experiment, counted by outcome.

For each experiment in ``conf/experiment/`` the config is composed once; an example then sets one leaf (a value,
or one element of a list) or one top-level section to a bad value of some type (strings, NaN, +-inf, 0, negative,
huge, empty and nested lists, mappings, null) and builds the run the way the CLI does: the override goes through
Hydra's override parser and is applied as Hydra applies it (``OmegaConf.update(..., merge=True)`` on the composed
config; a config-group name such as ``rig=...`` goes through a real composition), then
:meth:`~ilcframe.runner.manager.TrialManager.start` builds the experiment into a temporary run dir (no trial).

Range cases (:meth:`Target.range_cases`, 15 % of the examples): a numeric key set just outside its documented range,
which must be refused with a ConfigError naming the key. The range is the field's declared one
(:func:`ilcframe.config.sections.ranged`), read from the composed config's schema types; an undeclared int field
named as a count (:data:`COUNT_NAME`) or float field named as a limit, duration or size (:data:`LIMIT_NAME`) is
nonnegative by its name, unless :data:`SIGNED_NAMES` documents why not; a bool key must refuse a number.

Outcomes:

- ``built``:        the override was accepted and the run was built;
- ``validated``:    accepted by every check, the build stopped at its expensive stage (``--validate-only``:
                    :mod:`ilcframe.config.validate_only`; the whole-arm planner's search);
- ``slow``:         accepted, and the build was still running at the time limit (``--limit-s``): cut short;
- ``rejected``:     an :class:`~ilcframe.errors.IlcError` (the one allowed failure);
- ``traceback``:    any other exception: a bug;
- ``nonfinite``:    a NaN or infinite value was accepted (built, validated or slow) by a field that does not
                    document one as meaningful (:data:`ilcframe.config.sections.NONFINITE_OK_KEYS`): a bug;
- ``out_of_range``: a range case not refused by a ConfigError naming its key: a bug.

Prints one JSON line per outcome kind with its count and up to ``--show`` examples, then a total line.
Options: ``--examples N`` (default 5000), ``--seed S``, ``--limit-s T`` (default 2; 0: none),
``--experiments a,b``, ``--validate-only``. Each build runs in a forked child process, killed at the limit; every
check of a build runs before its slow part (the whole-arm planner plans last), so a short limit loses little; a
traceback met after the limit would be missed, and a build cut short with a NaN in it is given a second look of
``CONFIRM_S`` before it counts as ``nonfinite``. With ``--validate-only`` (what the tests use) each build stops
where its checks end, whatever the machine's speed, and runs with its temporary dir as the working directory (no
plan cache of the caller's is read or written); ``--limit-s`` is then only a guard against a hang.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import pickle
import re
import select
import shutil
import signal
import sys
import tempfile
import time
import traceback
from collections import Counter, defaultdict
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ilcframe.config.sections import NONFINITE_OK_KEYS, field_range
from ilcframe.config.store import check_flag_overrides, compose_config, conf_dir
from ilcframe.config.validate_only import ValidationComplete, validation_only
from ilcframe.errors import IlcError

#: bad values as Hydra override text, each with whether it is non-finite
BAD_VALUES: tuple[str, ...] = (
    "abc", "''", "nan", "inf", "-inf", "0", "-1", "-0.5", "1e300", "-1e300", "100000000000000000000",
    "[]", "[[]]", "[abc]", "[nan]", "[1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17]", "{a: 1}", "{}", "null", "true",
)
NONFINITE = {"nan", "inf", "-inf", "[nan]"}
#: bad values for one element of a list
BAD_ELEMENTS: tuple[str, ...] = ("abc", "nan", "inf", "-inf", "0", "-1", "1e300", "[]", "null", "{a: 1}")
BASE_OVERRIDES = ("campaign.progress=false",)
CLI_KEYS = ("resume",)
CONFIRM_S = 20.0  # the time limit of the second look at a build cut short with a non-finite value in it
OUTCOMES = ("built", "validated", "slow", "rejected", "traceback", "nonfinite", "out_of_range")
#: an undeclared int field with such a name is a count (or a seed, an index into a count): >= 0
COUNT_NAME = re.compile(r"^(n_|max_|min_)|iterations|count|samples|steps|every|decimation|batch|supersample|"
                        r"vertices|threads|retries|tries|candidates|contacts|swaps|seed|horizon|hidden|layers|order")
#: an undeclared float field with such a name is a limit, a tolerance, a duration or a size: >= 0
LIMIT_NAME = re.compile(r"limit|^max_|^min_|_max_|_min_|tol|cap_|_s$|"
                        r"(length|width|height|radius|square|gap|slop|residual|deviation)_m$")
#: field names matching the rules above whose documented range includes negative values, and why
SIGNED_NAMES = {
    "palm_height_m": "a height above the plate: a position, may lie below it",
    "finger_height_m": "a height above the plate: a position, may lie below it",
}
#: the values a bool key must refuse (OmegaConf itself would read them as true)
BAD_FLAGS = ("-1", "2")


@dataclass(frozen=True)
class Case:
    experiment: str
    override: str  # Hydra override text, e.g. "learner.kLP=nan"
    key: str
    nonfinite: bool
    #: a range case: the key that a ConfigError must name; ``rule`` says where its range comes from
    expect_key: str | None = None
    rule: str = ""


@dataclass(frozen=True)
class Outcome:
    kind: str
    case: Case
    detail: str
    seconds: float


def experiment_files() -> list[str]:
    """The experiments of ``conf/experiment/`` (file stems)."""
    return sorted(p.stem for p in (conf_dir() / "experiment").glob("*.yaml"))


class Target:
    """One experiment's composed config and the places a bad value can go."""

    def __init__(self, experiment: str):
        from omegaconf import OmegaConf

        from ilcframe.experiment import experiment_builder

        self.experiment = experiment
        self.overrides = [f"experiment={experiment}", *BASE_OVERRIDES]
        cfg = compose_config("config", self.overrides, return_hydra_config=True)
        experiment_builder(str(cfg.experiment_name))  # import the builder's module now, outside any time limit
        self.groups = {g for g in OmegaConf.to_container(cfg.hydra.runtime.choices) if "/" not in g and "@" not in g}
        with _open(cfg):
            del cfg["hydra"]
        self.cfg = cfg
        self._pickled = pickle.dumps(cfg)
        container = OmegaConf.to_container(cfg, resolve=True)
        self.sections = sorted(k for k, v in container.items() if isinstance(v, dict))
        self.leaves: list[str] = []
        self.lists: dict[str, int] = {}
        _walk(container, "", self.leaves, self.lists)
        # ``resume=`` is taken by the CLI before any composition (a run dir path, checked by ``resume()``)
        self.leaves = [k for k in self.leaves if k not in CLI_KEYS]
        self.range_cases = self._range_cases()

    def _range_cases(self) -> list[Case]:
        """Every range case of this experiment (module docstring), in key order."""
        from omegaconf import DictConfig, OmegaConf
        from omegaconf.nodes import BooleanNode, FloatNode, IntegerNode

        out = []
        for key in self.leaves:
            parent_key, _, name = key.rpartition(".")
            parent = OmegaConf.select(self.cfg, parent_key) if parent_key else self.cfg
            node = parent._get_node(name) if isinstance(parent, DictConfig) else None
            if isinstance(node, BooleanNode):
                where = f"{getattr(OmegaConf.get_type(parent), '__name__', '?')}.{name}"
                out += [Case(self.experiment, f"{key}={v}", key, False, key, f"bool ({where})") for v in BAD_FLAGS]
                continue
            if not isinstance(node, (IntegerNode, FloatNode)):
                continue
            integer = isinstance(node, IntegerNode)
            schema = OmegaConf.get_type(parent)
            declared = field_range(schema, name)
            where = f"{getattr(schema, '__name__', schema)}.{name}"
            if declared is not None:
                values, rule = declared.outside(integer), f"declared {declared.text()} ({where})"
            elif name not in SIGNED_NAMES and (COUNT_NAME if integer else LIMIT_NAME).search(name):
                values, rule = [-1 if integer else -1.0], f"by its name: >= 0 ({where})"
            else:
                continue
            out += [Case(self.experiment, f"{key}={v!r}", key, False, key, rule) for v in values]
        return out

    def case(self, rng: np.random.Generator) -> Case:
        """A random bad override: a range case (15 %), else a leaf (51 %), a list element (21 %) or a whole section
        (13 %)."""
        if self.range_cases and rng.random() < 0.15:
            return self.range_cases[rng.integers(len(self.range_cases))]
        u = rng.random()
        if u < 0.15 or not self.leaves:
            key = self.sections[rng.integers(len(self.sections))]
            value = BAD_VALUES[rng.integers(len(BAD_VALUES))]
            return Case(self.experiment, f"{key}={value}", key, value in NONFINITE)
        if u < 0.40 and self.lists:
            names = sorted(self.lists)
            key = names[rng.integers(len(names))]
            return self.element_case(key, int(rng.integers(self.lists[key])),
                                     BAD_ELEMENTS[rng.integers(len(BAD_ELEMENTS))])
        key = self.leaves[rng.integers(len(self.leaves))]
        value = BAD_VALUES[rng.integers(len(BAD_VALUES))]
        return Case(self.experiment, f"{key}={value}", key, value in NONFINITE)

    def element_case(self, key: str, index: int, value: str) -> Case:
        """``key`` (a list) with element ``index`` replaced by ``value``."""
        from omegaconf import OmegaConf

        items = OmegaConf.to_container(OmegaConf.select(self.cfg, key), resolve=True)
        text = [_hydra_text(v) for v in items]
        text[index] = value
        return Case(self.experiment, f"{key}=[{','.join(text)}]", key, value in NONFINITE)

    def build(self, case: Case, limit_s: float, validate_only: bool = False) -> Outcome:
        """Apply ``case`` as the CLI would and build the run in a temporary dir, in a forked child process (so a
        build cut short at ``limit_s`` leaves nothing half-done in this one); ``limit_s <= 0``: here, no limit.
        ``validate_only``: the build stops where its checks end (module docstring); ``limit_s`` is a hang guard."""
        t0 = time.perf_counter()
        if limit_s <= 0:
            kind, detail = self._build_here(case, validate_only)
        else:
            kind, detail = _in_child(lambda: self._build_here(case, validate_only), limit_s)
        if kind == "slow" and case.nonfinite and not validate_only and self._lands_nonfinite(case):
            if limit_s < CONFIRM_S:  # cut short with a NaN still in: accepted, or the checks just slow (load)?
                kind, detail = self.build(case, CONFIRM_S).kind, detail
            else:
                kind = "nonfinite"
        if case.expect_key is not None and not (kind == "rejected" and names_key(detail, case.expect_key)):
            kind, detail = "out_of_range", f"{kind}: {detail or 'accepted'} (range {case.rule})"
        return Outcome(kind, case, detail, time.perf_counter() - t0)

    def _lands_nonfinite(self, case: Case) -> bool:
        try:
            return _nonfinite_accepted(case, self.configured(case))
        except IlcError:  # refused before the build's slow part: the child would have been rejected
            return False
        except Exception:  # a bug: the second look (in a child) reports it as a traceback
            return True

    def configured(self, case: Case) -> Any:
        """The composed config with ``case`` applied, as the CLI would have it (raises IlcError as it would)."""
        from omegaconf import OmegaConf

        root = case.override.split("=", 1)[0]
        if root in self.groups:
            cfg = compose_config("config", [*self.overrides, case.override])
            if "hydra" in cfg:
                with _open(cfg):
                    del cfg["hydra"]
            return cfg
        cfg = pickle.loads(self._pickled)  # a fresh deep copy (DictConfig.copy() is shallow), fast
        OmegaConf.set_struct(cfg, True)
        _apply_override(cfg, case.override)
        return cfg

    def _build_here(self, case: Case, validate_only: bool = False) -> tuple[str, str]:
        from ilcframe.runner.manager import TrialManager

        tmp = Path(tempfile.mkdtemp(prefix="ilcframe-fuzz-"))
        cwd = Path.cwd()
        cfg = None
        try:
            cfg = self.configured(case)
            if validate_only:  # relative paths (the plan cache) resolve in the empty temporary dir
                os.chdir(tmp)
                with validation_only():
                    TrialManager.start(tmp / "run", cfg)
            else:
                TrialManager.start(tmp / "run", cfg)
            return ("nonfinite" if _nonfinite_accepted(case, cfg) else "built"), ""
        except ValidationComplete as e:
            return ("nonfinite" if _nonfinite_accepted(case, cfg) else "validated"), str(e)
        except IlcError as e:
            return "rejected", str(e).splitlines()[0]
        except Exception as e:  # the point of the fuzzer: anything else is a bug
            return "traceback", f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''} (at {_where(e)})"
        finally:
            os.chdir(cwd)
            shutil.rmtree(tmp, ignore_errors=True)


def names_key(detail: str, key: str) -> bool:
    """Whether an IlcError's first line ``detail`` is a ConfigError naming ``key``: the key itself, or a key of its
    section (an ancestor or a sibling: a check relating two fields) with the field's name in the message."""
    m = re.match(r"config key '([^']+)': (.*)", detail)
    if not m:
        return False
    named, problem = m.groups()
    if named == key:
        return True
    section, _, field = key.rpartition(".")
    related = key.startswith(named + ".") or named.rpartition(".")[0] == section or named.startswith(section + ".")
    return related and (named.endswith("." + field) or re.search(rf"\b{re.escape(field)}\b", problem) is not None)


def _in_child(fn: Any, limit_s: float) -> tuple[str, str]:
    """``fn()`` (returning ``(kind, detail)``) in a forked child; ``("slow", ...)`` if it runs past ``limit_s``."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: report and leave at once, running no cleanup of the parent's
        os.close(read)
        try:
            result = fn()
        except BaseException as e:
            result = ("traceback", f"{type(e).__name__}: {e}")
        os.write(write, json.dumps(result).encode())
        os._exit(0)
    os.close(write)
    deadline = time.monotonic() + limit_s
    chunks = []
    try:
        while True:
            ready, _, _ = select.select([read], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                os.kill(pid, signal.SIGKILL)
                return "slow", f"still building after {limit_s} s"
            chunk = os.read(read, 65536)
            if not chunk:
                break
            chunks.append(chunk)
    finally:
        os.close(read)
        os.waitpid(pid, 0)
    if not chunks:
        return "traceback", "the build killed its process (no result)"
    kind, detail = json.loads(b"".join(chunks))
    return kind, detail


def _where(e: BaseException) -> str:
    """The innermost frame of ilcframe's own code in ``e``'s traceback, as ``path:line``."""
    frames = [f for f in traceback.extract_tb(e.__traceback__) if "/ilcframe/" in f.filename]
    return f"{frames[-1].filename.split('/ilcframe/', 1)[1]}:{frames[-1].lineno}" if frames else "?"


def _nonfinite_accepted(case: Case, cfg: Any) -> bool:
    """A non-finite value went into a field that does not document one, and landed there as a number (a str
    field takes ``nan`` as the text "nan", e.g. a task's name)."""
    if not case.nonfinite or any(case.key == k or case.key.startswith(k + ".") for k in NONFINITE_OK_KEYS):
        return False
    from omegaconf import OmegaConf

    node = OmegaConf.select(cfg, case.key)
    return _has_nonfinite(OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else node)


def _has_nonfinite(node: Any) -> bool:
    if isinstance(node, float):
        return not math.isfinite(node)
    if isinstance(node, dict):
        return any(_has_nonfinite(v) for v in node.values())
    if isinstance(node, list):
        return any(_has_nonfinite(v) for v in node)
    return False


def _walk(node: Any, prefix: str, leaves: list[str], lists: dict[str, int]) -> None:
    for k, v in node.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            _walk(v, key + ".", leaves, lists)
            continue
        leaves.append(key)
        if isinstance(v, list) and v and all(not isinstance(x, (dict, list)) for x in v):
            lists[key] = len(v)


def _hydra_text(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, (int, float)):
        return repr(v)
    return f"'{v}'"


def _apply_override(cfg: Any, line: str) -> None:
    """Apply one override line to the composed ``cfg`` exactly as Hydra's config loader does."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    from ilcframe.errors import ConfigError

    try:
        overrides = OverridesParser.create().parse_overrides([line])
        ConfigLoaderImpl._apply_overrides_to_config(overrides, cfg)
    except HydraException as e:  # compose_config reports these the same way
        raise ConfigError("overrides", str(e).splitlines()[0], "python -m ilcframe --help") from None
    check_flag_overrides(cfg, [line])  # as compose_config does after composing


@contextlib.contextmanager
def _open(cfg: Any) -> Iterator[None]:
    from omegaconf import open_dict

    with open_dict(cfg):
        yield


def run(n_examples: int, seed: int, limit_s: float, experiments: Sequence[str] | None = None,
        progress: bool = False, validate_only: bool = False) -> list[Outcome]:
    """``n_examples`` random cases spread over ``experiments`` (default: all), each built once."""
    names = list(experiments or experiment_files())
    rng = np.random.default_rng(seed)
    targets: dict[str, Target] = {}
    out = []
    for i in range(n_examples):
        name = names[i % len(names)]
        if name not in targets:
            targets[name] = Target(name)
        out.append(targets[name].build(targets[name].case(rng), limit_s, validate_only))
        if progress and out[-1].kind in ("traceback", "nonfinite", "out_of_range"):
            o = out[-1]
            print(f"fuzz: {o.kind}: {o.case.experiment} {o.case.override}: {o.detail}", file=sys.stderr, flush=True)
        if progress and (i + 1) % 100 == 0:
            print(f"fuzz: {i + 1}/{n_examples} {dict(Counter(o.kind for o in out))}", file=sys.stderr, flush=True)
    return out


def main(argv: list[str]) -> None:
    import logging

    from ilcframe.bench._util import emit

    p = argparse.ArgumentParser(prog="python -m ilcframe.bench fuzz")
    p.add_argument("--examples", type=int, default=5000)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--limit-s", type=float, default=2.0)
    p.add_argument("--experiments", default="")
    p.add_argument("--show", type=int, default=5)
    p.add_argument("--validate-only", action="store_true")
    a = p.parse_args(argv)
    logging.disable(logging.WARNING)  # the builds' own warnings would drown the counts
    names = [n for n in a.experiments.split(",") if n] or None
    t0 = time.perf_counter()
    outcomes = run(a.examples, a.seed, a.limit_s, names, progress=True, validate_only=a.validate_only)
    counts = Counter(o.kind for o in outcomes)
    by_kind: dict[str, list[Outcome]] = defaultdict(list)
    for o in outcomes:
        by_kind[o.kind].append(o)
    for kind in OUTCOMES:
        shown = [{"experiment": o.case.experiment, "override": o.case.override, "detail": o.detail[:200]}
                 for o in by_kind[kind][: a.show]]
        emit("fuzz_outcome", outcome=kind, count=counts.get(kind, 0), examples=shown)
    per_exp = Counter(o.case.experiment for o in outcomes)
    emit("fuzz", examples=len(outcomes), seed=a.seed, limit_s=a.limit_s, validate_only=a.validate_only,
         counts=dict(counts),
         per_experiment=dict(per_exp), wall_s=round(time.perf_counter() - t0, 1))
