"""The learner factory: ILC laws by name, each a config dataclass and a builder.

An experiment declares what it knows about its plant (:class:`PlantModel`: the trial length N, the number of
inputs m, the sample time, optionally a lifted model G) and asks for the law its config names::

    learner = build_learner(cfg.get("learner"), PlantModel(n_samples=N, n_inputs=1, dt=dt, lifted=G, shift=1))

``learner.name`` picks a :class:`LawSpec` (name -> config dataclass, builder); the rest of the section is typed
with that law's dataclass (:func:`~ilcframe.config.sections.typed_section`), so a key of another law is refused
naming the key. A builder ``build(cfg, plant) -> Learner`` returns an object with ``initial()`` and a pure
``update(memory, record, k)`` (the contract of :mod:`ilcframe.experiment`): all state in the memory mapping.
A law that needs a model (``LawSpec.needs_model``) refuses a plant that declares none.

Laws are offered like experiments: through the entry-point group ``ilcframe.learners`` of any installed package
(``name = "module:SPEC"``, a :class:`LawSpec`, or ``name = "module:register"``, a callable returning one), or
in-process with :func:`register_law`. ilcframe's own (:mod:`ilcframe.learning.learners`,
:mod:`~ilcframe.learning.lifted_laws`, :mod:`~ilcframe.learning.model_free`, :mod:`~ilcframe.learning.linearised`)
are entry points of its ``pyproject.toml``. Only the asked-for module is imported. A law that needs a model
(``LawSpec.needs_model``) is refused for a plant that declares none of ``lifted``, ``state_space`` and
``linearised``; its builder refuses a plant that lacks the one it uses.

Composition (Hydra) sees one schema for an experiment's ``learner`` section, :func:`learner_section`: ``name``
and the keys of every law it offers, each with its law's default (laws sharing a key must agree on its default).
:func:`learner_config` then keeps the chosen law's keys and refuses another law's key unless it still holds that
schema default (e.g. ``learner.name=norm_optimal learner.kLD=2`` is refused naming ``learner.kLD``).

Lifted signals are stacked time-first: the (N, m) array ``u`` is the vector ``u.reshape(-1)`` =
[u(0, 0..m-1), u(1, 0..m-1), ...] (:func:`ilcframe.learning.lifted.to_lifted`).
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from ilcframe.config.sections import typed_section
from ilcframe.errors import ConfigError
from ilcframe.experiment import Learner

__all__ = ["ENTRY_POINT_GROUP", "LawSpec", "PlantModel", "build_learner", "law_names", "law_spec", "learner_config",
           "learner_section", "make_learner", "register_law"]

#: the entry-point group through which packages offer learning laws: ``name = "module:SPEC"`` or ``"module:register"``
ENTRY_POINT_GROUP = "ilcframe.learners"


@dataclass(frozen=True)
class PlantModel:
    """What an experiment declares about the plant its learner acts on.

    ``lifted`` is the model G ((N - shift) p, (N - shift) m) from the inputs u(0..N-shift-1) to the outputs
    y(shift..N-1) (the error e = r - y), signals stacked time-first; an array, or a callable returning one (so
    an experiment whose law needs no model never computes it), or None (no model: model-based laws refuse).
    """

    n_samples: int  # N, samples per trial
    n_inputs: int  # m, feedforward channels
    dt: float  # sample time, s
    lifted: np.ndarray | Callable[[], np.ndarray] | None = None
    shift: int = 0  # relative degree: u(t) first reaches y(t + shift)
    n_outputs: int | None = None  # p, error channels (None: m)
    memory_key: str = "feedforward"  # the memory entry (N, m) the learner learns
    error_signal: str = "error"  # the record signal (N, p) it learns from
    #: the discrete LTI realisation (A, B, C, D) behind ``lifted`` (or a callable returning it), for laws that use
    #: the structure (sparse QPs, Riccati recursions) instead of the dense lifted matrix; None: not declared
    state_space: tuple[np.ndarray, ...] | Callable[[], tuple[np.ndarray, ...]] | None = None
    #: the lifted model along a trajectory, ``linearised(x) -> G`` (shape as ``lifted``), for a nonlinear or
    #: time-varying plant (the plant's Jacobians along x); x is the record's signal ``trajectory_signal`` (N, .),
    #: which a law keeps in its memory so that a resumed campaign rebuilds the same G; None: not declared
    linearised: Callable[[np.ndarray], np.ndarray] | None = None
    trajectory_signal: str = "measured"

    @property
    def shape(self) -> tuple[int, int]:
        """(N, m): the learned feedforward's shape."""
        return (self.n_samples, self.n_inputs)

    @property
    def outputs(self) -> int:
        return self.n_inputs if self.n_outputs is None else self.n_outputs

    def lifted_model(self) -> np.ndarray | None:
        """G as an array (computed now if the experiment gave a callable), checked against N, m, p and shift."""
        if self.lifted is None:
            return None
        G = np.asarray(self.lifted() if callable(self.lifted) else self.lifted, dtype=float)
        n = self.n_samples - self.shift
        want = (n * self.outputs, n * self.n_inputs)
        if G.shape != want:
            raise ValueError(f"the plant's lifted model is {G.shape}, but N = {self.n_samples}, m = {self.n_inputs}, "
                             f"p = {self.outputs}, shift = {self.shift} need {want}")
        return G

    def realisation(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """(A, B, C, D) as float arrays (computed now if the experiment gave a callable), or None."""
        if self.state_space is None:
            return None
        A, B, C, D = self.state_space() if callable(self.state_space) else self.state_space
        return tuple(np.atleast_2d(np.asarray(x, dtype=float)) for x in (A, B, C, D))  # type: ignore[return-value]


@dataclass(frozen=True)
class LawSpec:
    """One learning law: its name (``learner.name``), its config dataclass (with a ``name`` field) and its builder."""

    name: str
    config: type
    build: Callable[[Any, PlantModel], Learner]
    needs_model: bool = False
    description: str = ""


_REGISTRY: dict[str, LawSpec] = {}


def register_law(spec: LawSpec) -> LawSpec:
    """Register ``spec`` in this process (a notebook, a test); it takes precedence over an entry point."""
    if spec.name in _REGISTRY and _REGISTRY[spec.name] is not spec:
        raise RuntimeError(f"learning law '{spec.name}' registered twice")
    _REGISTRY[spec.name] = spec
    return spec


def _entry_points() -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def law_names() -> list[str]:
    """Every law on offer (registered here or through entry points), importing none of them."""
    return sorted(set(_REGISTRY) | set(_entry_points()))


def law_spec(name: Any, key: str = "learner") -> LawSpec:
    """The law named ``name``: imports only the module that offers it. ConfigError naming ``<key>.name`` for a
    name nobody offers, listing the names on offer."""
    from ilcframe.config.store import _did_you_mean

    if isinstance(name, str) and name in _REGISTRY:
        return _REGISTRY[name]
    eps = _entry_points()
    if not isinstance(name, str) or name not in eps:
        names = law_names()
        hint = _did_you_mean(name, names) if isinstance(name, str) else ""
        raise ConfigError(f"{key}.name", f"unknown learner {name!r}{hint}", ", ".join(names) or "none")
    ep = eps[name]
    try:
        obj = ep.load()
    except (ImportError, AttributeError) as e:
        raise ConfigError(f"{key}.name", f"learner {name!r} is offered by entry point {ep.value!r}, which cannot be "
                          f"loaded: {e}", "reinstall the package that provides it") from None
    spec = obj if isinstance(obj, LawSpec) else obj() if callable(obj) else None
    if not isinstance(spec, LawSpec) or spec.name != name:
        raise ConfigError(f"{key}.name", f"entry point {ep.value!r} of learner {name!r} gives no LawSpec named "
                          f"{name!r}", "a LawSpec, or a callable returning one")
    return spec


def _fields(schema: type) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(schema)}


