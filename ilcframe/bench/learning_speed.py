"""``python -m ilcframe.bench learning_speed``: time per lifted update of norm-optimal and constrained ILC.

The plant: a seeded random stable LTI system with ``--inputs`` m inputs, as many outputs and ``--states`` states
(eigenvalues of A in 0.5 .. 0.95, D = 0, relative degree one: shift 1), built here with numpy. Each case runs a
short campaign of 1 + ``--repeats`` trials on a mismatched "true" plant (A scaled by 0.98, B by 1.05, simulated
with scipy) with measurement noise, so every update sees a new error: records of N samples, the reference a sine
on channel 0 and a square wave on channel 1 (scaled by the model's DC gain). Weights Qe = I, S = ``--s`` I.

Cases (one JSON line each): ``algorithm`` ``norm_optimal`` (:class:`~ilcframe.learning.norm_optimal.NormOptimalILC`)
and ``constrained`` (:class:`~ilcframe.learning.constrained.ConstrainedILC`), each in ``form`` ``dense`` (the lifted
G) and ``state_space`` (the realisation). For the constrained cases the input bounds are +-0.6 of the largest
unconstrained first-trial input and the rate bound 0.3 of its largest step, per channel, so both bind; the line
gives how many were active after the last update (``active_bounds``, ``active_rates``, at 1e-7).

    first_ms      the first update including construction (H, factorisations, solver setup), ms
    setup_ms      construction alone, ms
    update_ms     median of the ``--repeats`` updates after the first, ms (``update_max_ms`` the slowest)
    iterations    median interior-point iterations (constrained)

The dense constrained case factors a dense (N m) block every interior-point iteration (seconds per update at
N m = 4000): it runs ``--dense-repeats`` updates after the first (default 1). ``--forms`` and ``--algorithms``
pick a subset. Timings are wall clock on a possibly shared machine.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy import signal

from ilcframe.bench._util import emit
from ilcframe.learning.constrained import ConstrainedILC
from ilcframe.learning.lifted import lifted_matrix
from ilcframe.learning.norm_optimal import NormOptimalILC

SHIFT = 1


def random_plant(nx: int, m: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A stable (A, B, C, 0): A = Q diag(lam) Q^T + small coupling, spectral radius <= 0.95."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((nx, nx)))
    A = Q @ np.diag(rng.uniform(0.5, 0.95, nx)) @ Q.T + 0.05 * rng.standard_normal((nx, nx))
    A *= 0.95 / max(0.95, float(np.abs(np.linalg.eigvals(A)).max()))
    return A, rng.standard_normal((nx, m)), rng.standard_normal((m, nx)), np.zeros((m, m))


def reference(N: int, m: int, dc_gain: np.ndarray) -> np.ndarray:
    t = np.arange(N) / N
    shapes = [np.sin(2 * np.pi * t), np.sign(np.sin(6 * np.pi * t))]
    base = np.column_stack([shapes[c % 2] for c in range(m)])
    return base * np.abs(dc_gain).max()


class TruePlant:
    """The mismatched plant the campaign runs on: e = r - y(u) + noise, records of N samples."""

    def __init__(self, plant, r: np.ndarray, seed: int):
        A, B, C, D = plant
        self.sys = (0.98 * A, 1.05 * B, C, D, 1.0)
        self.r, self.rng = r, np.random.default_rng(seed)

    def error(self, u: np.ndarray) -> np.ndarray:
        _, y, _ = signal.dlsim(self.sys, u)
        return self.r - y + 1e-3 * self.rng.standard_normal(self.r.shape)


def run_case(algorithm: str, form: str, plant, G: np.ndarray | None, r: np.ndarray, bounds: dict, repeats: int,
             s: float, seed: int) -> dict:
    N, m = r.shape
    n = N - SHIFT
    t0 = time.perf_counter()
    if algorithm == "norm_optimal":
        ilc = (NormOptimalILC(G, 1.0, s, shift=SHIFT) if form == "dense"
               else NormOptimalILC.from_state_space(*plant, N, 1.0, s, shift=SHIFT))

        def step(u: np.ndarray, e: np.ndarray) -> np.ndarray:
            return ilc.update(u, e)
    else:
        ilc = (ConstrainedILC(G, 1.0, s, n_inputs=m, **bounds) if form == "dense"
               else ConstrainedILC(None, 1.0, s, state_space=plant, shift=SHIFT, n_samples=n, **bounds))

        def step(u: np.ndarray, e: np.ndarray) -> np.ndarray:
            nxt = u.copy()
            nxt[:n] = ilc.update(u[:n], e[SHIFT:])
            nxt[n:] = nxt[n - 1]
            return nxt
    setup = time.perf_counter() - t0
    true = TruePlant(plant, r, seed)
    u = np.zeros((N, m))
    times, iters = [], []
    for k in range(1 + repeats):
        e = true.error(u)
        t1 = time.perf_counter()
        u = step(u, e)
        times.append(time.perf_counter() - t1 + (setup if k == 0 else 0.0))
        if algorithm == "constrained":
            iters.append(ilc.last_info.iter)
    out = {"first_ms": round(1e3 * times[0], 2), "setup_ms": round(1e3 * setup, 2),
           "update_ms": round(1e3 * float(np.median(times[1:])), 2) if repeats else None,
           "update_max_ms": round(1e3 * max(times[1:]), 2) if repeats else None, "repeats": repeats,
           "error_rms_last": float(np.sqrt(np.mean(e**2)))}
    if algorithm == "constrained":
        lo, hi, rate = bounds["lo"], bounds["hi"], bounds["rate"]
        un = u[:n]
        out["active_bounds"] = int((np.isclose(un, lo, atol=1e-7) | np.isclose(un, hi, atol=1e-7)).sum())
        out["active_rates"] = int(np.isclose(np.abs(np.diff(un, axis=0)), rate, atol=1e-7).sum())
        out["constraints"] = int(2 * un.size + 2 * (un.size - m))
        out["iterations"] = float(np.median(iters))
    return out


def binding_bounds(plant, r: np.ndarray, s: float, seed: int) -> dict:
    """Bounds and rates that bind: from the unconstrained first update on the model."""
    N, m = r.shape
    u0 = np.zeros((N, m))
    ilc = NormOptimalILC.from_state_space(*plant, N, 1.0, s, shift=SHIFT)
    first = ilc.update(u0, TruePlant(plant, r, seed).error(u0))
    umax = np.abs(first).max(axis=0)
    return {"lo": -0.6 * umax, "hi": 0.6 * umax, "rate": 0.3 * np.abs(np.diff(first, axis=0)).max(axis=0)}


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(prog="python -m ilcframe.bench learning_speed")
    ap.add_argument("--N", type=int, default=2000, help="samples per trial")
    ap.add_argument("--inputs", type=int, default=2, help="inputs m (= outputs p)")
    ap.add_argument("--states", type=int, default=None, help="plant states (default 2 m + 2)")
    ap.add_argument("--repeats", type=int, default=5, help="updates timed after the first")
    ap.add_argument("--dense-repeats", type=int, default=1, help="the same for the dense constrained case")
    ap.add_argument("--s", type=float, default=0.1, help="weight S on the input change (Qe = 1)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--forms", default="state_space,dense")
    ap.add_argument("--algorithms", default="norm_optimal,constrained")
    a = ap.parse_args(argv)
    if a.N < 3 or a.inputs < 1 or a.repeats < 0 or a.dense_repeats < 0:
        raise SystemExit("need --N >= 3, --inputs >= 1, --repeats >= 0, --dense-repeats >= 0")
    forms, algorithms = a.forms.split(","), a.algorithms.split(",")
    for f in forms:
        if f not in ("dense", "state_space"):
            raise SystemExit(f"unknown form {f!r}; choose from dense, state_space")
    for alg in algorithms:
        if alg not in ("norm_optimal", "constrained"):
            raise SystemExit(f"unknown algorithm {alg!r}; choose from norm_optimal, constrained")
    m = a.inputs
    plant = random_plant(a.states or 2 * m + 2, m, a.seed)
    A, B, C, _ = plant
    r = reference(a.N, m, C @ np.linalg.solve(np.eye(A.shape[0]) - A, B))
    G = lifted_matrix(*plant, a.N - SHIFT, SHIFT) if "dense" in forms else None
    bounds = binding_bounds(plant, r, a.s, a.seed + 1) if "constrained" in algorithms else {}
    for alg in algorithms:
        for form in forms:
            reps = a.dense_repeats if (alg, form) == ("constrained", "dense") else a.repeats
            res = run_case(alg, form, plant, G if form == "dense" else None, r, bounds, reps, a.s, a.seed + 1)
            emit("learning_speed", algorithm=alg, form=form, N=a.N, inputs=m, states=A.shape[0], **res)
