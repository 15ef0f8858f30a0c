"""Config sections as validated frozen dataclasses.

``typed_section(section, Schema, "key")`` merges a config section over the dataclass ``Schema`` and instantiates
it. In that order it checks

1. that the section is a mapping (``learner=abc`` is refused, naming the keys the section takes);
2. types and unknown keys (OmegaConf, against the dataclass's annotations);
3. that a field annotated as a (nested) list of numbers holds numbers at that depth (OmegaConf itself lets a list or
   a mapping through as an element of ``list[float]``);
4. that every float in it, nested lists and sub-dataclasses included, is finite and at most :data:`MAX_MAGNITUDE`
   in size (no quantity here comes near it: a bigger one is a typo), unless its field opts out with
   ``field(metadata=NONFINITE_OK)`` because NaN or inf means something there (say so in the field's docs);
5. that every number lies in its field's declared range (``field = ranged(default, ge=..., gt=..., le=..., lt=...)``,
   the declarative way to state a count's, a limit's or a size's range; the config fuzzer reads the same
   declarations), before any ``__post_init__`` computes with it;
6. values, in the dataclass's ``__post_init__`` (with :func:`check`).

Every failure becomes a :class:`~ilcframe.errors.ConfigError` naming ``key.<field>``, what was given and what is
allowed; so does a ``TypeError`` or ``ValueError`` that a ``__post_init__`` raises on a value it did not expect.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ilcframe.errors import ConfigError

T = TypeVar("T")

#: the largest float magnitude a config value may have (a sanity bound; fields check their physical ranges)
MAX_MAGNITUDE = 1e15
#: field metadata of a float field where NaN or inf is a documented, meaningful value
NONFINITE_OK: dict[str, bool] = {"nonfinite_ok": True}
#: the full keys (``section.field``) of the fields seen by :func:`typed_section` that opt out of the finite check
NONFINITE_OK_KEYS: set[str] = set()


@dataclasses.dataclass(frozen=True)
class Range:
    """A numeric field's documented range: ``ge <= v`` / ``gt < v`` below, ``v <= le`` / ``v < lt`` above (None:
    unbounded on that side). ``None`` as the value itself always passes (an Optional field's "off")."""

    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None

    def contains(self, v: float) -> bool:
        return not ((self.ge is not None and v < self.ge) or (self.gt is not None and v <= self.gt)
                    or (self.le is not None and v > self.le) or (self.lt is not None and v >= self.lt))

    def text(self) -> str:
        """The range as the error message shows it: ``>= 1``, ``> 0 and <= 1``."""
        parts = [f"{op} {b:g}" for op, b in ((">=", self.ge), (">", self.gt), ("<=", self.le), ("<", self.lt))
                 if b is not None]
        return " and ".join(parts) or "any number"

    def outside(self, integer: bool) -> list[float]:
        """Values just outside each bound (for the config fuzzer): the nearest integers for an int field."""
        def step(b: float) -> float:
            return 1e-3 * max(1.0, abs(b))

        out: list[float] = []
        if self.ge is not None:
            out.append(math.ceil(self.ge) - 1 if integer else self.ge - step(self.ge))
        if self.gt is not None:
            out.append(math.floor(self.gt) if integer else self.gt)
        if self.le is not None:
            out.append(math.floor(self.le) + 1 if integer else self.le + step(self.le))
        if self.lt is not None:
            out.append(math.ceil(self.lt) if integer else self.lt)
        return out


def ranged(default: Any = dataclasses.MISSING, *, ge: float | None = None, gt: float | None = None,
           le: float | None = None, lt: float | None = None) -> Any:
    """A dataclass field whose value must lie in the given range: ``n_samples: int = ranged(2000, ge=1)``.
    :func:`typed_section` refuses a value outside it with a ConfigError naming the key and the range."""
    return dataclasses.field(default=default, metadata={"range": Range(ge=ge, gt=gt, le=le, lt=lt)})


def field_range(schema: Any, name: str) -> Range | None:
    """The declared :class:`Range` of field ``name`` of dataclass ``schema`` (None: none declared)."""
    if not (isinstance(schema, type) and dataclasses.is_dataclass(schema)):
        return None
    f = next((f for f in dataclasses.fields(schema) if f.name == name), None)
    return f.metadata.get("range") if f is not None else None


def check_ranges(node: Any, schema: Any, key: str) -> None:
    """Raise ``ConfigError`` (with :func:`check`) at the first number of ``node`` (the merged section as plain
    containers) outside its field's declared range, nested dataclasses (also in lists and mappings) included."""
    if not (isinstance(schema, type) and dataclasses.is_dataclass(schema)) or not isinstance(node, Mapping):
        return
    hints = _hints(schema)
    for f in dataclasses.fields(schema):
        if f.name not in node:
            continue
        value, sub = node[f.name], f"{key}.{f.name}"
        rng = f.metadata.get("range")
        if rng is not None and isinstance(value, (int, float)) and not isinstance(value, bool):
            check(rng.contains(value), sub, f"must be {rng.text()}, got {value!r}")
        for inner in _dataclasses_in(hints.get(f.name)):
            if isinstance(value, Mapping) and typing.get_origin(hints.get(f.name)) is not dict:
                check_ranges(value, inner, sub)
            elif isinstance(value, Mapping):
                for k, v in value.items():
                    check_ranges(v, inner, f"{sub}.{k}")
            elif isinstance(value, (list, tuple)):
                for i, v in enumerate(value):
                    check_ranges(v, inner, f"{sub}[{i}]")


def typed_section(cfg: DictConfig | Mapping[str, Any] | None, schema: type[T], key: str) -> T:
    """Convert config section ``key`` to the dataclass ``schema``, validating types and values.

    Unknown keys, wrong types and failed ``__post_init__`` checks become a :class:`ConfigError` naming
    ``key.<field>``. A ``ConfigError`` raised in ``__post_init__`` with a bare field name gets the prefix added.
    """
    if cfg is not None and not isinstance(cfg, (DictConfig, Mapping)):
        raise ConfigError(key, f"must be a mapping of keys, got {_shown(cfg)}", _keys_of(schema))
    opt_out = nonfinite_ok_fields(schema)
    NONFINITE_OK_KEYS.update(f"{key}.{f}" for f in opt_out)
    try:
        base = OmegaConf.structured(schema)
        writable(base)  # frozen dataclasses make read-only nodes; to_object makes the result frozen again
        merged = OmegaConf.merge(base, cfg if cfg is not None else {})
        # the values as given (a str field turns nan into "nan" on merging): their nesting, and no NaN anywhere
        given = OmegaConf.to_container(cfg if isinstance(cfg, DictConfig) else OmegaConf.create(cfg or {}),
                                       resolve=True)
        check_structure(given, schema, key)
        check_config_finite(given, key, opt_out)
        check_ranges(OmegaConf.to_container(merged, resolve=True), schema, key)
        return OmegaConf.to_object(merged)  # type: ignore[return-value]
    except ConfigError as e:
        sub = e.key if e.key == key or e.key.startswith(key + ".") else f"{key}.{_field_path(schema, e.key, cfg)}"
        raise ConfigError(sub, str(e).split(": ", 1)[1]) from None
    except OmegaConfBaseException as e:
        full = getattr(e, "full_key", None) or ""
        msg = getattr(e, "msg", None) or str(e).splitlines()[0]
        where = f"{key}.{full}" if full else key
        raise ConfigError(where, msg.splitlines()[0]) from None
    except (TypeError, ValueError, ArithmeticError) as e:  # a __post_init__ computing on a value it cannot take
        raise ConfigError(key, f"invalid value ({type(e).__name__}: {str(e).splitlines()[0] if str(e) else e!r})",
                          _keys_of(schema)) from None


def check_config_finite(node: Any, key: str, opt_out: frozenset[str] = frozenset()) -> None:
    """Raise ``ConfigError`` at the first NaN or infinite float in ``node`` (mappings and lists, recursively),
    except under the dotted field paths in ``opt_out``."""
    if isinstance(node, float) and not math.isfinite(node):
        raise ConfigError(key, f"must be a finite number, got {node}")
    if isinstance(node, (int, float)) and not isinstance(node, bool) and abs(node) > MAX_MAGNITUDE:
        raise ConfigError(key, f"{node:g} is out of any sensible range", f"|value| <= {MAX_MAGNITUDE:g}")
    if isinstance(node, Mapping):
        for k, v in node.items():
            sub = f"{key}.{k}"
            rel = sub.split(".", 1)[1] if "." in sub else sub
            if not any(rel == o or rel.startswith(o + ".") for o in opt_out):
                check_config_finite(v, sub, frozenset(o.split(".", 1)[1] for o in opt_out if o.startswith(f"{k}.")))
    elif isinstance(node, (list, tuple)):
        for i, v in enumerate(node):
            check_config_finite(v, f"{key}[{i}]", opt_out)


def check_structure(node: Any, hint: Any, key: str) -> None:
    """``node`` (plain containers) has the nesting the annotation ``hint`` asks for where OmegaConf does not check
    it: numbers, not lists or mappings, as the elements of ``list[float]``, ``list[list[float]]``, ``tuple[...]``."""
    if node is None or hint is None or hint is Any:
        return
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        if isinstance(node, Mapping):
            hints = _hints(hint)
            for f in dataclasses.fields(hint):
                if f.name in node:
                    check_structure(node[f.name], hints.get(f.name), f"{key}.{f.name}")
        return
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in args if a is not type(None)]
        if len(options) == 1:
            check_structure(node, options[0], key)
        return
    if hint in (float, int):
        if isinstance(node, (list, tuple, Mapping)):
            raise ConfigError(key, f"must be a number, got {_shown(node)}")
        return
    if origin in (list, tuple) and isinstance(node, (list, tuple)):
        items = args if origin is tuple and args and args[-1] is not Ellipsis else None
        for i, v in enumerate(node):
            element = (items[i] if i < len(items) else None) if items is not None else (args[0] if args else None)
            check_structure(v, element, f"{key}[{i}]")
    elif origin is dict and isinstance(node, Mapping) and len(args) == 2:
        for k, v in node.items():
            check_structure(v, args[1], f"{key}.{k}")


