"""The three stochastic optimal controllers of the tap (SPEC §3) behind one interface, chosen by ``controller.name``.

Each wraps a controller (:mod:`ilcframe.tendon.ilqg`, :mod:`ilcframe.tendon.mppi`, :mod:`ilcframe.tendon.fbsde`)
with its config schema (the paper's settings are in ``conf/experiment/tendon_tap_*.yaml``):

- ``ilqg``: the iLQG solution (nominal X, U and time-varying gains K) is computed once, deterministically, and
  cached; each trial executes u = clip(U_k + K_k (x - X_k)) on the noisy plant.
- ``mppi``: replans online in every trial (receding horizon, warm start by shifting); the nominal sequence before
  the first command is planned once from the known start state (``warmup_iterations``, fixed seed) and cached.
- ``fbsde``: the LSTM network is trained once (deterministic in ``seed``; optionally cached on disk in
  ``cache_dir``) and executed per trial along the plant's own noisy states.

Interface: ``prepare()`` does (and caches) the once-per-experiment work and returns info for the record;
``policy(rng)`` returns the feedback law ``(t, x (1, 13)) -> u (1, 7)`` for one trial.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ilcframe.config.sections import named_choice, ranged
from ilcframe.errors import ConfigError
from ilcframe.experiment import check, typed_section
from ilcframe.tendon.common import CostConfig, TapTask, make_cost
from ilcframe.tendon.cost import QuadraticCost
from ilcframe.tendon.fbsde import FbsdePolicy, FbsdeSettings, train_fbsde
from ilcframe.tendon.ilqg import IlqgSettings, IlqgSolution, ilqg
from ilcframe.tendon.model import DiscreteFinger, TendonFinger
from ilcframe.tendon.mppi import Mppi, MppiSettings
from ilcframe.tendon.sim import Policy

log = logging.getLogger(__name__)


class TapController(Protocol):
    name: str
    dt: float
    cost: QuadraticCost

    def prepare(self) -> dict[str, Any]: ...

    def policy(self, rng: np.random.Generator) -> Policy: ...


def settings_from(cfg: Any, cls: type, **fixed: Any) -> Any:
    """The solver settings ``cls`` (a dataclass) from the same-named fields of the controller config ``cfg``, with
    ``fixed`` on top; a ValueError of ``cls``'s own checks becomes a ConfigError on ``controller``."""
    given = {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cls) if hasattr(cfg, f.name)}
    try:
        return cls(**{**given, **fixed})
    except ValueError as e:
        raise ConfigError("controller", str(e)) from None


# ----------------------------------------------------------------------------------------------------------- iLQG
@dataclass(frozen=True)
class IlqgTapConfig(CostConfig):
    name: str = "ilqg"
    max_iter: int = 200
    tol_rel: float = ranged(1e-7, ge=0)
    #: Armijo ratio of the line search (our reading of the paper's undefined iLQG "learning rate 0.1")
    accept_ratio: float = 0.1
    #: execute the time-varying feedback K (false: the open-loop nominal U)
    feedback: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self.max_iter >= 1, "max_iter", "must be >= 1")
        check(0 < self.accept_ratio < 1, "accept_ratio", "must lie in (0, 1)")


class IlqgTap:
    schema = IlqgTapConfig

    def __init__(self, cfg: IlqgTapConfig, finger: TendonFinger, task: TapTask):
        self.cfg, self.finger, self.task = cfg, finger, task
        self.name, self.dt = "ilqg", cfg.dt
        self.cost = make_cost(cfg, task)
        self.solution: IlqgSolution | None = None
        self.prepare_wall_s = 0.0

    def prepare(self) -> dict[str, Any]:
        if self.solution is None:
            t0 = time.perf_counter()
            N = self.task.n_steps(self.dt)
            settings = settings_from(self.cfg, IlqgSettings)
            self.solution = ilqg(
                DiscreteFinger(self.finger, self.dt), self.cost, self.task.x0, np.zeros((N, 7)), settings
            )
            self.prepare_wall_s = time.perf_counter() - t0
        s = self.solution
        return {
            "prepare_wall_s": self.prepare_wall_s,
            "ilqg_iterations": s.iterations,
            "ilqg_converged": s.converged,
            "ilqg_cost": s.cost,
        }

    def policy(self, rng: np.random.Generator) -> Policy:
        self.prepare()
        s, f, dt = self.solution, self.finger, self.dt
        assert s is not None
        if not self.cfg.feedback:
            return lambda t, x: s.U[round(t / dt)][None]
        return lambda t, x: s.command(round(t / dt), x, f.u_min, f.u_max)


# ----------------------------------------------------------------------------------------------------------- MPPI
@dataclass(frozen=True)
class MppiTapConfig(CostConfig, MppiSettings):
    """The cost, MPPI's own settings (:class:`~ilcframe.tendon.mppi.MppiSettings`, checked when the controller is
    built) and the warm-up from the known start state."""

    name: str = "mppi"
    warmup_iterations: int = ranged(100, ge=0)
    warmup_seed: int = ranged(0, ge=0)


