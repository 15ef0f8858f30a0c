"""``python -m ilcframe.bench rig``: Pymunk rig throughput and torque-range throughput.

1. ``rig_step``: the asymmetric hexagon held between the fingers (left velocity-controlled holding its angle, right
   torque-controlled at the middle of its torque range), 1 kHz physics, 10 ms control steps: physics steps per
   second and real-time factor, without and with a ``state()`` read (contacts and forces) every control step.
2. ``torque_range``: a 6.01 s trajectory sampled at 100 Hz (601 samples) recorded from the rig while the left finger
   pushes the object along a quintic (-0.08 rad over 6.01 s); per sample the contacts, eq. 2's data and the torque
   range of the right finger; the time of the LPs alone per backend, and of the whole chain with the default one.
Targets: real-time factor >= 50 at 1 kHz; the 601-sample torque range in under 1 s.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ilcframe.bench._util import emit
from ilcframe.config.store import compose_group
from ilcframe.wholearm.mechanics.contacts import detect_contacts
from ilcframe.wholearm.mechanics.grasp import held_configuration
from ilcframe.wholearm.mechanics.layout import object_layout, rig_layout
from ilcframe.wholearm.mechanics.modes import ControlMode
from ilcframe.wholearm.mechanics.scene import scene_of
from ilcframe.wholearm.mechanics.statics import statics_problem
from ilcframe.wholearm.mechanics.statics_lp import LP_BACKENDS, torque_range_solver
from ilcframe.wholearm.sim.motor import FingerCommand
from ilcframe.wholearm.sim.rig import WholeArmRig


def _load(group: str, name: str) -> dict:
    return compose_group(group, name)


def _held_rig(rig_name: str, obj_name: str) -> tuple[WholeArmRig, list[FingerCommand]]:
    rig = rig_layout(_load("rig", rig_name))
    obj = object_layout(_load("object", obj_name))
    theta, pose = held_configuration(rig, obj)
    contacts = detect_contacts(scene_of(rig, obj, theta, pose), rig.mechanics.contact_tol_m)
    tr = torque_range_solver(rig).solve(statics_problem(rig, obj, contacts, theta, pose, 1))
    sim = WholeArmRig(rig, obj)
    sim.reset(theta, pose)
    cmds = [
        FingerCommand(ControlMode.VELOCITY, float(theta[0])),
        FingerCommand(ControlMode.TORQUE, tau_ff=0.5 * (tr.tau_min + tr.tau_max)),
    ]
    sim.set_commands(cmds)
    sim.step(0.2)  # settle
    return sim, cmds


def bench_steps(rig_name: str, obj_name: str, seconds: float) -> None:
    for with_state in (False, True):
        sim, cmds = _held_rig(rig_name, obj_name)
        n_ctrl = round(seconds / 0.01)
        t0 = time.perf_counter()
        for _ in range(n_ctrl):
            sim.step(0.01, cmds)
            if with_state:
                sim.state()
        wall = time.perf_counter() - t0
        steps = n_ctrl * sim.n_substeps(0.01)
        emit(
            "rig_step",
            object=obj_name,
            physics_hz=round(1.0 / sim.dt),
            state_every_control_step=with_state,
            sim_seconds=seconds,
            wall_s=round(wall, 4),
            steps_per_s=round(steps / wall),
            real_time_factor=round(seconds / wall, 1),
            target_real_time_factor=50,
        )


def trajectory_states(rig_name: str, obj_name: str, duration: float = 6.01, rate: float = 100.0) -> tuple:
    """(rig, obj, theta (N, 2), pose (N, 3)) sampled at ``rate`` Hz from a pushing motion of the left finger."""
    sim, cmds = _held_rig(rig_name, obj_name)
    th0 = sim.state().theta[0]
    n = round(duration * rate)  # 601 samples k / rate, k = 0..600, for the paper's T = 6.01 s
    t = np.arange(n) / rate
    s = np.clip(t / duration, 0.0, 1.0)
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    rate_shape = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    delta = -0.08
    theta, pose = np.zeros((n, 2)), np.zeros((n, 3))
    for k in range(n):
        st = sim.state()
        theta[k], pose[k] = st.theta, st.pose
        cmd = FingerCommand(ControlMode.VELOCITY, float(th0 + delta * shape[k]), float(delta * rate_shape[k]))
        sim.step(1.0 / rate, [cmd, cmds[1]])
    return sim.layout, sim.object, theta, pose


def bench_torque_range(rig_name: str, obj_name: str, duration: float = 6.01) -> None:
    rig, obj, theta, pose = trajectory_states(rig_name, obj_name, duration)
    tol = rig.mechanics.contact_tol_m
    problems = [
        statics_problem(rig, obj, detect_contacts(scene_of(rig, obj, th, p), tol), th, p, 1)
        for th, p in zip(theta, pose)
    ]
    results = {}
    for name in LP_BACKENDS:
        solver = torque_range_solver(rig, name)
        solver.solve(problems[0])  # first solve compiles (cvxpy) / warms caches
        t0 = time.perf_counter()
        out = solver.solve_many(problems)
        wall = time.perf_counter() - t0
        results[name] = out
        emit(
            "torque_range",
            backend=name,
            samples=len(problems),
            feasible=int(sum(r.feasible for r in out)),
            wall_s=round(wall, 4),
            per_sample_ms=round(1e3 * wall / len(problems), 3),
            target_wall_s=1.0,
        )
    a, b = results["cvxpy"], results["clarabel"]
    diff = max(
        (max(abs(x.tau_min - y.tau_min), abs(x.tau_max - y.tau_max)) for x, y in zip(a, b) if x.feasible),
        default=0.0,
    )
    # the whole chain: contacts + eq. 2 data + LP with the configured default backend
    solver = torque_range_solver(rig)
    t0 = time.perf_counter()
    for th, p in zip(theta, pose):
        cs = detect_contacts(scene_of(rig, obj, th, p), tol)
        solver.solve(statics_problem(rig, obj, cs, th, p, 1))
    wall = time.perf_counter() - t0
    emit(
        "torque_range_chain",
        backend=rig.mechanics.lp_backend,
        samples=len(problems),
        wall_s=round(wall, 4),
        max_backend_difference_Nm=float(f"{diff:.3g}"),
        target_wall_s=1.0,
    )


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(prog="python -m ilcframe.bench rig", description=__doc__.splitlines()[0])
    ap.add_argument("--rig", default="two_finger")
    ap.add_argument("--object", default="asym_hexagon")
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated seconds for the stepping benchmark")
    ap.add_argument("--duration", type=float, default=6.01, help="trajectory length for the torque ranges (s)")
    args = ap.parse_args(argv)
    bench_steps(args.rig, args.object, args.seconds)
    bench_torque_range(args.rig, args.object, args.duration)