def _hints(schema: type) -> dict[str, Any]:
    try:
        return typing.get_type_hints(schema)
    except Exception:  # an annotation that cannot be resolved: nothing more to check against
        return {}


def nonfinite_ok_fields(schema: type, prefix: str = "") -> frozenset[str]:
    """The dotted paths of the fields of ``schema`` (and its nested dataclasses) marked with :data:`NONFINITE_OK`."""
    out: set[str] = set()
    if not dataclasses.is_dataclass(schema):
        return frozenset()
    hints = _hints(schema)
    for f in dataclasses.fields(schema):
        if f.metadata.get("nonfinite_ok"):
            out.add(prefix + f.name)
        for t in _dataclasses_in(hints.get(f.name)):
            out.update(nonfinite_ok_fields(t, f"{prefix}{f.name}."))
    return frozenset(out)


def _dataclasses_in(hint: Any) -> list[type]:
    if hint is None:
        return []
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return [hint]
    return [t for a in typing.get_args(hint) for t in _dataclasses_in(a)]


def _field_path(schema: type, name: str, given: Any) -> str:
    """The dotted path of field ``name`` inside ``schema``: a ``__post_init__`` check names its own field only, and
    one of a nested dataclass (``planner.search``) would lose its section. Where several nested dataclasses have the
    field, the one whose own values fail that check wins (two sections of one schema, ``learner.velocity_q_filter``
    and ``learner.torque_q_filter``), then the one the config ``given`` sets; a name found nowhere is returned as
    it is."""
    return (_find_field(schema, name, given) if dataclasses.is_dataclass(schema) else None) or name