class MppiTap:
    schema = MppiTapConfig

    def __init__(self, cfg: MppiTapConfig, finger: TendonFinger, task: TapTask):
        self.cfg, self.finger, self.task = cfg, finger, task
        self.name, self.dt = "mppi", cfg.dt
        self.cost = make_cost(cfg, task)
        # the warm-up runs in prepare() (once, fixed seed), not at each trial's first command
        settings = settings_from(cfg, MppiSettings, warmup_iterations=0)
        self.mppi = Mppi(DiscreteFinger(finger, self.dt), self.cost, settings)
        self.U_init: np.ndarray | None = None
        self.prepare_wall_s = 0.0

    def prepare(self) -> dict[str, Any]:
        if self.U_init is None:
            t0 = time.perf_counter()
            self.mppi.reset(np.random.default_rng(self.cfg.warmup_seed))
            self.mppi.optimise(self.task.x0, self.cfg.warmup_iterations)
            self.U_init = self.mppi.U.copy()
            self.prepare_wall_s = time.perf_counter() - t0
        return {"prepare_wall_s": self.prepare_wall_s, "mppi_lambda": self.mppi.lam}

    def policy(self, rng: np.random.Generator) -> Policy:
        self.prepare()
        self.mppi.reset(rng, self.U_init)
        return lambda t, x: self.mppi.command(x[0])[None]

    @property
    def sample_steps(self) -> int:
        """Rollout sample-steps of the current trial."""
        return self.mppi.sample_steps


# ---------------------------------------------------------------------------------------------------------- FBSDE
@dataclass(frozen=True)
class FbsdeTapConfig(CostConfig):
    name: str = "fbsde"
    hidden: int = 8
    layers: int = 2
    iterations: int = 10_000
    learning_rate: float = 1e-3
    batch_size: int = 128
    grad_weight: float = 1.0
    terminal_weight: float = 1.0
    seed: int = ranged(0, ge=0)
    torch_threads: int = ranged(1, ge=1)
    dtype: str = "float64"
    #: directory for trained networks (keyed by a hash of finger, task and these settings); null: no cache
    cache_dir: str | None = None


class FbsdeTap:
    schema = FbsdeTapConfig

    def __init__(self, cfg: FbsdeTapConfig, finger: TendonFinger, task: TapTask):
        self.cfg, self.finger, self.task = cfg, finger, task
        self.name, self.dt = "fbsde", cfg.dt
        self.cost = make_cost(cfg, task)
        self.settings = settings_from(cfg, FbsdeSettings)
        self.net: FbsdePolicy | None = None
        self.prepare_wall_s = 0.0
        self.from_cache = False

    def _cache_file(self) -> Path | None:
        if not self.cfg.cache_dir:
            return None
        what = {
            "finger": dataclasses.asdict(self.finger.params),
            "task": dataclasses.asdict(self.task),
            "controller": {
                k: v for k, v in dataclasses.asdict(self.cfg).items() if k not in ("cache_dir", "torch_threads")
            },
        }
        key = hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:16]
        return Path(self.cfg.cache_dir) / f"fbsde_{key}.npz"

    def prepare(self) -> dict[str, Any]:
        if self.net is None:
            t0 = time.perf_counter()
            path = self._cache_file()
            if path is not None and path.exists():
                self.net, self.from_cache = FbsdePolicy.load(path), True
                log.info("FBSDE network loaded from %s", path)
            else:
                N = self.task.n_steps(self.dt)
                self.net = train_fbsde(self.finger, self.cost, self.task.x0, N, self.settings, self.cfg.seed)
                if path is not None:
                    path.parent.mkdir(parents=True, exist_ok=True)
                    tmp = path.with_suffix(".tmp.npz")
                    self.net.save(tmp)
                    tmp.replace(path)
            self.prepare_wall_s = time.perf_counter() - t0
        return {
            "prepare_wall_s": self.prepare_wall_s,
            "fbsde_train_wall_s": self.net.train_wall_s,
            "fbsde_from_cache": self.from_cache,
            "fbsde_V0": self.net.V0,
            "fbsde_final_loss": float(np.mean(self.net.losses[-100:])) if self.net.losses.size else float("nan"),
        }

    def policy(self, rng: np.random.Generator) -> Policy:
        self.prepare()
        net = self.net
        assert net is not None
        net.reset(1)
        return lambda t, x: net.command(x)


CONTROLLERS: dict[str, type] = {"ilqg": IlqgTap, "mppi": MppiTap, "fbsde": FbsdeTap}


def make_controller(section: Any, finger: TendonFinger, task: TapTask) -> TapController:
    """The controller named by ``section.name`` (see :data:`CONTROLLERS`), its section validated."""
    cls = CONTROLLERS[named_choice(section, "controller", CONTROLLERS)]
    return cls(typed_section(section, cls.schema, "controller"), finger, task)
