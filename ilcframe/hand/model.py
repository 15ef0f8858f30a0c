"""The 14-DoF five-finger hand of Chen & Naidu (2014), SPEC §2: five planar chains, their IK rules and frames.

Each finger is a :class:`~ilcframe.hand.planar_chain.PlanarChain` in its own local frame (x along the extended
finger, y towards the palm side, so flexion is positive about z), with joint limits and the desired fingertip start
and end positions of SPEC §2 Table 1. The thumb has 2 joints, the other fingers 3.

IK rules (keyed by the number of joints; see ``IK_RULES``):
- 2 joints: the analytic solution; the elbow branch is the configured sign of q2, or (``elbow: 0``) the branch
  that puts the desired start inside the joint limits (for the thumb, q2 in [-80, 0] deg, so q2 < 0).
- 3 joints: the coupling q3 = r q2 with r = ``coupling_ratio`` (default 2/3, the DIP/PIP coupling of human fingers);
  this is the reading that reproduces Table 3's E (docs/hand.md).

Local-to-global (SPEC §2 Table 2, for drawing): p_global = R p_local + d with p_local = (x, y, 0),
R = Ry(rotate_y_deg) Rx(rotate_x_deg) (the thumb: 90 deg about x, then 45 deg about y) and d the finger's base.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ilcframe.errors import ConfigError
from ilcframe.hand.planar_chain import (
    ChainParams,
    PlanarChain,
    ik_three_link_coupled,
    ik_two_link,
)

FINGER_ORDER = ("thumb", "index", "middle", "ring", "little")


@dataclass(frozen=True)
class Finger:
    """One finger: chain parameters, limits (rad), desired tip start/end (m, local) and frame."""

    name: str
    params: ChainParams
    q_min: np.ndarray
    q_max: np.ndarray
    tip_start: np.ndarray
    tip_end: np.ndarray
    rotation: np.ndarray  # (3, 3) local -> global
    translation: np.ndarray  # (3,)
    ik: Callable[[np.ndarray], np.ndarray]  # tip (N, 2) -> q (N, n)
    coupling_ratio: float | None = None  # r of q3 = r q2 for 3-link fingers

    @property
    def n(self) -> int:
        return self.params.n

    @cached_property
    def model(self) -> PlanarChain:
        """The finger's nominal chain, one shared instance (so plant = model evaluates M, N once per state)."""
        return PlanarChain(self.params)

    def chain(self) -> PlanarChain:
        """The nominal chain (:attr:`model`)."""
        return self.model

    def to_global(self, points: np.ndarray) -> np.ndarray:
        """Local planar points (..., 2) -> global 3-D points (..., 3)."""
        pts = np.asarray(points, float)
        p3 = np.concatenate([pts, np.zeros((*pts.shape[:-1], 1))], axis=-1)
        return p3 @ self.rotation.T + self.translation


@dataclass(frozen=True)
class Hand:
    fingers: dict[str, Finger]
    t0: float
    tf: float
    dt: float
    reference_dt: float
    plant: object  # hand_config.PlantConfig: mass_scale, length_scale, viscous_friction
    sim: object  # hand_config.SimConfig: method, rtol, atol

    @property
    def names(self) -> list[str]:
        return list(self.fingers)

    @property
    def dof(self) -> int:
        return sum(f.n for f in self.fingers.values())


def _rot(axis: str, deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    mats = {
        "x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
    }
    return mats[axis]


def _ik_two(name: str, fc, params: ChainParams, q_min: np.ndarray, q_max: np.ndarray, _r: float):
    lengths = np.asarray(params.lengths)
    elbow = fc.elbow
    if elbow == 0:
        for sign in (1.0, -1.0):
            q0 = ik_two_link(np.asarray(fc.tip_start), lengths, sign)[0]
            if np.all(q0 >= q_min - 1e-9) and np.all(q0 <= q_max + 1e-9):
                elbow = sign
                break
        else:
            raise ConfigError(
                f"hand.fingers.{name}.tip_start",
                "neither elbow branch puts the desired start inside the joint limits",
                "a reachable start, or set elbow: +1/-1 explicitly",
            )
    return lambda tip: ik_two_link(tip, lengths, float(elbow))


def _ik_three(name: str, fc, params: ChainParams, q_min: np.ndarray, q_max: np.ndarray, r: float):
    lengths = np.asarray(params.lengths)
    # Bracket q2 by the chain's geometry, not by the joint limit: a reference beyond the limit must surface as a
    # JointLimitError (finger, joint, time) from the reference check, not as an unreachable tip.
    return lambda tip: ik_three_link_coupled(tip, lengths, r, np.pi)


#: IK rule by number of joints (module docstring)
IK_RULES = {2: _ik_two, 3: _ik_three}


def build_finger(name: str, fc, hc) -> Finger:
    """One finger from its config (``HandFingerConfig``) and the hand-wide settings (``HandConfig``)."""
    params = ChainParams(
        lengths=tuple(fc.lengths),
        masses=tuple(fc.masses),
        radius=hc.radius,
        com_fraction=hc.com_fraction,
        inertia_about=hc.inertia_about,
        gravity=(float(hc.gravity[0]), float(hc.gravity[1])),
        name=f"hand.fingers.{name}",
    )
    if params.n not in IK_RULES:
        raise ConfigError(
            f"hand.fingers.{name}.lengths", f"{params.n} links has no IK rule", ", ".join(map(str, IK_RULES))
        )
    q_min = np.radians(np.asarray(fc.q_min_deg, float))
    q_max = np.radians(np.asarray(fc.q_max_deg, float))
    ik = IK_RULES[params.n](name, fc, params, q_min, q_max, hc.coupling_ratio)
    rotation = _rot("y", fc.rotate_y_deg) @ _rot("x", fc.rotate_x_deg)
    return Finger(
        name=name,
        params=params,
        q_min=q_min,
        q_max=q_max,
        tip_start=np.asarray(fc.tip_start, float),
        tip_end=np.asarray(fc.tip_end, float),
        rotation=rotation,
        translation=np.asarray(fc.translate, float),
        ik=ik,
        coupling_ratio=float(hc.coupling_ratio) if params.n == 3 else None,
    )


def build_hand(hc) -> Hand:
    """The hand from a validated ``hand:`` section (``ilcframe.hand.config.HandConfig``)."""
    # Fingers in the canonical order when they are the paper's; any others after them in config order.
    names = [n for n in FINGER_ORDER if n in hc.fingers] + [n for n in hc.fingers if n not in FINGER_ORDER]
    if hc.active is not None:
        names = [n for n in names if n in hc.active]
    fingers = {n: build_finger(n, hc.fingers[n], hc) for n in names}
    return Hand(
        fingers=fingers,
        t0=hc.t0,
        tf=hc.tf,
        dt=hc.dt,
        reference_dt=hc.reference_dt,
        plant=hc.plant,
        sim=hc.sim,
    )


def plant_params(finger: Finger, plant) -> ChainParams:
    """The plant's chain parameters: the finger's scaled by the plant section."""
    return finger.params.scaled(mass_scale=plant.mass_scale, length_scale=plant.length_scale)