def _find_field(schema: type, name: str, given: Any) -> str | None:
    if name in {f.name for f in dataclasses.fields(schema)}:
        return name
    found = []  # (nested schema, its config, path)
    hints = _hints(schema)
    for f in dataclasses.fields(schema):
        sub = hints.get(f.name)
        if isinstance(sub, type) and dataclasses.is_dataclass(sub):
            inner = given.get(f.name) if isinstance(given, (Mapping, DictConfig)) else None
            path = _find_field(sub, name, inner)
            if path is not None:
                found.append((sub, inner, f"{f.name}.{path}"))
    if len(found) <= 1:
        return found[0][2] if found else None

    def rank(c: tuple[type, Any, str]) -> tuple[bool, bool]:
        sub, inner, _ = c
        return _fails_on(sub, inner, name), isinstance(inner, (Mapping, DictConfig)) and name in inner

    return max(found, key=rank)[2]  # max keeps the first of equals


def _fails_on(schema: type, given: Any, name: str) -> bool:
    """Whether ``given`` alone, as a ``schema``, fails a check naming field ``name`` (only on the error path)."""
    try:
        base = OmegaConf.structured(schema)
        writable(base)
        OmegaConf.to_object(OmegaConf.merge(base, given if isinstance(given, (Mapping, DictConfig)) else {}))
    except ConfigError as e:
        return e.key.rpartition(".")[2] == name.rpartition(".")[2]
    except Exception:  # any other failure: no evidence for this candidate
        return False
    return False


def _keys_of(schema: type) -> str:
    if not dataclasses.is_dataclass(schema):
        return schema.__name__
    return "a mapping with keys " + ", ".join(f.name for f in dataclasses.fields(schema))


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def writable(node: Any) -> None:
    """Clear the read-only flag that frozen dataclasses give a structured config, recursively."""
    node._set_flag("readonly", None)
    if isinstance(node, DictConfig):
        for k in node.keys():
            child = node._get_node(k)
            if child is not None:
                writable(child)


def named_choice(section: Any, key: str, choices: Any) -> str:
    """The ``name`` of config section ``key``, which must be a mapping naming one of ``choices``."""
    if not isinstance(section, (DictConfig, Mapping)):
        raise ConfigError(key, f"must be a mapping with a 'name', got {_shown(section)}", ", ".join(sorted(choices)))
    name = section.get("name")
    if not isinstance(name, str) or name not in choices:
        raise ConfigError(f"{key}.name", f"unknown name {name!r}", ", ".join(sorted(choices)))
    return name


def check(cond: bool, key: str, problem: str, allowed: str | None = None) -> None:
    """Raise ``ConfigError(key, problem, allowed)`` unless ``cond``; for ``__post_init__`` validation."""
    if not cond:
        raise ConfigError(key, problem, allowed)
