"""Manipulation modes along a plan and the reference torques of trials 1 and 2 (SPEC §1 "Manipulation modes";
the modes are :class:`~ilcframe.wholearm.mechanics.modes.ManipulationMode`).

Per sample, for the torque-controlled finger T with range [tau_min, tau_max] and pushing sign s (+1 if a
larger torque presses its contacts harder), its *releasing end* r = tau_min if s > 0 else tau_max and its
*pushing end* p = the other end; w = min(tau_max - tau_min, ``width_cap_Nm``):

- **quasi-static** (primary): tau_1 = r + s a_1 w, tau_2 = r + s a_2 w (a line through the range, a_1 != a_2;
  where the range is too narrow for two different values, tau_2 = tau_1 + s ``trial2_offset_Nm``);
- **dynamic** (a simulated push; :mod:`ilcframe.wholearm.planning.dynamic`): the push's constant torque c beyond the
  range, tau_2 = c + s ``trial2_offset_Nm``. The torque is held at c for up to ``dynamic_lead_s`` *before* the
  push too, as long as c is not on the releasing side of the range there; those samples are dynamic where c
  lies beyond the pushing end and quasi-static where it lies inside the range (the paper, Fig. 8: constant
  from 2.47 s, beyond tau_max at 3.35 s);
- **caging**: a simulated release (its constant torque; tau_2 = c - s offset), or, with ``prefer_caging``, a
  quasi-static sample where the object touches the environment at a single vertex, gravity turns it about that
  vertex in the planned direction (|phidot| >= ``caging_min_rate_radps``) and the environment plus the
  velocity finger hold it without the torque finger (eq. 2 with the torque finger's contacts removed is feasible): the
  torque finger then only confines it, tau_1 = r - s ``caging_margin_Nm`` (below tau_min for s > 0),
  tau_2 = r - 2 s ``caging_margin_Nm``. Stretches shorter than ``caging_min_s`` stay quasi-static.
"""

from __future__ import annotations

import numpy as np

from ilcframe.wholearm.mechanics.geometry import cross2
from ilcframe.wholearm.mechanics.modes import ManipulationMode
from ilcframe.wholearm.mechanics.statics import object_gravity_wrench
from ilcframe.wholearm.planning.config import ReferenceConfig
from ilcframe.wholearm.planning.dynamic import SimMotion
from ilcframe.wholearm.planning.mechanics import Mechanics
from ilcframe.wholearm.planning.references import Samples
from ilcframe.wholearm.planning.sequence import Sequence

#: two trial torques closer than this (N m) come from a (nearly) degenerate range: trial 2 is offset instead
NARROW_NM = 1e-3


def _line(lo: np.ndarray, hi: np.ndarray, s: np.ndarray, frac: float, cap: float) -> np.ndarray:
    release = np.where(s > 0, lo, hi)
    return release + s * frac * np.minimum(hi - lo, cap)


def _fill_gaps(x: np.ndarray) -> np.ndarray:
    """Replace NaNs by the nearest finite value before them (or after, at the start)."""
    x = x.copy()
    ok = np.isfinite(x)
    if not ok.any():
        return np.zeros_like(x)
    idx = np.where(ok, np.arange(len(x)), 0)
    np.maximum.accumulate(idx, out=idx)
    x = x[idx]
    first = int(np.argmax(ok))
    x[:first] = x[first]
    return x


def caging_possible(mech: Mechanics, seq: Sequence, smp: Samples, i: int, min_rate: float) -> bool:
    """Sample i can be caging: one environment vertex, gravity turning the object the planned way, and the
    object held by the environment and the velocity finger alone."""
    m = seq.path[int(smp.edge[i])].motion
    if isinstance(m, SimMotion) or smp.kind[i] != "quasi-static":
        return False
    S = m.kept.S
    env = [f for f in S if f.finger is None]
    if not env or any(f.owner != "object" for f in env) or len({f.vertex for f in env}) != 1:
        return False
    q = smp.q[i]
    phidot = smp.qdot[i, 4]
    if not np.isfinite(phidot) or abs(phidot) < min_rate:
        return False
    pivot = mech.geo.object_polygon(q)[env[0].vertex]
    g_moment = float(cross2(mech.geo.world_com(q) - pivot, mech.obj.mass * mech.rig.gravity))
    if np.sign(g_moment) != np.sign(phidot):
        return False
    V = int(smp.V[i])
    without_T = tuple(f for f in S if f.finger != 1 - V)
    contacts = mech.geo.contacts_at(without_T, q)
    G = np.array([[*c.normal, cross2(c.point - q[2:4], c.normal)] for c in contacts]).T
    g_O = object_gravity_wrench(mech.obj, q[2:5], mech.rig.gravity)
    f, *_ = np.linalg.lstsq(G, -g_O, rcond=None)
    return bool(np.all(f >= 0) and np.linalg.norm(G @ f + g_O) < 1e-6)


