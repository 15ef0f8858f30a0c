"""Config sections as validated frozen dataclasses.

``typed_section(section, Schema, "key")`` merges a config section over the dataclass ``Schema`` and instantiates
it, so OmegaConf checks types and unknown keys and the dataclass's ``__post_init__`` checks values (with
:func:`check`). Every failure becomes a :class:`~ilcframe.errors.ConfigError` naming ``key.<field>``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ilcframe.errors import ConfigError

T = TypeVar("T")


def typed_section(cfg: DictConfig | Mapping[str, Any] | None, schema: type[T], key: str) -> T:
    """Convert config section ``key`` to the dataclass ``schema``, validating types and values.

    Unknown keys, wrong types and failed ``__post_init__`` checks become a :class:`ConfigError` naming
    ``key.<field>``. A ``ConfigError`` raised in ``__post_init__`` with a bare field name gets the prefix added.
    """
    try:
        base = OmegaConf.structured(schema)
        writable(base)  # frozen dataclasses make read-only nodes; to_object makes the result frozen again
        merged = OmegaConf.merge(base, cfg if cfg is not None else {})
        return OmegaConf.to_object(merged)  # type: ignore[return-value]
    except ConfigError as e:
        sub = e.key if e.key.startswith(key + ".") else f"{key}.{e.key}"
        raise ConfigError(sub, str(e).split(": ", 1)[1]) from None
    except OmegaConfBaseException as e:
        full = getattr(e, "full_key", None) or ""
        msg = getattr(e, "msg", None) or str(e).splitlines()[0]
        where = f"{key}.{full}" if full else key
        raise ConfigError(where, msg.splitlines()[0]) from None


def writable(node: Any) -> None:
    """Clear the read-only flag that frozen dataclasses give a structured config, recursively."""
    node._set_flag("readonly", None)
    if isinstance(node, DictConfig):
        for k in node.keys():
            child = node._get_node(k)
            if child is not None:
                writable(child)


def check(cond: bool, key: str, problem: str, allowed: str | None = None) -> None:
    """Raise ``ConfigError(key, problem, allowed)`` unless ``cond``; for ``__post_init__`` validation."""
    if not cond:
        raise ConfigError(key, problem, allowed)
