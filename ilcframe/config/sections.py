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
5. values, in the dataclass's ``__post_init__`` (with :func:`check`).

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
        check_finite(given, key, opt_out)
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


def check_finite(node: Any, key: str, opt_out: frozenset[str] = frozenset()) -> None:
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
                check_finite(v, sub, frozenset(o.split(".", 1)[1] for o in opt_out if o.startswith(f"{k}.")))
    elif isinstance(node, (list, tuple)):
        for i, v in enumerate(node):
            check_finite(v, f"{key}[{i}]", opt_out)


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
    field, the one the config ``given`` sets wins; a name found nowhere is returned as it is."""
    return (_find_field(schema, name, given) if dataclasses.is_dataclass(schema) else None) or name


def _find_field(schema: type, name: str, given: Any) -> str | None:
    if name in {f.name for f in dataclasses.fields(schema)}:
        return name
    found = []  # (the config sets it, path)
    hints = _hints(schema)
    for f in dataclasses.fields(schema):
        sub = hints.get(f.name)
        if isinstance(sub, type) and dataclasses.is_dataclass(sub):
            inner = given.get(f.name) if isinstance(given, (Mapping, DictConfig)) else None
            path = _find_field(sub, name, inner)
            if path is not None:
                found.append((isinstance(inner, (Mapping, DictConfig)) and name in inner, f"{f.name}.{path}"))
    return max(found, key=lambda t: t[0])[1] if found else None  # max keeps the first of equals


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