def assign_modes(
    mech: Mechanics, seq: Sequence, smp: Samples, cfg: ReferenceConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mode (N,) int8, a :class:`ManipulationMode` per sample, tau_ref_1 (N,), tau_ref_2 (N,)) of the torque
    finger."""
    N = len(smp.t)
    lo, hi = smp.tau_range[:, 0], smp.tau_range[:, 1]
    s = smp.push_sign
    mode = np.full(N, ManipulationMode.QUASI_STATIC, dtype=np.int8)
    tau1 = _fill_gaps(_line(lo, hi, s, cfg.trial1_fraction, cfg.width_cap_Nm))
    tau2 = _fill_gaps(_line(lo, hi, s, cfg.trial2_fraction, cfg.width_cap_Nm))
    narrow = np.abs(tau2 - tau1) < NARROW_NM
    tau2[narrow] = tau1[narrow] + s[narrow] * cfg.trial2_offset_Nm
    # simulated runs: their constant torque
    for p in smp.pieces:
        if p.kind not in ("dynamic", "caging"):
            continue
        m: SimMotion = seq.path[seq.runs[p.run].edges[0]].motion
        idx = np.arange(p.i0, p.i0 + p.n)
        c, sg = m.action.tau, float(s[idx[0]])
        mode[idx] = ManipulationMode.DYNAMIC if p.kind == "dynamic" else ManipulationMode.CAGING
        tau1[idx] = c
        tau2[idx] = c + (sg if p.kind == "dynamic" else -sg) * cfg.trial2_offset_Nm
        if p.kind == "dynamic":
            _lead_window(smp, mode, tau1, tau2, p.i0, c, sg, cfg)
    if cfg.prefer_caging:
        _quasi_static_caging(mech, seq, smp, mode, tau1, tau2, cfg)
    return mode, tau1, tau2


def _lead_window(
    smp: Samples, mode, tau1, tau2, i_dyn: int, c: float, sg: float, cfg: ReferenceConfig
) -> None:
    """Hold the push's constant torque before it, back to ``dynamic_lead_s`` or to a control-mode swap / an
    earlier simulated part / a sample where the constant would be on the releasing side of the range."""
    V = smp.V[i_dyn]
    n = round(cfg.dynamic_lead_s / (smp.t[1] - smp.t[0]))
    for i in range(i_dyn - 1, max(-1, i_dyn - 1 - n), -1):
        if smp.V[i] != V or smp.kind[i] in ("dynamic", "caging"):
            break
        lo, hi = smp.tau_range[i]
        if not np.isfinite(lo):
            break
        release, push = (lo, hi) if sg > 0 else (hi, lo)
        if sg * (c - release) < 0:  # below the releasing end: the constant would let go
            break
        if sg * (c - push) > 0 and not cfg.lead_beyond_range:  # beyond the pushing end: it would push early
            break
        tau1[i] = c
        tau2[i] = c + sg * cfg.trial2_offset_Nm
        mode[i] = ManipulationMode.DYNAMIC if sg * (c - push) > 0 else ManipulationMode.QUASI_STATIC


def _quasi_static_caging(
    mech: Mechanics, seq: Sequence, smp: Samples, mode, tau1, tau2, cfg: ReferenceConfig
):
    ok = np.array(
        [
            mode[i] == ManipulationMode.QUASI_STATIC
            and caging_possible(mech, seq, smp, i, cfg.caging_min_rate_radps)
            for i in range(len(smp.t))
        ]
    )
    n_min = round(cfg.caging_min_s / (smp.t[1] - smp.t[0]))
    i = 0
    while i < len(ok):
        if not ok[i]:
            i += 1
            continue
        j = i
        while j < len(ok) and ok[j] and smp.V[j] == smp.V[i]:
            j += 1
        if j - i >= max(1, n_min):
            idx = np.arange(i, j)
            lo, hi, s = smp.tau_range[idx, 0], smp.tau_range[idx, 1], smp.push_sign[idx]
            release = np.where(s > 0, lo, hi)
            mode[idx] = ManipulationMode.CAGING
            tau1[idx] = release - s * cfg.caging_margin_Nm
            tau2[idx] = release - 2 * s * cfg.caging_margin_Nm
        i = j
