"""Phase 2 of the planner: the references on the plan's time grid (SPEC §1 "Planner" phase 2).

Timeline (all boundaries on the grid t_i = i dt, i = 0..N-1, N = round(T / dt) + 1; 602 samples for the
paper's T = 6.01 s at dt = 0.01 s):

    [hold]  run 1  [hold after a control-mode swap]  run 2  ...  run R  [final hold]

- a *hold* keeps everything still: the start, ``hold_after_switch_s`` after each control-mode swap (the new
  velocity finger stays still so the swap settles), and ``final_hold_s`` at the end;
- a *quasi-static run* moves the velocity finger along one rest-to-rest quintic (zero velocity and
  acceleration at both ends) from its angle at the run's first subgoal to its angle at the last; the runs
  share the time left by the holds and the simulated runs in proportion to their cost
  (|d theta_V| + w |d phi_O|), each at least ``min_segment_s``;
- a *simulated run* (dynamic push / caging release) keeps the timing and samples of its look-ahead simulation.

On a quasi-static run, theta_V(t) determines everything else by eq. 1: the configuration q(t) is the kept
contacts' projection (:meth:`~ilcframe.wholearm.planning.mechanics.Mechanics.project`, started from the motion's stored
path) and qdot(t) = eq. 1's solution times thetadot_V(t) (for a torque-held 3-contact motion, the same with
the equilibrium row). The torque range of the torque finger at every sample is eqs. 2-3 with the contacts the
plan keeps there (at a hold: those of the motion that follows; on a simulated run: the contacts touching in
the simulation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.errors import InfeasiblePlanError, SingularContactError
from ilcframe.trajectories import quintic
from ilcframe.wholearm.planning.config import ReferenceConfig
from ilcframe.wholearm.planning.dynamic import SimMotion
from ilcframe.wholearm.planning.mechanics import Features, Mechanics
from ilcframe.wholearm.planning.motion import Motion
from ilcframe.wholearm.planning.sequence import Sequence


@dataclass(frozen=True)
class Piece:
    """Samples i0 .. i0 + n - 1 of the grid: a ``kind`` ("hold", "quasi-static", "dynamic", "caging") of run
    ``run`` (a hold belongs to the run that follows it; the final hold to the last run)."""

    kind: str
    run: int
    i0: int
    n: int


@dataclass
class Samples:
    """Everything phase 2 computes per sample (N samples). ``q`` (N, 5) configuration, ``qdot`` (N, 5);
    ``V`` (N,) velocity finger; ``theta_v`` / ``thetadot_v`` (N,); ``edge`` (N,) the path motion (1-based) the
    sample belongs to (a hold: the next one; the final hold: the last); ``kind`` (N,) piece kinds;
    ``tau_range`` (N, 2) [tau_min, tau_max] of the torque finger (NaN where eqs. 2-3 have no solution);
    ``push_sign`` (N,) +1 / -1: the sign of a torque that presses the torque finger's contacts harder;
    ``subgoal_time`` (K+1,) when each path subgoal is reached."""

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    V: np.ndarray
    theta_v: np.ndarray
    thetadot_v: np.ndarray
    edge: np.ndarray
    kind: np.ndarray
    tau_range: np.ndarray
    push_sign: np.ndarray
    subgoal_time: np.ndarray
    pieces: tuple[Piece, ...]


def _largest_remainder(total: int, weights: np.ndarray, minimum: int) -> np.ndarray:
    """Integers >= minimum summing to ``total``, proportional to ``weights`` above the minimum."""
    n = len(weights)
    spare = total - n * minimum
    w = np.maximum(np.asarray(weights, dtype=float), 1e-9)
    share = spare * w / w.sum()
    base = np.floor(share).astype(int)
    left = spare - base.sum()
    base[np.argsort(-(share - base))[:left]] += 1
    return base + minimum


def _layout(seq: Sequence, dt: float, cfg: ReferenceConfig) -> list[tuple[str, int, int | None]]:
    """(kind, run, samples) per piece; quasi-static runs have None samples (stretched to fill the grid)."""
    n_hold = max(1, round(cfg.hold_after_switch_s / dt))
    spec: list[tuple[str, int, int | None]] = []
    for r, run in enumerate(seq.runs):
        sim = isinstance(seq.path[run.edges[0]].motion, SimMotion)
        if (r == 0 or run.swap) and not sim:  # a simulated run starts with its own hold
            spec.append(("hold", r, n_hold))
        if sim:
            m = seq.path[run.edges[0]].motion
            spec.append((run.kind, r, len(m.t) - 1))
        else:
            spec.append(("quasi-static", r, None))
    spec.append(("hold", len(seq.runs) - 1, round(cfg.final_hold_s / dt)))
    return spec


def schedule_problem(seq: Sequence, duration: float, dt: float, cfg: ReferenceConfig) -> str | None:
    """Why the path does not fit in ``duration`` (its holds, simulated parts and shortest quintics), or None."""
    spec = _layout(seq, dt, cfg)
    n_min = max(1, round(cfg.min_segment_s / dt))
    fixed = sum(n for _, _, n in spec if n is not None)
    n_qs = sum(1 for _, _, n in spec if n is None)
    if round(duration / dt) - fixed >= n_min * n_qs:
        return None
    return (
        f"the contact-state sequence needs at least {(fixed + n_min * n_qs) * dt:.2f} s ({len(seq.runs)} runs, "
        f"{sum(1 for k, _, _ in spec if k == 'hold')} holds, simulated parts "
        f"{sum(n for k, _, n in spec if k in ('dynamic', 'caging')) * dt:.2f} s) but the task allows "
        f"{duration:.2f} s; raise task.duration_s or shorten planner.reference holds/min_segment_s"
    )


def schedule(seq: Sequence, duration: float, dt: float, cfg: ReferenceConfig) -> list[Piece]:
    """Lay the runs out on the grid; raises InfeasiblePlanError if the path does not fit in ``duration``."""
    why = schedule_problem(seq, duration, dt, cfg)
    if why:
        raise InfeasiblePlanError(why)
    spec = _layout(seq, dt, cfg)
    n_min = max(1, round(cfg.min_segment_s / dt))
    qs = [i for i, (_, _, n) in enumerate(spec) if n is None]
    free = round(duration / dt) - sum(n for _, _, n in spec if n is not None)
    if qs:
        counts = _largest_remainder(free, np.array([seq.runs[spec[i][1]].cost for i in qs]), n_min)
        for i, c in zip(qs, counts):
            spec[i] = (spec[i][0], spec[i][1], int(c))
    elif free:  # nothing to stretch: the final hold takes the rest
        k, r, n = spec[-1]
        spec[-1] = (k, r, int(n) + free)
    pieces, i0 = [], 0
    for kind, r, n in spec:
        if n:
            pieces.append(Piece(kind, r, i0, int(n)))
            i0 += int(n)
    return pieces


class ReferenceBuilder:
    """Samples a sequence on a schedule with the planner's model."""

    def __init__(self, mech: Mechanics, seq: Sequence, dt: float):
        self.m = mech
        self.seq = seq
        self.dt = dt
        self.tol = mech.rig.mechanics.contact_tol_m

    # ------------------------------------------------------------------------------------------ per sample
    def _locate(self, edges: tuple[int, ...], theta: float) -> int:
        """The edge of a run whose theta_V interval holds ``theta``."""
        for e in edges:
            m = self.seq.path[e].motion
            lo, hi = sorted((m.path_theta[0], m.path_theta[-1]))
            if lo - 1e-12 <= theta <= hi + 1e-12:
                return e
        return edges[-1] if abs(theta - self.seq.path[edges[-1]].motion.path_theta[-1]) < 1e-9 else edges[0]

    def configuration(self, e: int, theta: float) -> np.ndarray:
        """q (5,) on quasi-static motion ``e`` at theta_V = theta (projection from the stored path)."""
        m: Motion = self.seq.path[e].motion
        order = np.argsort(m.path_theta)
        guess = np.array([np.interp(theta, m.path_theta[order], m.path_q[order, j]) for j in range(5)])
        guess[m.V] = theta
        k = m.kept
        p = (
            self.m.project(k.S, guess, k.V)
            if k.tau is None
            else self.m.project_torque(k.S, guess, k.V, k.tau)
        )
        if not p.ok:
            raise InfeasiblePlanError(
                f"phase 2: the contacts of motion {e} cannot be kept at theta_V = "
                f"{np.rad2deg(theta):.3f} deg "
                f"(residual {p.residual:.2e} m)"
            )
        return p.q

    def rates(self, e: int, q: np.ndarray, thetadot: float) -> np.ndarray:
        m: Motion = self.seq.path[e].motion
        k = m.kept
        if thetadot == 0.0:
            return np.zeros(5)
        try:
            if k.tau is None:
                return self.m.qdot(k.S, q, k.V, thetadot)
            return self.m.torque_qdot(k.S, q, k.V, thetadot)
        except (SingularContactError, np.linalg.LinAlgError):
            return np.full(5, np.nan)

    def kept_at(self, e: int, q: np.ndarray) -> Features:
        """Contacts eq. 2 is evaluated with at a sample of motion ``e``: the motion's kept set (quasi-static)
        or the features touching the simulated configuration (simulated runs)."""
        m = self.seq.path[e].motion
        if isinstance(m, SimMotion):
            return self.m.geo.touching(q, 2 * self.tol)
        return m.kept.S

    # ------------------------------------------------------------------------------------------ all samples
    def build(self, pieces: list[Piece]) -> Samples:
        N = pieces[-1].i0 + pieces[-1].n + 1
        t = np.arange(N) * self.dt
        q = np.zeros((N, 5))
        qdot = np.zeros((N, 5))
        V = np.zeros(N, dtype=int)
        th, thd = np.zeros(N), np.zeros(N)
        edge = np.zeros(N, dtype=int)
        kind = np.empty(N, dtype=object)
        sub_t = np.full(len(self.seq.path), np.nan)
        sub_t[0] = 0.0
        for p in pieces:
            run = self.seq.runs[p.run]
            idx = np.arange(p.i0, p.i0 + p.n + (1 if p is pieces[-1] else 0))
            V[idx] = run.V
            kind[idx] = p.kind
            if p.kind == "hold":
                final = p is pieces[-1]
                s = self.seq.path[run.edges[-1]] if final else self.seq.path[run.edges[0] - 1]
                q[idx] = s.q
                th[idx] = s.q[run.V]
                edge[idx] = run.edges[-1] if final else run.edges[0]
            elif p.kind == "quasi-static":
                tt = t[idx]
                seg = quintic(run.theta_start, run.theta_end, tt[0], p.n * self.dt)
                a, ad, _ = seg.evaluate(tt)
                for j, i in enumerate(idx):
                    e = self._locate(run.edges, float(a[j, 0]))
                    q[i] = self.configuration(e, float(a[j, 0]))
                    qdot[i] = self.rates(e, q[i], float(ad[j, 0]))
                    edge[i] = e
                th[idx], thd[idx] = a[:, 0], ad[:, 0]
                self._mark_subgoals(run.edges, a[:, 0], tt, sub_t)
            else:
                m: SimMotion = self.seq.path[run.edges[0]].motion
                q[idx] = m.path_q[: len(idx)]
                th[idx], thd[idx] = m.theta_v_cmd[: len(idx)], m.thetadot_v_cmd[: len(idx)]
                qdot[idx] = np.gradient(m.path_q, self.dt, axis=0)[: len(idx)]
                edge[idx] = run.edges[0]
                sub_t[run.edges[0]] = t[idx[-1]] + self.dt
        # the sample at each piece's end is the next piece's start: the subgoal itself
        tau_range, sign = self.ranges(q, V, edge, kind)
        return Samples(t, q, qdot, V, th, thd, edge, kind, tau_range, sign, sub_t, tuple(pieces))

    def _mark_subgoals(
        self, edges: tuple[int, ...], theta: np.ndarray, tt: np.ndarray, sub_t: np.ndarray
    ) -> None:
        """Time at which the velocity finger passes each subgoal's angle on a run (end of each motion)."""
        T_end = tt[-1] + self.dt
        for e in edges:
            target = self.seq.path[e].motion.path_theta[-1]
            if e == edges[-1]:
                sub_t[e] = T_end
                continue
            j = int(np.argmin(np.abs(theta - target)))
            sub_t[e] = tt[j]

    def ranges(
        self, q: np.ndarray, V: np.ndarray, edge: np.ndarray, kind: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(N, 2) torque ranges of the torque finger and (N,) its pushing sign, sample by sample."""
        N = len(q)
        out = np.full((N, 2), np.nan)
        sign = np.ones(N)
        for i in range(N):
            T = 1 - int(V[i])
            S = self.kept_at(int(edge[i]), q[i])
            if kind[i] == "hold" and isinstance(self.seq.path[int(edge[i])].motion, SimMotion):
                S = self.m.geo.touching(q[i], self.tol)
            tr = self.m.torque_range(S, q[i], T) if len(S) else None
            if tr is not None and tr.feasible:
                out[i] = (tr.tau_min, tr.tau_max)
            elif len(S) == 3 and any(f.finger == T for f in S):
                tau, f, _ = self.m.equilibrium_torque(S, q[i], T)
                if np.isfinite(tau) and np.min(f) >= 0:
                    out[i] = (tau, tau)
            Jt = [-self.m.geo.gap_jacobian((f,), q[i])[0, 3 + T] for f in S if f.finger == T]
            sign[i] = 1.0 if sum(Jt) >= 0 else -1.0
        return out, sign