def _default(f: dataclasses.Field) -> Any:
    value = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
    return OmegaConf.to_container(OmegaConf.structured(value)) if dataclasses.is_dataclass(value) else value


def learner_section(names: Sequence[str], default: str, cls_name: str = "LearnerSection",
                    module: str | None = None) -> type:
    """The schema an experiment registers for its ``learner`` section (composition type-checks against it):
    ``name`` (default ``default``) and every key of the laws ``names``, each with its law's type and default.
    Bind it to the name ``cls_name`` in the module ``module`` (the caller's ``__name__``), so that it pickles
    (sweeps and the config fuzzer send configs to other processes).

    Raises ValueError if two laws give one key different types or defaults (the section could not tell which)."""
    specs = [law_spec(n) for n in names]
    if default not in names:
        raise ValueError(f"default learner {default!r} is not among {list(names)}")
    merged: dict[str, tuple[Any, dataclasses.Field, str]] = {}
    for spec in specs:
        hints = typing.get_type_hints(spec.config)
        for name, f in _fields(spec.config).items():
            if name == "name":
                continue
            if name in merged:
                hint, other, law = merged[name]
                if hint != hints[name] or _default(other) != _default(f):
                    raise ValueError(f"laws {law!r} and {spec.name!r} both have key {name!r} but with different "
                                     "types or defaults")
                continue
            merged[name] = (hints[name], f, spec.name)
    fields: list[Any] = [("name", str, dataclasses.field(default=default))]
    for name, (hint, f, _) in merged.items():
        kw = {"default_factory": f.default_factory} if f.default_factory is not dataclasses.MISSING else \
            {"default": f.default}
        fields.append((name, hint, dataclasses.field(metadata=f.metadata, **kw)))
    doc = (f"The ``learner`` section as composition types it: ``name`` ({', '.join(names)}; default {default}) and "
           "every key of those laws (ilcframe.learning.registry.learner_config keeps the named law's).")
    cls = dataclasses.make_dataclass(cls_name, fields, frozen=True, namespace={"__doc__": doc})
    cls.__module__ = module or __name__
    return cls


def learner_config(section: DictConfig | Mapping[str, Any] | None, key: str = "learner",
                   schema: type | None = None, default: str | None = None) -> Any:
    """The law config named by ``section.name`` (``default`` where the section names none), typed with that law's
    dataclass: ConfigError naming ``<key>.<field>`` for a wrong value or for a key the law does not have.

    ``schema``: the section's composition schema (:func:`learner_section`), if it has one; a key of another law
    that still holds the schema's default is then left out rather than refused."""
    if section is not None and not isinstance(section, (DictConfig, Mapping)):
        raise ConfigError(key, f"must be a mapping of keys with a 'name', got {section!r}", ", ".join(law_names()))
    given: dict[str, Any] = (OmegaConf.to_container(section, resolve=True) if isinstance(section, DictConfig)
                             else dict(section or {}))  # type: ignore[assignment]
    name = given.get("name", default)
    spec = law_spec(name, key)
    own = _fields(spec.config)
    if schema is not None:
        defaults = {n: _default(f) for n, f in _fields(schema).items()}
        given = {k: v for k, v in given.items() if k in own or k not in defaults or v != defaults[k]}
    given["name"] = name
    for k in given:
        if k not in own:
            raise ConfigError(f"{key}.{k}", f"is not a key of learner {name!r}", ", ".join(own))
    return typed_section(given, spec.config, key)


def make_learner(cfg: Any, plant: PlantModel, key: str = "learner") -> Learner:
    """The Learner of the typed law config ``cfg`` (from :func:`learner_config`) for ``plant``."""
    spec = law_spec(cfg.name, key)
    if spec.needs_model and plant.lifted is None and plant.state_space is None and plant.linearised is None:
        raise ConfigError(f"{key}.name", f"learner {spec.name!r} needs a model of the plant (a lifted G, a "
                          "state-space realisation or a linearisation), and this experiment declares none",
                          "a law that needs no model, e.g. pd_type or model_free")
    try:
        return spec.build(cfg, plant)
    except ConfigError as e:  # a builder names its own field (q_filter.cutoff_hz): give it the section's key
        sub = e.key if e.key == key or e.key.startswith(key + ".") else f"{key}.{e.key}"
        raise ConfigError(sub, str(e).split(": ", 1)[1]) from None


def build_learner(section: DictConfig | Mapping[str, Any] | None, plant: PlantModel, key: str = "learner",
                  schema: type | None = None, default: str | None = None) -> Learner:
    """:func:`learner_config` then :func:`make_learner`: the learner a config section names, for ``plant``."""
    return make_learner(learner_config(section, key, schema, default), plant, key)
